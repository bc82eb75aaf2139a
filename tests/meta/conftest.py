"""The tests of the tests: each way a failure could pass unseen (issue
"Tests that cannot hide a failure"), planted on purpose and shown caught.

- test_unit_runner.py: the unit runner fails a leak, a failed check, a heap
  overflow and a hang (its canary build, tests/canary/canary_tests.c).
- test_processes.py: the suites' process supervision (tests/lib/processes.py)
  fails a process that aborted under a sanitizer, died of a signal the test
  did not send, exited non-zero or hung on SIGTERM; on a real farm too.
- test_run.py: tests/run counts a suite that cannot run, an error, a skip
  (a failure under CI unless its reason holds everywhere) and a sanitizer
  report that no test looked at; it refuses the golden switches.
- test_reliability_report.py: the figures refuse a fragment without its
  counts, a job run more often than its faults explain, and a README whose
  table is not the committed report's.

Binaries from FF_FARM_BIN (the ASan builds: ff-canary and
footfall-unit-canary live there too) and FF_BUILD_DIR.
"""

import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
for sub in ("lib", "fault"):
    if str(REPO / "tests" / sub) not in sys.path:
        sys.path.insert(0, str(REPO / "tests" / sub))

BUILD = Path(os.environ.get("FF_BUILD_DIR", REPO / "build"))
BUILD = BUILD if BUILD.is_absolute() else REPO / BUILD
SAN = Path(os.environ.get("FF_FARM_BIN", BUILD / "san" / "bin"))
SAN = SAN if SAN.is_absolute() else REPO / SAN
CANARY = SAN / "ff-canary"
UNIT_CANARY = SAN / "footfall-unit-canary"
