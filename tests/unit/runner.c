/*  runner.c - runs the unit tests, each in its own process with a deadline.

    footfall-unit [--quick] [--list] [--no-fork] [--timeout SECONDS] [NAME...]

    NAME selects tests whose name starts with it. The last line printed is
    the summary CI reads: "N passed, N failed".

    In an AddressSanitizer build each test's process ends with a leak check
    (LeakSanitizer): the child leaves by _exit, which skips the check ASan
    would make at exit, so a leak would otherwise pass unseen.
*/
#include "ff_test.h"

#if defined(__SANITIZE_ADDRESS__)
#    define S_LEAK_CHECK 1
#elif defined(__has_feature)
#    if __has_feature(address_sanitizer)
#        define S_LEAK_CHECK 1
#    endif
#endif
#ifdef S_LEAK_CHECK
#    include <sanitizer/lsan_interface.h>
#endif

#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

typedef struct
{
    const char *name;
    void (*run) (void);
} s_test_t;

static const s_test_t s_tests[] = {
#define FF_TEST(name) {#name, test_##name},
#include FF_TEST_LIST
#undef FF_TEST
};

static bool s_quick = false;
static char s_scratch[512];
static char s_data[512];

void
ff_test_fail (const char *file, int line, const char *format, ...)
{
    fprintf (stderr, "    %s:%d: ", file, line);
    va_list args;
    va_start (args, format);
    vfprintf (stderr, format, args);
    va_end (args);
    fprintf (stderr, "\n");
    fflush (stderr);
    exit (1);
}

bool
ff_test_quick (void)
{
    return s_quick;
}

//  Paths come from a ring of buffers, so a test can hold several at once.
static const char *
s_join (const char *dir, const char *name)
{
    static _Thread_local char paths[8][1024];
    static _Thread_local int next;
    char *path = paths[next++ % 8];
    snprintf (path, sizeof paths[0], "%s/%s", dir, name);
    return path;
}

const char *
ff_test_path (const char *name)
{
    return s_join (s_scratch, name);
}

const char *
ff_test_data (const char *name)
{
    return s_join (s_data, name);
}

static double
s_now (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

//  The exit status of a test that returned: 0, or 1 when LeakSanitizer
//  found memory it no longer reaches (the report is on stderr). A no-op
//  without ASan, and when ASAN_OPTIONS says detect_leaks=0.
static int
s_leak_status (void)
{
#ifdef S_LEAK_CHECK
    if (__lsan_do_recoverable_leak_check ()) {
        fprintf (stderr, "    leaked memory: LeakSanitizer's report above\n");
        return 1;
    }
#endif
    return 0;
}

//  Run one test in a child; 0 when it passed.
static int
s_run_forked (const s_test_t *test, int timeout)
{
    fflush (stdout);
    pid_t pid = fork ();
    if (pid < 0) {
        fprintf (stderr, "    fork: %s\n", strerror (errno));
        return -1;
    }
    if (pid == 0) {
        alarm ((unsigned) timeout); //  a hang ends in SIGALRM, reported below
        test->run ();
        int status = s_leak_status ();
        fflush (NULL);
        _exit (status);
    }
    int status = 0;
    while (waitpid (pid, &status, 0) < 0 && errno == EINTR)
        ;
    if (WIFEXITED (status))
        return WEXITSTATUS (status) == 0 ? 0 : -1;
    if (WIFSIGNALED (status)) {
        int sig = WTERMSIG (status);
        fprintf (stderr, "    killed by signal %d (%s)%s\n", sig, strsignal (sig),
                 sig == SIGALRM ? ": the deadline passed" : "");
    }
    return -1;
}

static bool
s_selected (const char *name, int argc, char **argv, int first)
{
    if (first >= argc)
        return true;
    for (int i = first; i < argc; i++)
        if (strncmp (name, argv[i], strlen (argv[i])) == 0)
            return true;
    return false;
}

int
main (int argc, char **argv)
{
    bool fork_tests = true, list = false;
    int timeout = 120, first = 1;
    for (; first < argc && argv[first][0] == '-'; first++) {
        if (strcmp (argv[first], "--quick") == 0)
            s_quick = true;
        else if (strcmp (argv[first], "--no-fork") == 0)
            fork_tests = false;
        else if (strcmp (argv[first], "--list") == 0)
            list = true;
        else if (strcmp (argv[first], "--timeout") == 0 && first + 1 < argc)
            timeout = atoi (argv[++first]);
        else {
            fprintf (stderr, "usage: %s [--quick] [--list] [--no-fork] [--timeout S] [NAME...]\n",
                     argv[0]);
            return 64;
        }
    }
    if (getenv ("FF_TEST_QUICK"))
        s_quick = true;
    const char *data = getenv ("FF_TEST_DATA");
    snprintf (s_data, sizeof s_data, "%s", data ? data : "tests/data");
    snprintf (s_scratch, sizeof s_scratch, "%s/footfall-unit.XXXXXX",
              getenv ("TMPDIR") ? getenv ("TMPDIR") : "/tmp");
    if (!mkdtemp (s_scratch)) {
        fprintf (stderr, "cannot make a scratch directory: %s\n", strerror (errno));
        return 1;
    }
    size_t count = sizeof s_tests / sizeof s_tests[0];
    int passed = 0, failed = 0;
    for (size_t i = 0; i < count; i++) {
        const s_test_t *test = &s_tests[i];
        if (!s_selected (test->name, argc, argv, first))
            continue;
        if (list) {
            printf ("%s\n", test->name);
            continue;
        }
        double start = s_now ();
        int rc;
        if (fork_tests)
            rc = s_run_forked (test, timeout);
        else {
            test->run ();
            rc = s_leak_status () ? -1 : 0;
        }
        double elapsed = s_now () - start;
        printf ("%s %-44s %7.3f s\n", rc == 0 ? "ok  " : "FAIL", test->name, elapsed);
        fflush (stdout);
        if (rc == 0)
            passed++;
        else
            failed++;
    }
    char command[600];
    snprintf (command, sizeof command, "rm -rf '%s'", s_scratch);
    if (system (command) != 0)
        fprintf (stderr, "could not remove %s\n", s_scratch);
    if (!list)
        printf ("%d passed, %d failed\n", passed, failed);
    return failed ? 1 : 0;
}
