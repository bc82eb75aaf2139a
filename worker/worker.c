/*  worker.c - the worker process's object: its context, its connections. */
#include "worker.h"

#include "worker_context.h"
#include "worker_slot.h"
#include "worker_terrain.h"

#include "ff_log.h"

#include <czmq.h>
#include <errno.h>
#include <sodium.h>
#include <stdarg.h>
#include <unistd.h>

struct worker
{
    worker_context_t ctx;
    int threads;
    zactor_t **slots; //  threads connections
};

//  One text for --help and docs/worker.md (a unit test holds them together).
static const char s_help[] =
    "footfall-worker - run Footfall's walks and queries for a broker\n"
    "\n"
    "Usage: footfall-worker [--connect ENDPOINT] [OPTIONS]\n"
    "\n"
    "Connects to a footfall-broker as --threads MDP/0.2 workers sharing one\n"
    "cache of built grids, fetches the terrains its jobs name from the\n"
    "broker's store, and serves until SIGTERM or SIGINT, when it says\n"
    "DISCONNECT on every connection and exits 0.\n"
    "\n"
    "Options:\n"
    "  --connect ENDPOINT     the broker (default tcp://127.0.0.1:5555)\n"
    "  --threads N            connections, each running one job at a time,\n"
    "                         1 to 256 (default: the cores)\n"
    "  --cache-mb M           megabytes of built grids to keep, least recently\n"
    "                         used out first (default 1024)\n"
    "  --heartbeat MS         heartbeat interval, as the broker's --heartbeat,\n"
    "                         10 to 3600000 (default 2500)\n"
    "  --liveness N           the broker is gone after N silent intervals,\n"
    "                         1 to 100 (default 3)\n"
    "  --max-steps N          most steps in one walk job, refused too_large\n"
    "                         (default 100000)\n"
    "  --max-queries N        most queries in one batch (default 100000)\n"
    "  --curve                CURVE: encrypt and authenticate every connection\n"
    "                         to the broker (docs/security.md); needs --cert\n"
    "                         and --server-key\n"
    "  --cert FILE            this worker's certificate, with its secret key\n"
    "                         (footfall keygen NAME writes NAME and NAME_secret;\n"
    "                         the broker's --allow directory holds NAME)\n"
    "  --server-key FILE      the broker's public certificate\n"
    "  --name NAME            what the broker, footfall status, the dashboard\n"
    "                         and /metrics call this worker, beside its host\n"
    "                         and pid: 1 to 64 of [A-Za-z0-9_.-] (default none)\n"
    "  --verbose              log every job, not only connections and builds\n"
    "  --help                 this page\n"
    "\n"
    "Exit status: 0 after a signal, 64 for a usage error, 70 when the worker\n"
    "cannot start.\n";

const char *
worker_help (void)
{
    return s_help;
}

worker_config_t
worker_config_default (void)
{
    return (worker_config_t){
        .endpoint = "tcp://127.0.0.1:5555",
        .threads = 0,
        .cache_limit = (size_t) WORKER_DEFAULT_CACHE_MB << 20,
        .heartbeat_ms = FF_HEARTBEAT_INTERVAL_MS,
        .liveness = FF_HEARTBEAT_LIVENESS,
        .fetch_timeout_ms = 30000,
        .max_points = 0,
        .log_level = WORKER_LOG_NORMAL,
    };
}

//  As the broker's log lines (ff_log.h).
void
worker_log (const worker_context_t *ctx, worker_log_level_t level, const char *format, ...)
{
    if (ctx->config.log_level < level)
        return;
    va_list args;
    va_start (args, format);
    ff_log_line ("footfall-worker", format, args);
    va_end (args);
}

//  The cores, as the default thread count.
static int
s_cores (void)
{
    long cores = sysconf (_SC_NPROCESSORS_ONLN);
    if (cores < 1)
        return 1;
    return cores > WORKER_MAX_THREADS ? WORKER_MAX_THREADS : (int) cores;
}

