"""Fixtures of the load suite: the fault suite's driver and farm kit
(tests/fault/jobstream.py, tests/fault/farmkit.py), imported from there."""

import sys
from pathlib import Path

FAULT = Path(__file__).resolve().parents[1] / "fault"
if str(FAULT) not in sys.path:
    sys.path.insert(0, str(FAULT))

import pytest  # noqa: E402

from farmkit import Farm  # noqa: E402
from jobstream import make_variants, stop_streams  # noqa: E402


@pytest.fixture(scope="session")
def walk_variants(tmp_path_factory):
    return make_variants(tmp_path_factory.mktemp("variants"))


@pytest.fixture
def farms(tmp_path):
    made = []

    def make(**kwargs):
        farm = Farm(tmp_path / f"farm{len(made)}", **kwargs)
        made.append(farm)
        return farm
    yield make
    stop_streams()
    for farm in made:
        farm.stop()
