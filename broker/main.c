/*  main.c - footfall-broker: parse the options, start the broker actor,
    wait for SIGTERM or SIGINT, and let the actor drain before exiting.

    Everything else is the actor's (broker.h), so tests run the same broker
    in-process.
*/
#include "broker.h"
#include "broker_log.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/signalfd.h>
#include <unistd.h>

#define S_EXIT_USAGE 64
#define S_EXIT_START 69

static const char *s_help =
    "usage: footfall-broker --data DIR [options]\n"
    "\n"
    "The Footfall farm's broker: clients and workers connect to it (MDP/0.2 over\n"
    "ZeroMQ). It queues walk and query jobs fairly per client, routes each to a\n"
    "worker that holds its terrain's grid, requeues the jobs of dead workers, and\n"
    "keeps the content-addressed terrain store.\n"
    "\n"
    "options:\n"
    "  --bind ENDPOINT        where to listen (default tcp://127.0.0.1:5555)\n"
    "  --data DIR             the terrain store's directory (required; made when\n"
    "                         missing)\n"
    "  --heartbeat MS         heartbeat interval, both ways (default 2500); workers\n"
    "                         must use the same\n"
    "  --liveness N           silent intervals before a worker is gone (default 3)\n"
    "  --max-queue N          jobs queued in all before `busy` (default 10000)\n"
    "  --max-per-client N     jobs queued or running for one client (default 2000)\n"
    "  --max-message BYTES    largest frame accepted (default 64M)\n"
    "  --max-chunk BYTES      largest terrain chunk put or got (default 4M)\n"
    "  --max-points N         most samples in a stored terrain (default 50000000)\n"
    "  --store-limit BYTES    most bytes of terrains stored (default 20G)\n"
    "  --drain-timeout MS     how long SIGTERM waits for running jobs (default 30000)\n"
    "  --results-cache BYTES  recent replies kept to answer retries (default 64M)\n"
    "  --max-queue-bytes BYTES  request bytes held by queued and running jobs\n"
    "                         (default 1G)\n"
    "  --max-workers N        worker connections (default 4096)\n"
    "  --max-unsent BYTES     reply bytes one connection may leave unread before\n"
    "                         its jobs and terrain chunks are refused busy\n"
    "                         (default 64M)\n"
    "  --max-unsent-total BYTES  the same for all connections' terrain chunks\n"
    "                         (default 1G)\n"
    "  --max-steps N          most steps in one walk job, refused too_large\n"
    "                         before it is queued (default 100000)\n"
    "  --max-queries N        most queries in one batch, likewise (default 100000)\n"
    "  --curve                CURVE: encrypt every connection and accept only the\n"
    "                         clients and workers whose public certificates are in\n"
    "                         --allow (docs/security.md); needs --cert and --allow\n"
    "  --cert FILE            the broker's certificate, with its secret key\n"
    "                         (footfall keygen NAME writes NAME and NAME_secret)\n"
    "  --allow DIR            the directory of allowed public certificates (read\n"
    "                         again when it changes)\n"
    "  --http ADDRESS         serve the dashboard: a status page at /, the status\n"
    "                         as JSON at /status (what `footfall status --json`\n"
    "                         prints), Prometheus metrics at /metrics; ADDRESS is\n"
    "                         PORT (on 127.0.0.1), HOST:PORT or [IPV6]:PORT; off\n"
    "                         by default; no authentication (docs/broker.md)\n"
    "  --verbose              a log line for every message\n"
    "  --help                 this text\n"
    "\n"
    "BYTES may end in K, M, G or T (powers of 1024). Binding to anything but\n"
    "loopback without --curve prints a warning, and so does --http beyond\n"
    "loopback. Logs go to stderr; every worker lost (its connection closed, or\n"
    "silent past --liveness) is logged with its id, name, host and pid and the\n"
    "jobs requeued. SIGTERM or SIGINT: new jobs are refused\n"
    "(shutting_down), running jobs may finish, workers are sent DISCONNECT, and\n"
    "the broker exits 0.\n";

//  A count or a size: digits, and for sizes an optional K, M, G or T.
//  0 with *value, or -1 when the text is not one.
static int
s_parse_number (const char *text, bool sizes, uint64_t *value)
{
    if (!isdigit ((unsigned char) text[0]))
        return -1;
    errno = 0;
    char *end;
    unsigned long long number = strtoull (text, &end, 10);
    if (errno)
        return -1;
    int shift = 0;
    if (sizes && *end) {
        const char *units = "KMGT", *unit = strchr (units, toupper ((unsigned char) *end));
        if (!unit)
            return -1;
        shift = 10 * (int) (unit - units + 1);
        end++;
    }
    if (*end || (shift && number > (UINT64_MAX >> shift)))
        return -1;
    *value = (uint64_t) number << shift;
    return 0;
}