//  Bounds on every option, each refusal naming it.
static int
s_check (const worker_config_t *config, ff_err_t *err)
{
    if (!config->endpoint || !*config->endpoint || strlen (config->endpoint) >= WORKER_ENDPOINT_MAX)
        return ff_err_set (err, FF_EINVAL, "endpoint: 1 to %d characters", WORKER_ENDPOINT_MAX - 1);
    if (config->threads < 0 || config->threads > WORKER_MAX_THREADS)
        return ff_err_set (err, FF_EINVAL, "threads: 1 to %d (0: the cores)", WORKER_MAX_THREADS);
    if (config->cache_limit == 0)
        return ff_err_set (err, FF_EINVAL, "cache: at least 1 MB");
    if (config->heartbeat_ms < WORKER_MIN_HEARTBEAT_MS
        || config->heartbeat_ms > WORKER_MAX_HEARTBEAT_MS)
        return ff_err_set (err, FF_EINVAL, "heartbeat: %d to %d ms", WORKER_MIN_HEARTBEAT_MS,
                           WORKER_MAX_HEARTBEAT_MS);
    if (config->liveness < 1 || config->liveness > WORKER_MAX_LIVENESS)
        return ff_err_set (err, FF_EINVAL, "liveness: 1 to %d intervals", WORKER_MAX_LIVENESS);
    if (config->fetch_timeout_ms < 1)
        return ff_err_set (err, FF_EINVAL, "fetch timeout: at least 1 ms");
    if (config->max_steps > FF_WALK_MAX_STEPS)
        return ff_err_set (err, FF_EINVAL, "--max-steps: 1 to %d", FF_WALK_MAX_STEPS);
    if (config->max_queries > WORKER_MAX_QUERIES)
        return ff_err_set (err, FF_EINVAL, "--max-queries: 1 to %d", WORKER_MAX_QUERIES);
    if (config->name && !ff_proto_job_id_is_valid (config->name))
        return ff_err_set (err, FF_EINVAL,
                           "--name: '%.80s' is not 1 to 64 characters of "
                           "[A-Za-z0-9_.-]",
                           config->name);
    if (!config->curve && (config->cert || config->server_key))
        return ff_err_set (err, FF_EINVAL, "%s: only with --curve",
                           config->cert ? "--cert" : "--server-key");
    if (config->curve && (!config->cert || !config->server_key))
        return ff_err_set (err, FF_EINVAL, "--curve: needs %s",
                           !config->cert ? "--cert MY_CERT (footfall keygen writes one)"
                                         : "--server-key BROKER_PUBLIC_CERT");
    return 0;
}

//  How long a CURVE probe waits for its handshake (below).
#define S_PROBE_HANDSHAKE_MS 250

//  Check the endpoint by connecting a throwaway socket to it: ZeroMQ knows
//  best what it takes. The socket may reach the broker before it closes.
//  With --curve it is a CURVE client like the rest, and waits a moment for
//  its handshake to finish (ZMQ_IMMEDIATE: writable once it has): a probe
//  gone in the middle of one is logged by a --curve broker as a refused
//  connection, at every worker's start.
static int
s_probe (const worker_config_t *config, const ff_curve_cert_t *cert, const char *server_key,
         ff_err_t *err)
{
    zsock_t *probe = zsock_new (ZMQ_DEALER);
    if (probe && config->curve) {
        ff_curve_client_apply (probe, cert, server_key);
        zsock_set_immediate (probe, 1);
    }
    int rc = probe ? zsock_connect (probe, "%s", config->endpoint) : -1;
    if (rc == 0 && config->curve) {
        zmq_pollitem_t item = {zsock_resolve (probe), 0, ZMQ_POLLOUT, 0};
        zmq_poll (&item, 1, S_PROBE_HANDSHAKE_MS);
    }
    zsock_destroy (&probe);
    if (rc)
        return ff_err_set (err, FF_EINVAL, "endpoint: \"%s\" is not a ZeroMQ endpoint",
                           config->endpoint);
    return 0;
}

//  The process's id: random, so that two workers on one host never share
//  one, and made once, so that all its connections report the same.
static int
s_make_id (char id[WORKER_ID_HEX])
{
    unsigned char bytes[(WORKER_ID_HEX - 1) / 2];
    if (sodium_init () < 0)
        return -1;
    randombytes_buf (bytes, sizeof bytes);
    sodium_bin2hex (id, WORKER_ID_HEX, bytes, sizeof bytes);
    return 0;
}

static void
s_evicted (void *arg, const char *id, size_t bytes)
{
    worker_log (arg, WORKER_LOG_NORMAL, "terrain %s: evicted (%.1f MB)", id, worker_mb (bytes));
}

static int
s_context_init (worker_context_t *ctx, const worker_config_t *config)
{
    ctx->stop_signal[0] = ctx->stop_signal[1] = -1;
    ctx->config = *config;
    snprintf (ctx->endpoint, sizeof ctx->endpoint, "%s", config->endpoint);
    ctx->config.endpoint = ctx->endpoint;
    ctx->config.threads = config->threads ? config->threads : s_cores ();
    ctx->limits = ff_proto_limits_default ();
    if (config->max_steps)
        ctx->limits.max_steps = config->max_steps;
    if (config->max_queries)
        ctx->limits.max_queries = config->max_queries;
    atomic_init (&ctx->stopping, false);
    if (pipe (ctx->stop_signal) || s_make_id (ctx->id))
        return -1;
    //  Who this is, for the people reading the broker's log and status.
    char host[256] = "";
    if (gethostname (host, sizeof host - 1) != 0)
        host[0] = '\0';
    host[sizeof host - 1] = '\0';
    ff_proto_safe_id (host, ctx->host);
    ff_proto_safe_id (config->name, ctx->name);
    ctx->config.name = ctx->name;
    ctx->pid = (int) getpid ();
    worker_cache_hooks_t hooks = {.load = worker_terrain_load, .evicted = s_evicted, .arg = ctx};
    ctx->cache = worker_cache_new (config->cache_limit, &hooks);
    return ctx->cache ? 0 : -1;
}

