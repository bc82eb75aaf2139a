/*  main.c - footfall-worker: parse the arguments, run the worker until
    SIGTERM or SIGINT. Everything else is the worker object (worker.h), which
    the tests run in-process.
*/
#include "worker.h"

#include "ff_walk.h"

#include <czmq.h>
#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define S_EXIT_USAGE 64 //  sysexits(3), as the footfall command
#define S_EXIT_SOFTWARE 70

static int s_usage (const char *format, ...) __attribute__ ((format (printf, 1, 2)));

static int
s_usage (const char *format, ...)
{
    char text[512];
    va_list args;
    va_start (args, format);
    vsnprintf (text, sizeof text, format, args);
    va_end (args);
    fprintf (stderr, "footfall-worker: %s\nTry 'footfall-worker --help'.\n", text);
    return S_EXIT_USAGE;
}

//  A whole decimal integer in [lo, hi]; -1 otherwise.
static int
s_integer (const char *text, long lo, long hi, long *value)
{
    char *end = NULL;
    errno = 0;
    long parsed = strtol (text, &end, 10);
    if (errno || end == text || *end || parsed < lo || parsed > hi)
        return -1;
    *value = parsed;
    return 0;
}

//  Options that take an integer, with their bounds.
static int
s_integer_option (const char *option, const char *text, worker_config_t *config)
{
    long value = 0;
    if (streq (option, "--threads") && s_integer (text, 1, WORKER_MAX_THREADS, &value) == 0)
        config->threads = (int) value;
    else if (streq (option, "--cache-mb") && s_integer (text, 1, 1L << 24, &value) == 0)
        config->cache_limit = (size_t) value << 20;
    else if (streq (option, "--heartbeat")
             && s_integer (text, WORKER_MIN_HEARTBEAT_MS, WORKER_MAX_HEARTBEAT_MS, &value) == 0)
        config->heartbeat_ms = (int) value;
    else if (streq (option, "--liveness") && s_integer (text, 1, WORKER_MAX_LIVENESS, &value) == 0)
        config->liveness = (int) value;
    else if (streq (option, "--max-steps") && s_integer (text, 1, FF_WALK_MAX_STEPS, &value) == 0)
        config->max_steps = (size_t) value;
    else if (streq (option, "--max-queries")
             && s_integer (text, 1, WORKER_MAX_QUERIES, &value) == 0)
        config->max_queries = (size_t) value;
    else
        return -1;
    return 0;
}

//  0 to run, a exit status to exit with (-1: --help, exit 0).
static int
s_parse (int argc, char **argv, worker_config_t *config)
{
    for (int i = 1; i < argc; i++) {
        const char *option = argv[i];
        if (streq (option, "--help") || streq (option, "-h")) {
            fputs (worker_help (), stdout);
            return -1;
        }
        if (streq (option, "--verbose")) {
            config->log_level = WORKER_LOG_VERBOSE;
            continue;
        }
        if (streq (option, "--curve")) {
            config->curve = true;
            continue;
        }
        bool takes_value = streq (option, "--connect") || streq (option, "--threads")
                           || streq (option, "--cache-mb") || streq (option, "--heartbeat")
                           || streq (option, "--liveness") || streq (option, "--max-steps")
                           || streq (option, "--max-queries") || streq (option, "--cert")
                           || streq (option, "--server-key") || streq (option, "--name");
        if (!takes_value)
            return s_usage ("unknown option '%s'", option);
        if (i + 1 >= argc)
            return s_usage ("%s needs a value", option);
        const char *text = argv[++i];
        if (streq (option, "--connect"))
            config->endpoint = text;
        else if (streq (option, "--cert"))
            config->cert = text;
        else if (streq (option, "--server-key"))
            config->server_key = text;
        else if (streq (option, "--name"))
            config->name = text;
        else if (s_integer_option (option, text, config))
            return s_usage ("%s: out of range or not a whole number (see --help)", option);
    }
    return 0;
}

int
main (int argc, char **argv)
{
    worker_config_t config = worker_config_default ();
    int rc = s_parse (argc, argv, &config);
    if (rc)
        return rc < 0 ? 0 : rc;

    //  Every thread inherits this mask, so the signals wait for sigwait below
    //  instead of interrupting a thread in the middle of a job.
    sigset_t signals;
    sigemptyset (&signals);
    sigaddset (&signals, SIGINT);
    sigaddset (&signals, SIGTERM);
    pthread_sigmask (SIG_BLOCK, &signals, NULL);
    zsys_handler_set (NULL);

    ff_err_t err;
    worker_t *worker = worker_new (&config, &err);
    if (!worker) {
        fprintf (stderr, "footfall-worker: %s\n", err.message);
        return err.code == FF_EINVAL ? S_EXIT_USAGE : S_EXIT_SOFTWARE;
    }
    int caught = 0;
    while (sigwait (&signals, &caught) != 0)
        ;
    worker_destroy (&worker);
    return 0;
}
