"""For tests/meta/test_run.py: a test that passes and whose fixture fails at
teardown (pytest: "1 passed, 1 error"), as a farm's stop() that found a
crashed worker does."""
import pytest


@pytest.fixture
def farm():
    yield "farm"
    raise AssertionError("worker0 (pid 1): exit 1, expected 0")


def test_passes_then_its_teardown_fails(farm):
    assert farm == "farm"
