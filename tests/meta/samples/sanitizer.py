"""For tests/meta/test_run.py: a test that runs a program which overflows
the heap under ASan, and looks only at what it expected to see. The runner
must count the report the sanitizer left in its log_path."""
import os
import subprocess


def test_looks_away():
    result = subprocess.run([os.environ["FF_CANARY"], "overflow"], capture_output=True,
                            timeout=60)
    assert result.returncode != 0   # "it failed, as it should" — and no one read why
