#!/usr/bin/python3
"""Merge what the reliability suites measured into one JSON file and a table.

    tools/reliability_report.py --fragments DIR [--fuzz FUZZ.json] --scale S --out FILE

The suites (tests/fault, tests/load, tests/hostile) each write one JSON
object per scenario into DIR (docs/reliability.md gives the fields); make
fuzz writes FUZZ.json. This prints the table the README shows (Markdown) and
writes FILE. It exits 1 when a figure breaks its promise (a job lost or
answered twice, a result unlike in-process, a fuzz crash, a server that did
not survive) or when a scenario the suites should have measured is missing,
so a suite that silently skipped cannot pass for a clean run. A fragment with
a "skipped" reason (no network namespaces on this machine) is shown as such.
"""

import argparse
import datetime
import json
import os
import platform
import sys
from pathlib import Path

FAULT_SCENARIOS = ("worker_sigkill", "worker_sigstop", "broker_restart", "net_partition",
                   "net_delay", "net_loss", "cache_too_small")
LOAD_SCENARIOS = ("clean", "worker_kills")
MUST_BE_ZERO = ("lost", "duplicates", "mismatched")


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


def check(sections, fuzz, require_fuzz, problems):
    """Add to problems every broken promise and every missing figure."""
    for section, names in (("fault", FAULT_SCENARIOS), ("load", LOAD_SCENARIOS)):
        for name in names:
            fragment = sections.get(section, {}).get(name)
            if fragment is None:
                problems.append(f"{section} {name}: not measured (the suite did not run it)")
                continue
            if fragment.get("skipped"):
                continue  #  said why (no network namespaces here): shown, not a failure
            for field in MUST_BE_ZERO:
                if fragment.get(field, 0) != 0:
                    problems.append(f"{section} {name}: {field} = {fragment[field]}")
            if fragment.get("completed") != fragment.get("sent", fragment.get("jobs")):
                problems.append(f"{section} {name}: completed {fragment.get('completed')} of "
                                f"{fragment.get('sent', fragment.get('jobs'))}")
    malformed = sections.get("malformed", {}).get("corpus")
    if malformed is None:
        problems.append("malformed corpus: not measured (the suite did not run it)")
    else:
        if malformed.get("server_survived") is not True:
            problems.append("malformed corpus: the server did not survive")
        if malformed.get("bystander_failures", 0):
            problems.append(f"malformed corpus: {malformed['bystander_failures']} bystander "
                            f"walks failed")
    if fuzz is None:
        if require_fuzz:
            problems.append("fuzz: not measured (no fuzz.json: run make fuzz)")
    else:
        for target in fuzz:
            if target.get("crashes", 0):
                problems.append(f"fuzz {target.get('target')}: {target['crashes']} crashes")


def render(sections, fuzz):
    parts = []
    faults = sections.get("fault", {})
    rows = []
    for name in FAULT_SCENARIOS + tuple(sorted(set(faults) - set(FAULT_SCENARIOS))):
        f = faults.get(name)
        if f is None or f.get("skipped"):
            rows.append([name, "skipped: " + f["skipped"] if f else "not run"] + ["-"] * 5)
            continue
        rows.append([name, number(f.get("sent")), number(f.get("completed")),
                     number(f.get("lost")), number(f.get("duplicates")),
                     number(f.get("detect_ms"), 0), number(f.get("recover_ms"), 0)])
    parts.append(table(["fault", "sent", "completed", "lost", "duplicates", "detect ms",
                        "recover ms"], rows))
    loads = sections.get("load", {})
    rows = []
    for name in LOAD_SCENARIOS:
        f = loads.get(name)
        if f is None:
            rows.append([name] + ["not run"] + ["-"] * 6)
            continue
        rows.append([name, number(f.get("clients")), number(f.get("jobs")),
                     number(f.get("lost")), number(f.get("duplicates")),
                     number(f.get("p50_ms"), 1), number(f.get("p99_ms"), 1),
                     number(f.get("jobs_per_s"), 0)])
    parts.append(table(["load", "clients", "jobs", "lost", "duplicates", "p50 ms", "p99 ms",
                        "jobs/s"], rows))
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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fragments", required=True)
    parser.add_argument("--fuzz")
    parser.add_argument("--scale", required=True, choices=("short", "full"))
    parser.add_argument("--out", required=True)
    args = parser.parse_args()

    sections = read_fragments(args.fragments)
    fuzz = None
    if args.fuzz and Path(args.fuzz).is_file():
        try:
            fuzz = json.loads(Path(args.fuzz).read_text())
        except ValueError as error:
            raise SystemExit(f"reliability: {args.fuzz}: {error}")
    problems = []
    #  The short scale reads what tests/run's libFuzzer suite left, when it ran.
    check(sections, fuzz, args.scale == "full", problems)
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
