"""The unit runner (tests/unit/runner.c), built with tests that fail on
purpose (tests/canary/canary_tests.c, ASan + UBSan): it must pass the one
good test and fail each of the others, in its own way, and say so in the
summary CI reads. Before the runner ran LeakSanitizer's check itself, a
leaking test ended by _exit(0) and passed (canary_leaks)."""

import re
import subprocess

import pytest

from conftest import UNIT_CANARY


@pytest.fixture(scope="module")
def run():
    if not UNIT_CANARY.is_file():
        pytest.fail(f"{UNIT_CANARY} must be built (make test builds it)")
    result = subprocess.run([str(UNIT_CANARY), "--timeout", "2"], capture_output=True,
                            timeout=60, env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
                                             "PATH": "/usr/bin:/bin"})
    verdicts = dict((name, verdict) for verdict, name in
                    re.findall(r"^(ok|FAIL) +(\w+) ", result.stdout.decode(), re.MULTILINE))
    return result, verdicts, result.stderr.decode(errors="replace")


def test_the_good_test_passes(run):
    _, verdicts, _ = run
    assert verdicts["canary_passes"] == "ok"


def test_a_leak_fails_its_test_under_asan(run):
    _, verdicts, stderr = run
    assert verdicts["canary_leaks"] == "FAIL"
    assert "ERROR: LeakSanitizer: detected memory leaks" in stderr
    assert "Direct leak of 64 byte(s)" in stderr
    assert "leaked memory: LeakSanitizer's report above" in stderr


def test_a_failed_check_a_heap_overflow_and_a_hang_fail(run):
    _, verdicts, stderr = run
    assert verdicts["canary_fails_a_check"] == "FAIL"
    assert "canary_tests.c" in stderr and "4 != 5" in stderr
    assert verdicts["canary_overflows_the_heap"] == "FAIL"
    assert "ERROR: AddressSanitizer: heap-buffer-overflow" in stderr
    assert verdicts["canary_hangs"] == "FAIL"
    assert "the deadline passed" in stderr


def test_the_summary_counts_every_failure_and_the_exit_status_says_so(run):
    result, verdicts, _ = run
    assert len(verdicts) == 5
    assert result.stdout.decode().splitlines()[-1] == "1 passed, 4 failed"
    assert result.returncode == 1


def test_with_leak_detection_off_the_leak_passes():
    """The check is LeakSanitizer's and obeys its switch (so the runner adds
    no verdict of its own): detect_leaks=0 lets the leaking test pass."""
    result = subprocess.run([str(UNIT_CANARY), "canary_leaks"], capture_output=True, timeout=60,
                            env={"ASAN_OPTIONS": "detect_leaks=0", "PATH": "/usr/bin:/bin"})
    assert result.stdout.decode().splitlines()[-1] == "1 passed, 0 failed", result.stdout
