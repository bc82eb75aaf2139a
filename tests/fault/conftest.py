"""Fixtures of the fault-injection suite (tests/fault/README.md): the walk
variants with their in-process results and a farm of real processes
(common.py, shared with tests/load), and the network namespaces of the
net_* scenarios. Everything is removed at teardown, also when a test
fails."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import pytest  # noqa: E402

from common import farms, heavy_variants, walk_variants  # noqa: E402
from farmkit import Netns  # noqa: E402
from jobstream import write_fragment  # noqa: E402

__all__ = ["farms", "heavy_variants", "walk_variants", "netns"]   # the fixtures


@pytest.fixture
def netns(request):
    why = Netns.unavailable()
    if why:
        # Said in the figures too (a "skipped" fragment), so the table shows
        # why the scenario has none instead of calling it missing.
        reason = f"network namespaces cannot be created here: {why}"
        write_fragment("fault", request.node.name.removeprefix("test_"), {"skipped": reason})
        pytest.skip(reason)
    ns = Netns()
    try:
        ns.create()
        yield ns
    finally:
        ns.destroy()