worker_t *
worker_new (const worker_config_t *config, ff_err_t *err)
{
    if (s_check (config, err))
        return NULL;
    ff_curve_cert_t cert, server;
    memset (&cert, 0, sizeof cert);
    memset (&server, 0, sizeof server);
    if (config->curve) {
        char message[FF_ERR_MESSAGE_MAX];
        if (ff_curve_cert_load (config->cert, true, &cert, err)
            || ff_curve_cert_load (config->server_key, false, &server, err)) {
            snprintf (message, sizeof message, "%s", err->message);
            ff_err_set (err, FF_EINVAL, "%s %s",
                        cert.public_key[0] && cert.secret_key[0] ? "--server-key" : "--cert",
                        message);
            ff_curve_cert_wipe (&cert);
            return NULL;
        }
    }
    if (s_probe (config, &cert, server.public_key, err)) {
        ff_curve_cert_wipe (&cert);
        return NULL;
    }
    worker_t *self = calloc (1, sizeof *self);
    if (!self || s_context_init (&self->ctx, config)) {
        ff_curve_cert_wipe (&cert);
        ff_err_set (err, FF_ENOMEM, "out of memory, or no source of random numbers");
        worker_destroy (&self);
        return NULL;
    }
    worker_context_t *ctx = &self->ctx;
    ctx->curve = config->curve;
    ctx->cert = cert; //  kept for every reconnect, wiped by worker_destroy
    ff_curve_cert_wipe (&cert);
    snprintf (ctx->server_key, sizeof ctx->server_key, "%s", server.public_key);
    ctx->config.cert = ctx->config.server_key = NULL; //  the caller's strings are not kept
    worker_log (ctx, WORKER_LOG_NORMAL,
                "worker %s: %d connections to %s, a %.0f MB cache, heartbeat %d ms x %d", ctx->id,
                ctx->config.threads, ctx->endpoint, worker_mb (config->cache_limit),
                ctx->config.heartbeat_ms, ctx->config.liveness);
    self->slots = calloc ((size_t) ctx->config.threads, sizeof *self->slots);
    for (int i = 0; self->slots && i < ctx->config.threads; i++, self->threads++)
        if (!(self->slots[i] = worker_slot_new (ctx, i)))
            break;
    if (self->threads < ctx->config.threads) {
        ff_err_set (err, FF_EINTERNAL, "cannot start %d connections", ctx->config.threads);
        worker_destroy (&self);
        return NULL;
    }
    return self;
}

void
worker_destroy (worker_t **self_p)
{
    if (!self_p || !*self_p)
        return;
    worker_t *self = *self_p;
    if (self->ctx.cache)
        worker_log (&self->ctx, WORKER_LOG_NORMAL, "worker %s: stopping", self->ctx.id);
    atomic_store (&self->ctx.stopping, true); //  fetches give up, so jobs end soon
    for (int i = 0; i < self->threads; i++)
        zstr_send (self->slots[i], "STOP"); //  every DISCONNECT goes out before any wait
    //  A connection running a job hears STOP through its watch thread, which
    //  follows the connection's sockets only once a job has run a while.
    ssize_t written = -1;
    while (self->ctx.stop_signal[1] >= 0 && written < 0) {
        written = write (self->ctx.stop_signal[1], "", 1);
        if (written < 0 && errno != EINTR)
            break;
    }
    for (int i = 0; i < self->threads; i++)
        zactor_destroy (&self->slots[i]);
    free (self->slots);
    for (int i = 0; i < 2; i++)
        if (self->ctx.stop_signal[i] >= 0)
            close (self->ctx.stop_signal[i]);
    if (self->ctx.cache)
        worker_log (&self->ctx, WORKER_LOG_NORMAL, "worker %s: stopped", self->ctx.id);
    worker_cache_destroy (&self->ctx.cache);
    ff_curve_cert_wipe (&self->ctx.cert);
    free (self);
    *self_p = NULL;
}

const char *
worker_id (const worker_t *self)
{
    return self->ctx.id;
}

int
worker_threads (const worker_t *self)
{
    return self->threads;
}
