/*  cmd_serve.c - footfall serve: a farm on this machine, in one command.

    A broker and a pool of worker threads in this process, for an artist
    without a farm: Maya, Blender and scripts then share one terrain cache
    and one set of built grids through --server, and ^C stops it cleanly
    (the workers say DISCONNECT, the broker drains).
*/
#include "broker.h"
#include "cli.h"
#include "worker.h"

#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define S_COMMAND "serve"

//  The store's default home: $XDG_CACHE_HOME/footfall, else ~/.cache/footfall.
static void
s_default_store (char *path, size_t size)
{
    const char *cache = getenv ("XDG_CACHE_HOME"), *home = getenv ("HOME");
    if (cache && *cache)
        snprintf (path, size, "%s/footfall", cache);
    else
        snprintf (path, size, "%s/.cache/footfall", home && *home ? home : ".");
}

int
cli_cmd_serve (int argc, char **argv)
{
    static const struct option options[] = {{"bind", required_argument, 0, 'b'},
                                            {"data", required_argument, 0, 'd'},
                                            {"workers", required_argument, 0, 'w'},
                                            {"cache-mb", required_argument, 0, 'c'},
                                            {"verbose", no_argument, 0, 'v'},
                                            {"help", no_argument, 0, 'h'},
                                            {0, 0, 0, 0}};
    broker_config_t config;
    broker_config_defaults (&config);
    worker_config_t workers = worker_config_default ();
    long value;
    int c;
    opterr = 0;
    optind = 1;
    s_default_store (config.data_dir, sizeof config.data_dir);
    while ((c = getopt_long (argc, argv, ":h", options, NULL)) != -1) {
        switch (c) {
            case 'b':
                if (strlen (optarg) >= sizeof config.endpoint)
                    return cli_usage (S_COMMAND, "--bind: too long");
                snprintf (config.endpoint, sizeof config.endpoint, "%s", optarg);
                break;
            case 'd':
                if (strlen (optarg) >= sizeof config.data_dir)
                    return cli_usage (S_COMMAND, "--data: too long");
                snprintf (config.data_dir, sizeof config.data_dir, "%s", optarg);
                break;
            case 'w':
                if (cli_parse_int (S_COMMAND, "--workers", optarg, 1, WORKER_MAX_THREADS, &value))
                    return CLI_USAGE;
                workers.threads = (int) value;
                break;
            case 'c':
                if (cli_parse_int (S_COMMAND, "--cache-mb", optarg, 1, 1 << 20, &value))
                    return CLI_USAGE;
                workers.cache_limit = (size_t) value << 20;
                break;
            case 'v':
                config.verbose = true;
                workers.log_level = WORKER_LOG_VERBOSE;
                break;
            case 'h':
                cli_help (S_COMMAND, stdout);
                return CLI_OK;
            case ':':
                return cli_usage (S_COMMAND, "%s needs a value", argv[optind - 1]);
            default:
                return cli_usage (S_COMMAND, "unknown option '%s'", argv[optind - 1]);
        }
    }
    if (optind != argc)
        return cli_usage (S_COMMAND, "unexpected argument '%s'", argv[optind]);
    char error[512];
    if (broker_config_check (&config, error, sizeof error))
        return cli_usage (S_COMMAND, "%s", error);
    //  the store's parent (~/.cache) may not exist yet
    char parent[sizeof config.data_dir];
    snprintf (parent, sizeof parent, "%s", config.data_dir);
    char *slash = strrchr (parent, '/');
    if (slash && slash != parent) {
        *slash = '\0';
        if (mkdir (parent, 0777) != 0 && errno != EEXIST)
            return cli_fail (CLI_CANTCREAT, "%s: %s", parent, strerror (errno));
    }

    //  Every thread started from here on inherits these blocked signals;
    //  this thread alone waits for them.
    sigset_t stop;
    sigemptyset (&stop);
    sigaddset (&stop, SIGINT);
    sigaddset (&stop, SIGTERM);
    pthread_sigmask (SIG_BLOCK, &stop, NULL);

    zactor_t *broker = broker_start (&config, error, sizeof error);
    if (!broker)
        return cli_fail (CLI_UNAVAILABLE, "the broker cannot start: %s", error);
    zstr_send (broker, "ENDPOINT");
    char *endpoint = zstr_recv (broker);
    workers.endpoint = endpoint;
    ff_err_t err;
    worker_t *pool = worker_new (&workers, &err);
    if (!pool) {
        zstr_free (&endpoint);
        zactor_destroy (&broker);
        return cli_fail (CLI_USAGE, "the workers cannot start: %s", err.message);
    }
    int threads = worker_threads (pool);
    fprintf (stderr,
             "footfall serve: broker on %s (store %s), %d worker thread%s sharing %zu MB "
             "of grids; use --server %s; ^C stops\n",
             endpoint, config.data_dir, threads, threads == 1 ? "" : "s", workers.cache_limit >> 20,
             endpoint);
    int signal_number = 0;
    sigwait (&stop, &signal_number);
    fprintf (stderr, "footfall serve: stopping (%s)\n", strsignal (signal_number));
    worker_destroy (&pool);
    zactor_destroy (&broker);
    zstr_free (&endpoint);
    return CLI_OK;
}
