/*  canary_tests.c - unit tests that fail on purpose, each in one way a real
    test could fail unseen, run by the ordinary runner (tests/unit/runner.c)
    in its canary build: a runner that reports any but canary_passes as
    passed has lost the power to fail (tests/meta/test_unit_runner.py). */
#include "ff_test.h"

#include <unistd.h>

void
test_canary_passes (void)
{
    char *block = malloc (32);
    FF_CHECK (block != NULL);
    free (block);
}

//  The only pointer to a block, dropped: what a missing free in the code
//  under test looks like. Exits normally: only LeakSanitizer can see it.
void
test_canary_leaks (void)
{
    static void *volatile kept;
    kept = malloc (64);
    FF_CHECK (kept != NULL);
    kept = NULL;
}

void
test_canary_fails_a_check (void)
{
    volatile int two = 2;
    FF_CHECK_INT (two + 2, 5);
}

void
test_canary_overflows_the_heap (void)
{
    volatile size_t size = 8;
    volatile char *block = malloc (size);
    FF_CHECK (block != NULL);
    block[size] = 1; //  one past the end: ASan aborts the test's process
    free ((void *) block);
}

void
test_canary_hangs (void)
{
    for (;;)
        pause (); //  only the runner's deadline (SIGALRM) ends this
}
