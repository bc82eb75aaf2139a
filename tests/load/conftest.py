"""Fixtures of the load suite: the fault suite's (tests/fault/common.py:
the walk variants and their in-process bytes, farms stopped at teardown),
imported from there with its driver and farm kit."""

import sys
from pathlib import Path

FAULT = Path(__file__).resolve().parents[1] / "fault"
if str(FAULT) not in sys.path:
    sys.path.insert(0, str(FAULT))

from common import farms, walk_variants  # noqa: E402

__all__ = ["farms", "walk_variants"]   # the fixtures
