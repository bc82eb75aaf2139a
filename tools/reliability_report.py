#!/usr/bin/python3
"""Merge what the reliability suites measured into one JSON file and a table.

    tools/reliability_report.py --fragments DIR [--fuzz FUZZ.json] --scale S --out FILE
    tools/reliability_report.py --readme README.md --report FILE [--keep COPY] [--check]

The suites (tests/fault, tests/load, tests/hostile) each write one JSON
object per scenario into DIR (docs/reliability.md gives the fields); make
fuzz writes FUZZ.json. This prints the table the README shows (Markdown) and
writes FILE. It exits 1 when a figure breaks its promise (a job lost or
answered twice, a result unlike in-process, a fuzz crash, a server that did
not survive) or when a scenario the suites should have measured is missing,
so a suite that silently skipped cannot pass for a clean run; a fragment
without one of its counts is a problem too (never read as 0). A fragment
with a "skipped" reason (no network namespaces on this machine) is shown as
such.

With --readme it writes the README's reliability section from a full-scale
report with no problems (make reliability-readme), keeping a copy of the
report (docs/reliability.json) that the section can be checked against
(--check, which tests/meta runs).
"""

import argparse
import datetime
import json
import os
import platform
import sys
import textwrap
from pathlib import Path

FAULT_SCENARIOS = ("worker_sigkill", "worker_sigstop", "broker_restart", "net_partition",
                   "net_delay", "net_loss", "cache_too_small")
LOAD_SCENARIOS = ("clean", "worker_kills")
MUST_BE_ZERO = ("lost", "duplicates", "mismatched", "unexecuted")

#: The counts every fragment must carry (a missing one is a problem, never
#: a 0), and the fields that may be null (a time nothing happened to start).
COUNTS = ("sent", "completed", "lost", "duplicates", "mismatched", "executions",
          "reruns_allowed", "unexecuted")
REQUIRED = {
    "fault": COUNTS + ("detect_ms", "recover_ms", "note"),
    "load": ("clients", "jobs") + COUNTS[1:] + ("requeued", "p50_ms", "p99_ms", "jobs_per_s",
                                              "note"),
    "malformed": ("cases", "answered", "dropped", "server_survived", "bystander_walks",
                  "bystander_failures"),
    "fuzz": ("target", "seconds", "execs", "crashes"),
}
NULLABLE = {"detect_ms", "recover_ms", "p50_ms", "p99_ms"}


def read_fragments(directory):
    """Every fragment in directory, by section then scenario."""
    sections = {}
    for path in sorted(Path(directory).glob("*.json")):
        try:
            fragment = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            raise SystemExit(f"reliability: {path}: not a readable fragment: {error}")
        if not isinstance(fragment, dict) or not isinstance(fragment.get("section"), str) \
                or not isinstance(fragment.get("scenario"), str):
            raise SystemExit(f"reliability: {path}: needs string fields section and scenario")
        sections.setdefault(fragment["section"], {})[fragment["scenario"]] = fragment
    return sections


def number(value, digits=0):
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:,.{digits}f}"
    return f"{value:,}" if isinstance(value, int) else str(value)


