"""A suite for tests/meta/test_run.py (not collected by itself: not named
test_*.py): one pass, a skip whose reason holds on every machine, and one
whose reason does not."""
import pytest


def test_passes():
    assert 1 + 1 == 2


def test_skips_for_a_reason_that_holds_everywhere():
    pytest.skip("FF_RELIABILITY_SCALE=full only")


def test_skips_for_a_reason_of_this_machine():
    pytest.skip("no frobnicator on this machine")
