"""tests/run, the runner CI reads: every way a suite could drop out or a
failure pass unseen is counted (the samples in tests/meta/samples are small
pytest suites that pass, skip, err and look away on purpose)."""

import importlib.machinery
import importlib.util
import io
import os
import subprocess
import sys

import pytest

from conftest import CANARY, REPO

SAMPLES = REPO / "tests" / "meta" / "samples"


def load_runner():
    loader = importlib.machinery.SourceFileLoader("ff_tests_run", str(REPO / "tests" / "run"))
    spec = importlib.util.spec_from_loader("ff_tests_run", loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


run = load_runner()


def sample(name, tmp_path, ci=False, sanitized=False, env=None):
    """The Outcome of the sample suite NAME.py, run as tests/run runs a
    pytest suite; and what it printed."""
    suite = run.Suite(f"sample {name}", [sys.executable, "-m", "pytest", "-q", "-rs", "-p",
                                         "no:cacheprovider", str(SAMPLES / f"{name}.py")],
                      env=env or {}, sanitized=sanitized)
    out = io.StringIO()
    return run.run_suite(suite, tmp_path, ci, out=out), out.getvalue()


def test_skips_are_counted_and_listed_with_their_reasons(tmp_path):
    outcome, _ = sample("skips", tmp_path)
    assert (outcome.passed, outcome.failed, outcome.skipped) == (1, 0, 2)
    assert any("no frobnicator on this machine" in n for n in outcome.notes), outcome.notes


def test_in_ci_a_skip_is_a_failure_unless_its_reason_holds_everywhere(tmp_path):
    outcome, _ = sample("skips", tmp_path, ci=True)
    assert (outcome.passed, outcome.failed, outcome.skipped) == (1, 1, 1)
    assert any(n.startswith("skip is a failure in CI:") and "frobnicator" in n
               for n in outcome.notes), outcome.notes


def test_an_error_at_teardown_is_a_failure(tmp_path):
    outcome, _ = sample("errors", tmp_path)
    assert (outcome.passed, outcome.failed) == (1, 1)


def test_a_suite_that_runs_no_test_fails(tmp_path):
    outcome, _ = sample("nothing", tmp_path)
    assert outcome.failed == 1 and outcome.passed == 0
    assert "ran no test" in outcome.notes or any("exit" in n for n in outcome.notes)


def test_a_sanitizer_report_no_test_read_is_a_failure(tmp_path):
    if not CANARY.is_file():
        pytest.fail(f"{CANARY} must be built (make test builds it)")
    outcome, printed = sample("sanitizer", tmp_path, sanitized=True,
                              env={"FF_CANARY": str(CANARY)})
    assert outcome.passed == 1 and outcome.failed == 1, (outcome, printed)
    assert any(n.startswith("a sanitizer report:") for n in outcome.notes), outcome.notes
    assert "ERROR: AddressSanitizer: heap-buffer-overflow" in printed


def test_a_suite_whose_program_is_missing_fails_naming_it(tmp_path):
    missing = tmp_path / "bin" / "footfall-unit"
    suite = run.Suite("unit", [str(missing)], needs=[(missing, "make test builds it")])
    outcome = run.run_suite(suite, tmp_path, False, out=io.StringIO())
    assert outcome.failed == 1
    assert outcome.notes == [f"not run: {missing} is missing (make test builds it)"]
    suite = run.Suite("tool", ["true"], needs=[("no-such-tool-here", "make deps installs it")])
    outcome = run.run_suite(suite, tmp_path, False, out=io.StringIO())
    assert outcome.failed == 1 and "no no-such-tool-here" in outcome.notes[0]


def test_a_suite_that_exits_non_zero_without_a_count_fails(tmp_path):
    suite = run.Suite("quiet", ["sh", "-c", "echo 3 passed, 0 failed; exit 2"])
    outcome = run.run_suite(suite, tmp_path, False, out=io.StringIO())
    assert (outcome.passed, outcome.failed) == (3, 1)


def test_the_whole_runner_fails_on_a_build_it_cannot_find_and_ends_with_the_total(tmp_path):
    result = subprocess.run([str(REPO / "tests" / "run"), "--build", str(tmp_path / "none"),
                             "--suite", "unit", "--suite", "command"], capture_output=True,
                            timeout=120, env=dict(os.environ, CI="true"))
    lines = result.stdout.decode().splitlines()
    assert result.returncode == 1
    assert lines[-1] == "0 passed, 4 failed, 0 skipped", lines[-6:]
    assert sum("not run:" in line for line in lines) >= 4


def test_a_suite_left_out_on_purpose_is_a_skip_said_and_allowed_in_ci():
    chosen = {s.name: s for s in run.suites("build", quick=True, environ={})}
    assert chosen["reliability (short)"].asked == "not asked: --quick"
    assert chosen["fuzz (libFuzzer)"].asked == "not asked: FF_FUZZ_SECONDS unset"
    assert all(run.allowed_skip(s.asked) for s in chosen.values() if s.asked)


@pytest.mark.parametrize("switch", run.GOLDEN_SWITCHES)
def test_the_golden_switches_are_refused(switch, tmp_path):
    result = subprocess.run([str(REPO / "tests" / "run"), "--suite", "unit"],
                            capture_output=True, timeout=60, env=dict(os.environ, **{switch: "1"}))
    assert result.returncode == 64
    assert f"{switch} is set" in result.stderr.decode()
    assert result.stdout.decode().splitlines() == ["0 passed, 1 failed, 0 skipped"]


def test_pytest_and_our_summary_lines_parse():
    assert run.parse_counts("x\n160 passed, 0 failed\n") == (160, 0, 0, 0, True)
    assert run.parse_counts("12 passed, 1 failed, 3 skipped\n") == (12, 1, 3, 0, True)
    assert run.parse_counts("1 failed, 10 passed, 2 skipped, 1 xfailed, 2 errors in 3.21s\n") \
        == (10, 3, 2, 1, True)
    assert run.parse_counts("===== 5 passed in 0.50s =====\n") == (5, 0, 0, 0, True)
    assert run.parse_counts("Segmentation fault\n")[-1] is False