typedef enum
{
    S_BIND = 1000,
    S_DATA,
    S_HEARTBEAT,
    S_LIVENESS,
    S_MAX_QUEUE,
    S_MAX_PER_CLIENT,
    S_MAX_MESSAGE,
    S_MAX_CHUNK,
    S_MAX_POINTS,
    S_STORE_LIMIT,
    S_DRAIN_TIMEOUT,
    S_RESULTS_CACHE,
    S_MAX_QUEUE_BYTES,
    S_MAX_WORKERS,
    S_MAX_UNSENT,
    S_MAX_UNSENT_TOTAL,
    S_MAX_STEPS,
    S_MAX_QUERIES,
    S_CURVE,
    S_CERT,
    S_ALLOW,
    S_HTTP,
    S_VERBOSE,
    S_HELP
} s_option_t;

static const struct option s_options[] = {
    {"bind", required_argument, NULL, S_BIND},
    {"data", required_argument, NULL, S_DATA},
    {"heartbeat", required_argument, NULL, S_HEARTBEAT},
    {"liveness", required_argument, NULL, S_LIVENESS},
    {"max-queue", required_argument, NULL, S_MAX_QUEUE},
    {"max-per-client", required_argument, NULL, S_MAX_PER_CLIENT},
    {"max-message", required_argument, NULL, S_MAX_MESSAGE},
    {"max-chunk", required_argument, NULL, S_MAX_CHUNK},
    {"max-points", required_argument, NULL, S_MAX_POINTS},
    {"store-limit", required_argument, NULL, S_STORE_LIMIT},
    {"drain-timeout", required_argument, NULL, S_DRAIN_TIMEOUT},
    {"results-cache", required_argument, NULL, S_RESULTS_CACHE},
    {"max-queue-bytes", required_argument, NULL, S_MAX_QUEUE_BYTES},
    {"max-workers", required_argument, NULL, S_MAX_WORKERS},
    {"max-unsent", required_argument, NULL, S_MAX_UNSENT},
    {"max-unsent-total", required_argument, NULL, S_MAX_UNSENT_TOTAL},
    {"max-steps", required_argument, NULL, S_MAX_STEPS},
    {"max-queries", required_argument, NULL, S_MAX_QUERIES},
    {"curve", no_argument, NULL, S_CURVE},
    {"cert", required_argument, NULL, S_CERT},
    {"allow", required_argument, NULL, S_ALLOW},
    {"http", required_argument, NULL, S_HTTP},
    {"verbose", no_argument, NULL, S_VERBOSE},
    {"help", no_argument, NULL, S_HELP},
    {NULL, 0, NULL, 0},
};

//  Store one numeric option. -1 when the value is not a number or does not
//  fit the field.
static int
s_set_number (broker_config_t *config, int option, const char *text)
{
    bool sizes = option == S_MAX_MESSAGE || option == S_MAX_CHUNK || option == S_STORE_LIMIT
                 || option == S_RESULTS_CACHE || option == S_MAX_QUEUE_BYTES
                 || option == S_MAX_UNSENT || option == S_MAX_UNSENT_TOTAL;
    uint64_t value;
    if (s_parse_number (text, sizes, &value))
        return -1;
    bool is_int = option == S_HEARTBEAT || option == S_LIVENESS || option == S_DRAIN_TIMEOUT;
    if ((is_int && value > 100000000) || value > SIZE_MAX)
        return -1;
    switch (option) {
        case S_HEARTBEAT:
            config->heartbeat_ms = (int) value;
            break;
        case S_LIVENESS:
            config->liveness = (int) value;
            break;
        case S_DRAIN_TIMEOUT:
            config->drain_timeout_ms = (int) value;
            break;
        case S_MAX_QUEUE:
            config->max_queue = (size_t) value;
            break;
        case S_MAX_PER_CLIENT:
            config->max_per_client = (size_t) value;
            break;
        case S_MAX_MESSAGE:
            config->max_message = (size_t) value;
            break;
        case S_MAX_CHUNK:
            config->max_chunk = (size_t) value;
            break;
        case S_MAX_POINTS:
            config->max_points = (size_t) value;
            break;
        case S_MAX_WORKERS:
            config->max_workers = (size_t) value;
            break;
        case S_STORE_LIMIT:
            config->store_limit = value;
            break;
        case S_RESULTS_CACHE:
            config->results_cache = value;
            break;
        case S_MAX_QUEUE_BYTES:
            config->max_queue_bytes = value;
            break;
        case S_MAX_UNSENT:
            config->max_unsent = value;
            break;
        case S_MAX_UNSENT_TOTAL:
            config->max_unsent_total = value;
            break;
        case S_MAX_STEPS:
            config->max_steps = (size_t) value;
            break;
        case S_MAX_QUERIES:
            config->max_queries = (size_t) value;
            break;
        default:
            return -1;
    }
    return 0;
}

