"""tools/reliability_report.py: the figures refuse what would let a broken
promise through (a fragment missing a count used to read as 0 and pass),
and the README's table is the committed report's, made by
`make reliability-readme`, never pasted."""

import copy
import json
import subprocess
import sys

import pytest

from conftest import REPO

REPORT = REPO / "tools" / "reliability_report.py"
COMMITTED = REPO / "docs" / "reliability.json"

sys.path.insert(0, str(REPO / "tools"))
import reliability_report as rr  # noqa: E402


def fault(name, **over):
    record = {"section": "fault", "scenario": name, "sent": 100, "completed": 100, "lost": 0,
              "duplicates": 0, "mismatched": 0, "executions": 101, "reruns_allowed": 1,
              "unexecuted": 0, "detect_ms": 40.0, "recover_ms": 60.0, "note": "n"}
    record.update(over)
    return record


def load(name, **over):
    record = {"section": "load", "scenario": name, "clients": 32, "jobs": 1600,
              "completed": 1600, "lost": 0, "duplicates": 0, "mismatched": 0,
              "executions": 1600, "reruns_allowed": 0, "unexecuted": 0, "requeued": 0,
              "p50_ms": 9.0, "p99_ms": 30.0, "jobs_per_s": 900.0, "note": "n"}
    record.update(over)
    return record


def clean_sections():
    sections = {"fault": {n: fault(n) for n in rr.FAULT_SCENARIOS},
                "load": {n: load(n) for n in rr.LOAD_SCENARIOS},
                "malformed": {"corpus": {"cases": 551, "answered": 488, "dropped": 63,
                                         "server_survived": True, "bystander_walks": 40,
                                         "bystander_failures": 0}}}
    sections["load"]["worker_kills"].update(executions=1601, reruns_allowed=1, requeued=1)
    return sections


FUZZ = [{"target": t, "seconds": 60, "execs": 1000, "crashes": 0}
        for t in rr.fuzz_targets(REPO)]


def problems_of(sections, fuzz=FUZZ):
    problems = []
    rr.check(sections, fuzz, True, problems, rr.fuzz_targets(REPO))
    return problems


def test_clean_figures_have_no_problem():
    assert problems_of(clean_sections()) == []


@pytest.mark.parametrize("field", ["lost", "duplicates", "executions", "unexecuted", "sent",
                                   "reruns_allowed", "detect_ms"])
def test_a_fault_fragment_without_a_count_is_a_problem_not_a_zero(field):
    sections = clean_sections()
    del sections["fault"]["worker_sigkill"][field]
    assert problems_of(sections) == [
        f"fault worker_sigkill: {field} missing (a figure the suite must report)"]


def test_a_count_that_is_not_a_count_is_a_problem():
    sections = clean_sections()
    sections["load"]["clean"]["lost"] = "0"
    assert problems_of(sections) == ["load clean: lost is '0', not a count (a figure the suite "
                                     "must report)"]


def test_a_job_run_more_often_than_its_faults_explain_is_a_problem():
    sections = clean_sections()
    sections["fault"]["net_loss"].update(executions=103, reruns_allowed=1)
    assert problems_of(sections) == ["fault net_loss: 3 job(s) run again, more than the 1 its "
                                     "faults explain"]


def test_a_clean_load_run_with_a_requeue_is_a_problem():
    sections = clean_sections()
    sections["load"]["clean"].update(requeued=1, executions=1601, reruns_allowed=1)
    assert problems_of(sections) == ["load clean: 1 requeued and 1601 executions of 1600 jobs, "
                                     "without a fault"]


def test_a_missing_scenario_malformed_field_or_fuzz_target_is_a_problem():
    sections = clean_sections()
    del sections["fault"]["net_delay"]
    del sections["malformed"]["corpus"]["bystander_failures"]
    problems = problems_of(sections, FUZZ[1:])
    assert problems == [
        "fault net_delay: not measured (the suite did not run it)",
        "malformed corpus: bystander_failures missing (a figure the suite must report)",
        f"fuzz {FUZZ[0]['target']}: not measured (make fuzz did not run it)"]


def test_the_report_exits_1_on_a_fragment_without_its_counts(tmp_path):
    fragments = tmp_path / "fragments"
    fragments.mkdir()
    for section in clean_sections().values():
        for name, record in section.items():
            record = dict(record, section=record.get("section", "malformed"), scenario=name)
            if name == "clean":
                del record["duplicates"]
            (fragments / f"{record['section']}-{name}.json").write_text(json.dumps(record))
    result = subprocess.run([sys.executable, str(REPORT), "--fragments", str(fragments),
                             "--scale", "short", "--out", str(tmp_path / "r.json")],
                            capture_output=True, timeout=60)
    assert result.returncode == 1
    assert "load clean: duplicates missing" in result.stdout.decode()


# ---------------------------------------------------------------------------
# The README's table


def test_the_readme_figures_are_the_committed_reports():
    result = subprocess.run([sys.executable, str(REPORT), "--readme", str(REPO / "README.md"),
                             "--report", str(COMMITTED), "--check"], capture_output=True,
                            timeout=60)
    assert result.returncode == 0, result.stderr.decode()


def test_the_committed_report_is_a_full_run_of_every_scenario_and_target():
    report = json.loads(COMMITTED.read_text())
    assert rr.publishable(report, REPO) is None
    assert [f["scenario"] for f in report["fault"]] == sorted(rr.FAULT_SCENARIOS)
    assert sorted(t["target"] for t in report["fuzz"]) == rr.fuzz_targets(REPO)


def test_a_short_or_broken_report_is_not_published(tmp_path):
    report = json.loads(COMMITTED.read_text())
    short = dict(report, scale="short")
    assert "short-scale" in rr.publishable(short, REPO)
    broken = copy.deepcopy(report)
    broken["fault"][0]["lost"] = 1
    assert "lost = 1" in rr.publishable(broken, REPO)
    path = tmp_path / "broken.json"
    path.write_text(json.dumps(broken))
    readme = tmp_path / "README.md"
    readme.write_text((REPO / "README.md").read_text())
    result = subprocess.run([sys.executable, str(REPORT), "--readme", str(readme), "--report",
                             str(path)], capture_output=True, timeout=60)
    assert result.returncode == 1 and readme.read_text() == (REPO / "README.md").read_text()


def test_a_hand_edit_of_the_table_is_found(tmp_path):
    readme = tmp_path / "README.md"
    text = (REPO / "README.md").read_text()
    assert "| worker_sigkill |" in text
    readme.write_text(text.replace("| worker_sigkill |", "| worker_sigkill  |", 1))
    result = subprocess.run([sys.executable, str(REPORT), "--readme", str(readme), "--report",
                             str(COMMITTED), "--check"], capture_output=True, timeout=60)
    assert result.returncode == 1 and "make reliability-readme" in result.stderr.decode()