def table(header, rows):
    lines = ["| " + " | ".join(header) + " |",
             "|" + "|".join("---" if i == 0 else "---:" for i in range(len(header))) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def missing_fields(kind, what, record, problems):
    """Add a problem for each field of REQUIRED[kind] record lacks (or holds
    as something other than a number where a count belongs); True when
    none is missing."""
    bad = []
    for field in REQUIRED[kind]:
        if field not in record:
            bad.append(f"{field} missing")
        elif record[field] is None and field not in NULLABLE:
            bad.append(f"{field} is null")
        elif field in COUNTS + ("jobs", "clients", "requeued", "cases", "answered", "dropped",
                                "bystander_walks", "bystander_failures", "execs", "crashes") \
                and (not isinstance(record[field], int) or isinstance(record[field], bool)):
            bad.append(f"{field} is {record[field]!r}, not a count")
    for why in bad:
        problems.append(f"{what}: {why} (a figure the suite must report)")
    return not bad


def check(sections, fuzz, require_fuzz, problems, fuzz_targets=()):
    """Add to problems every broken promise and every missing figure."""
    for section, names in (("fault", FAULT_SCENARIOS), ("load", LOAD_SCENARIOS)):
        for name in names:
            fragment = sections.get(section, {}).get(name)
            if fragment is None:
                problems.append(f"{section} {name}: not measured (the suite did not run it)")
                continue
            if fragment.get("skipped"):
                continue  #  said why (no network namespaces here): shown, not a failure
            if not missing_fields(section, f"{section} {name}", fragment, problems):
                continue
            for field in MUST_BE_ZERO:
                if fragment[field] != 0:
                    problems.append(f"{section} {name}: {field} = {fragment[field]}")
            sent = fragment["sent"] if section == "fault" else fragment["jobs"]
            if fragment["completed"] != sent:
                problems.append(f"{section} {name}: completed {fragment['completed']} of {sent}")
            # every job ran at least once; more often only as the faults explain
            if fragment["executions"] < fragment["completed"]:
                problems.append(f"{section} {name}: {fragment['executions']} executions for "
                                f"{fragment['completed']} completed jobs")
            if fragment["executions"] - sent > fragment["reruns_allowed"]:
                problems.append(f"{section} {name}: {fragment['executions'] - sent} job(s) run "
                                f"again, more than the {fragment['reruns_allowed']} its faults "
                                f"explain")
            if section == "load" and name == "clean" and \
                    (fragment["requeued"] != 0 or fragment["executions"] != sent):
                problems.append(f"load clean: {fragment['requeued']} requeued and "
                                f"{fragment['executions']} executions of {sent} jobs, without "
                                f"a fault")
    malformed = sections.get("malformed", {}).get("corpus")
    if malformed is None:
        problems.append("malformed corpus: not measured (the suite did not run it)")
    elif missing_fields("malformed", "malformed corpus", malformed, problems):
        if malformed["server_survived"] is not True:
            problems.append("malformed corpus: the server did not survive")
        if malformed["bystander_failures"]:
            problems.append(f"malformed corpus: {malformed['bystander_failures']} bystander "
                            f"walks failed")
    if fuzz is None:
        if require_fuzz:
            problems.append("fuzz: not measured (no fuzz.json: run make fuzz)")
        return
    for target in fuzz:
        name = target.get("target", "?") if isinstance(target, dict) else "?"
        if not isinstance(target, dict) or \
                not missing_fields("fuzz", f"fuzz {name}", target, problems):
            continue
        if target["crashes"]:
            problems.append(f"fuzz {name}: {target['crashes']} crashes")
    if require_fuzz:
        ran = {t.get("target") for t in fuzz if isinstance(t, dict)}
        for name in fuzz_targets:
            if name not in ran:
                problems.append(f"fuzz {name}: not measured (make fuzz did not run it)")


def render(sections, fuzz):
    parts = []
    faults = sections.get("fault", {})
    rows = []
    for name in FAULT_SCENARIOS + tuple(sorted(set(faults) - set(FAULT_SCENARIOS))):
        f = faults.get(name)
        if f is None or f.get("skipped"):
            rows.append([name, "skipped: " + f["skipped"] if f else "not run"] + ["-"] * 6)
            continue
        rows.append([name, number(f.get("sent")), number(f.get("completed")),
                     number(f.get("executions")), number(f.get("lost")),
                     number(f.get("duplicates")), number(f.get("detect_ms"), 0),
                     number(f.get("recover_ms"), 0)])
    parts.append(table(["fault", "sent", "completed", "executions", "lost", "duplicates",
                        "detect ms", "recover ms"], rows))
    loads = sections.get("load", {})
    rows = []
    for name in LOAD_SCENARIOS:
        f = loads.get(name)
        if f is None:
            rows.append([name] + ["not run"] + ["-"] * 8)
            continue
        rows.append([name, number(f.get("clients")), number(f.get("jobs")),
                     number(f.get("executions")), number(f.get("requeued")),
                     number(f.get("lost")), number(f.get("duplicates")),
                     number(f.get("p50_ms"), 1), number(f.get("p99_ms"), 1),
                     number(f.get("jobs_per_s"), 0)])
    parts.append(table(["load", "clients", "jobs", "executions", "requeued", "lost",
                        "duplicates", "p50 ms", "p99 ms", "jobs/s"], rows))
    rows = [[t.get("target", "?"), number(t.get("seconds")), number(t.get("execs")),
             number(t.get("crashes"))] for t in (fuzz or [])]
    parts.append(table(["fuzz target", "seconds", "execs", "crashes"],
                       rows or [["not run", "-", "-", "-"]]))
    m = sections.get("malformed", {}).get("corpus")
    row = (["corpus", number(m.get("cases")), number(m.get("answered")), number(m.get("dropped")),
            number(m.get("server_survived")), number(m.get("bystander_walks")),
            number(m.get("bystander_failures"))] if m else ["corpus", "not run"] + ["-"] * 5)
    parts.append(table(["malformed traffic", "cases", "answered", "dropped", "server survived",
                        "bystander walks", "bystander failures"], [row]))
    return "\n\n".join(parts)


def fuzz_targets(repo):
    """The libFuzzer targets the tree has (tests/fuzz/fuzz_*.c)."""
    return sorted(p.stem for p in (Path(repo) / "tests" / "fuzz").glob("fuzz_*.c"))


# ---------------------------------------------------------------------------
# The README's section (make reliability-readme; tests/meta checks it)

README_BEGIN = "<!-- reliability figures: made by `make reliability-readme` from " \
               "docs/reliability.json; do not edit by hand -->"
README_END = "<!-- end of the reliability figures -->"


def sections_of(report):
    """A report's fragments by section and scenario again (render's input)."""
    sections = {"fault": {f["scenario"]: f for f in report.get("fault", [])},
                "load": {f["scenario"]: f for f in report.get("load", [])}}
    if report.get("malformed"):
        sections["malformed"] = {"corpus": report["malformed"]}
    return sections


def readme_section(report):
    """The README's reliability figures, from a full-scale report."""
    machine = report.get("machine", {})
    day = str(report.get("generated", "?"))[:10]
    intro = (f"The latest full run ({day}, {machine.get('cores', '?')} cores, plain builds; the "
             f"malformed corpus against the ASan builds). *executions* are the jobs' runs as "
             f"the workers logged them, so a job run twice shows even when no client saw its "
             f"second answer; beyond the jobs sent, only runs the faults explain (the broker's "
             f"requeues, a restart's jobs in flight) are allowed:")
    intro = textwrap.fill(intro, 99, break_long_words=False, break_on_hyphens=False)
    return f"{README_BEGIN}\n{intro}\n\n{render(sections_of(report), report.get('fuzz'))}\n" \
           f"{README_END}"


def publishable(report, repo):
    """Why report cannot be the README's figures, or None."""
    if report.get("scale") != "full":
        return f"a {report.get('scale')}-scale report: the README shows a full run's"
    problems = []
    sections = sections_of(report)
    check(sections, report.get("fuzz"), True, problems, fuzz_targets(repo))
    problems += [f"{section} {name}: skipped ({f['skipped']})"
                 for section in ("fault", "load") for name, f in sections[section].items()
                 if f.get("skipped")]
    problems += report.get("problems", [])
    if problems:
        return "its figures break a promise: " + "; ".join(sorted(set(problems)))
    return None


def replace_section(text, section, path):
    if text.count(README_BEGIN) != 1 or text.count(README_END) != 1:
        raise SystemExit(f"reliability: {path}: needs one '{README_BEGIN}' line and one "
                         f"'{README_END}' line around the figures")
    head, rest = text.split(README_BEGIN)
    _, tail = rest.split(README_END)
    return head + section + tail


def readme_main(args, repo):
    """--readme: write the section from --report into README (and the report
    to --keep); --check: say whether README already holds it."""
    report_path = Path(args.report)
    try:
        report = json.loads(report_path.read_text())
    except (OSError, ValueError) as error:
        raise SystemExit(f"reliability: {report_path}: {error}")
    why = publishable(report, repo)
    if why:
        print(f"reliability: {report_path}: not published: {why}", file=sys.stderr)
        return 1
    readme = Path(args.readme)
    text = readme.read_text()
    updated = replace_section(text, readme_section(report), readme)
    if args.check:
        if updated != text:
            print(f"reliability: {readme}'s figures are not {report_path}'s: run make "
                  f"reliability-readme (or edit neither by hand)", file=sys.stderr)
            return 1
        print(f"reliability: {readme}'s figures are {report_path}'s")
        return 0
    if args.keep and Path(args.keep).resolve() != report_path.resolve():
        Path(args.keep).write_text(json.dumps(report, indent=2) + "\n")
    readme.write_text(updated)
    print(f"reliability: {readme}'s figures rewritten from {report_path}"
          f"{f' (kept as {args.keep})' if args.keep else ''}")
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fragments")
    parser.add_argument("--fuzz")
    parser.add_argument("--scale", choices=("short", "full"))
    parser.add_argument("--out")
    parser.add_argument("--readme", help="rewrite (or --check) this README's figures from --report")
    parser.add_argument("--report", help="with --readme: a full-scale report")
    parser.add_argument("--keep", help="with --readme: copy the report here (docs/reliability.json)")
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    repo = Path(__file__).resolve().parents[1]
    if args.readme:
        if not args.report:
            parser.error("--readme needs --report")
        return readme_main(args, repo)
    if not (args.fragments and args.scale and args.out):
        parser.error("--fragments, --scale and --out are needed (or --readme)")

    sections = read_fragments(args.fragments)
    fuzz = None
    if args.fuzz and Path(args.fuzz).is_file():
        try:
            fuzz = json.loads(Path(args.fuzz).read_text())
        except ValueError as error:
            raise SystemExit(f"reliability: {args.fuzz}: {error}")
        if not isinstance(fuzz, list):
            raise SystemExit(f"reliability: {args.fuzz}: expected a list of targets")
    problems = []
    #  The short scale reads what tests/run's libFuzzer suite left, when it ran.
    check(sections, fuzz, args.scale == "full", problems, fuzz_targets(repo))
    report = {
        "scale": args.scale,
        "generated": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cores": os.cpu_count(), "system": platform.platform()},
        "fault": [sections.get("fault", {})[k] for k in sorted(sections.get("fault", {}))],
        "load": [sections.get("load", {})[k] for k in sorted(sections.get("load", {}))],
        "fuzz": fuzz or [],
        "malformed": sections.get("malformed", {}).get("corpus"),
        "problems": problems,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    temporary = out.with_suffix(".tmp")
    temporary.write_text(json.dumps(report, indent=2) + "\n")
    temporary.replace(out)

    print(render(sections, fuzz))
    print()
    for problem in problems:
        print(f"reliability: {problem}")
    print(f"reliability ({args.scale}): {out}, "
          f"{'no problems' if not problems else f'{len(problems)} problems'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