//  Parse the command line into config. 0 to run, 1 when --help was
//  printed, -1 after a usage error was printed.
static int
s_parse (int argc, char **argv, broker_config_t *config)
{
    int option, index = -1;
    opterr = 0;
    while ((option = getopt_long (argc, argv, ":", s_options, &index)) != -1) {
        char name[40];
        if (index >= 0)
            snprintf (name, sizeof name, "--%s", s_options[index].name);
        else
            snprintf (name, sizeof name, "%.39s",
                      optind > 0 && optind <= argc ? argv[optind - 1] : "?");
        index = -1;
        if (option == S_HELP) {
            fputs (s_help, stdout);
            return fflush (stdout) == 0 ? 1 : -1;
        } else if (option == S_VERBOSE)
            config->verbose = true;
        else if (option == S_CURVE)
            config->curve = true;
        else if (option == S_BIND || option == S_DATA || option == S_CERT || option == S_ALLOW
                 || option == S_HTTP) {
            char *field = option == S_BIND   ? config->endpoint
                          : option == S_DATA ? config->data_dir
                          : option == S_CERT ? config->cert
                          : option == S_HTTP ? config->http
                                             : config->allow;
            //  data_dir, cert and allow are the same size
            size_t size = option == S_BIND   ? sizeof config->endpoint
                          : option == S_HTTP ? sizeof config->http
                                             : sizeof config->data_dir;
            if (strlen (optarg) >= size) {
                fprintf (stderr, "footfall-broker: %s: too long\n", name);
                return -1;
            }
            //  an empty value would quietly mean "no dashboard"
            if (option == S_HTTP && !*optarg) {
                fprintf (stderr, "footfall-broker: --http: needs PORT or HOST:PORT\n");
                return -1;
            }
            snprintf (field, size, "%s", optarg);
        } else if (option == '?' || option == ':') {
            fprintf (stderr, "footfall-broker: %s: %s (see --help)\n", name,
                     option == ':' ? "needs a value"
                                   : "an unknown option, or the start of more than one (write "
                                     "the whole name)");
            return -1;
        } else if (s_set_number (config, option, optarg)) {
            fprintf (stderr, "footfall-broker: %s: '%s' is not a valid value\n", name, optarg);
            return -1;
        }
    }
    if (optind < argc) {
        fprintf (stderr, "footfall-broker: unexpected argument '%s' (see --help)\n", argv[optind]);
        return -1;
    }
    return 0;
}

//  Wait for SIGTERM or SIGINT (true), or for the actor to end by itself
//  (false). The signals are blocked in every thread and read from a
//  signalfd, so no thread is interrupted in a blocking call.
static bool
s_wait_for_signal (zactor_t *broker, int signals)
{
    while (true) {
        zmq_pollitem_t items[] = {
            {NULL, signals, ZMQ_POLLIN, 0},
            {zsock_resolve (broker), 0, ZMQ_POLLIN, 0},
        };
        if (zmq_poll (items, 2, -1) < 0) {
            if (errno == EINTR)
                continue;
            return false;
        }
        if (items[0].revents & ZMQ_POLLIN) {
            struct signalfd_siginfo info;
            if (read (signals, &info, sizeof info) == (ssize_t) sizeof info) {
                broker_log ("%s: stopping", strsignal ((int) info.ssi_signo));
                return true;
            }
        }
        if (items[1].revents & ZMQ_POLLIN)
            return false;
    }
}

int
main (int argc, char **argv)
{
    broker_config_t config;
    broker_config_defaults (&config);
    int parsed = s_parse (argc, argv, &config);
    if (parsed)
        return parsed > 0 ? 0 : S_EXIT_USAGE;
    char error[512];
    if (broker_config_check (&config, error, sizeof error)) {
        fprintf (stderr, "footfall-broker: %s\n", error);
        return S_EXIT_USAGE;
    }
    //  Before any thread exists, so every thread inherits the mask.
    sigset_t set;
    sigemptyset (&set);
    sigaddset (&set, SIGTERM);
    sigaddset (&set, SIGINT);
    pthread_sigmask (SIG_BLOCK, &set, NULL);
    signal (SIGPIPE, SIG_IGN);
    zsys_handler_set (NULL);
    int signals = signalfd (-1, &set, SFD_CLOEXEC);
    if (signals < 0) {
        fprintf (stderr, "footfall-broker: signalfd: %s\n", strerror (errno));
        return S_EXIT_START;
    }
    zactor_t *broker = broker_start (&config, error, sizeof error);
    if (!broker) {
        fprintf (stderr, "footfall-broker: %s\n", error);
        close (signals);
        return S_EXIT_START;
    }
    bool signalled = s_wait_for_signal (broker, signals);
    zactor_destroy (&broker); //  $TERM: the actor drains, then returns
    close (signals);
    return signalled ? 0 : S_EXIT_START;
}
