/*  canary_list.h - the unit runner's own canaries (tests/canary/canary_tests.c),
    built into footfall-unit-canary (ASan + UBSan), never into footfall-unit.
    tests/meta/test_unit_runner.py runs them and checks that the runner
    passes the first and fails every other. */
FF_TEST (canary_passes)
FF_TEST (canary_leaks)
FF_TEST (canary_fails_a_check)
FF_TEST (canary_overflows_the_heap)
FF_TEST (canary_hangs)
