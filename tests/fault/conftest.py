"""Fixtures of the fault-injection suite (tests/fault/README.md): the walk
variants with their in-process results, a farm of real processes, and the
network namespaces of the net_* scenarios. Everything is removed at
teardown, also when a test fails."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))

import pytest  # noqa: E402

from farmkit import Farm, Netns  # noqa: E402
from jobstream import make_variants, stop_streams  # noqa: E402


@pytest.fixture(scope="session")
def walk_variants(tmp_path_factory):
    """(variants, terrain files): 12 cheap walks and their in-process bytes."""
    return make_variants(tmp_path_factory.mktemp("variants"))


@pytest.fixture(scope="session")
def heavy_variants(tmp_path_factory):
    """As walk_variants, longer walks (40 and 80 steps)."""
    return make_variants(tmp_path_factory.mktemp("heavy"), heavy=True)


@pytest.fixture
def farms(tmp_path):
    """make(**kwargs) -> a Farm in its own directory; all stopped at teardown."""
    made = []

    def make(**kwargs):
        farm = Farm(tmp_path / f"farm{len(made)}", **kwargs)
        made.append(farm)
        return farm
    yield make
    stop_streams()
    for farm in made:
        farm.stop()


@pytest.fixture
def netns():
    why = Netns.unavailable()
    if why:
        pytest.skip(f"network namespaces cannot be created here: {why}")
    ns = Netns()
    try:
        ns.create()
        yield ns
    finally:
        ns.destroy()
