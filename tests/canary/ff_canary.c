/*  ff_canary.c - a process that misbehaves on demand, for the tests of the
    tests (tests/meta): each way a real broker or worker could end badly,
    so that the suites' supervision (tests/lib/processes.py) and the runner
    (tests/run) are seen to catch it. Built with ASan + UBSan only.

        ff-canary MODE [ARG]

    serve             print "canary ready", wait for SIGTERM or SIGINT, exit 0
    exit-on-term N    the same, but exit N
    ignore-term       print "canary ready", ignore SIGTERM, wait to be killed
    overflow [MS]     after MS ms (default 0), write past a heap block
    ubsan [MS]        after MS ms, overflow a signed int
    leak-on-term      serve, but leak a block before exiting 0 (LeakSanitizer)
*/
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static volatile sig_atomic_t s_stop;
static void *volatile s_kept; //  leak-on-term's block, while it is still reachable

static void
s_on_signal (int sig)
{
    (void) sig;
    s_stop = 1;
}

static void
s_sleep_ms (long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep (&ts, NULL);
}

//  Wait for SIGTERM or SIGINT (the handler sets s_stop), or for ever.
static void
s_serve (int catch_term)
{
    struct sigaction sa;
    memset (&sa, 0, sizeof sa);
    sa.sa_handler = catch_term ? s_on_signal : SIG_IGN;
    sigaction (SIGTERM, &sa, NULL);
    sa.sa_handler = s_on_signal;
    sigaction (SIGINT, &sa, NULL);
    printf ("canary ready\n");
    fflush (stdout);
    while (!s_stop)
        s_sleep_ms (10);
}

//  Each sanitizer error is made through volatile data, so that the compiler
//  cannot see it coming and fold it away.
static int
s_overflow (void)
{
    volatile size_t size = 16;
    char *block = malloc (size);
    if (!block)
        return 1;
    memset (block, 'x', size + 1); //  one byte past the block: ASan aborts here
    int byte = block[0];
    free (block);
    return byte == 'x' ? 0 : 1;
}

static int
s_signed_overflow (void)
{
    volatile int big = 2147483647;
    int sum = big + 1; //  UBSan: signed integer overflow
    return sum < 0 ? 0 : 1;
}

int
main (int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "";
    long arg = argc > 2 ? strtol (argv[2], NULL, 10) : 0;
    if (strcmp (mode, "serve") == 0) {
        s_serve (1);
        return 0;
    }
    if (strcmp (mode, "exit-on-term") == 0) {
        s_serve (1);
        return (int) arg;
    }
    if (strcmp (mode, "ignore-term") == 0) {
        s_serve (0);
        return 0;
    }
    if (strcmp (mode, "overflow") == 0) {
        s_sleep_ms (arg);
        return s_overflow ();
    }
    if (strcmp (mode, "ubsan") == 0) {
        s_sleep_ms (arg);
        return s_signed_overflow ();
    }
    if (strcmp (mode, "leak-on-term") == 0) {
        s_serve (1);
        s_kept = malloc (48);
        s_kept = NULL; //  the only pointer to it, gone: a definite leak at exit
        return 0;
    }
    fprintf (stderr, "usage: ff-canary serve|exit-on-term N|ignore-term|overflow [MS]|"
                     "ubsan [MS]|leak-on-term\n");
    return 64;
}
