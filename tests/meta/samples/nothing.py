"""For tests/meta/test_run.py: a suite that collects no test at all."""
