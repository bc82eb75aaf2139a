/*  test_security.c - the pieces of issue 5's security that need no
    sockets: the peeks the broker limits steps and queries by, CURVE
    certificates as footfall keygen writes them, and the broker's checks of
    its --curve, --max-steps and --max-queries options.
*/
#include "ff_test.h"

#include "broker.h"
#include "broker_internal.h"
#include "ff_client.h"
#include "ff_mp.h"
#include "ff_proto.h"
#include "worker.h"

#include <czmq.h>
#include <sys/stat.h>
#include <unistd.h>

//  -------------------------------------------------------------------------
//  The peeks

static void
s_walk_body (int steps, bool with_params, ff_buf_t *out)
{
    ff_proto_walk_request_t request = {.params = ff_walk_params_default ()};
    snprintf (request.job, sizeof request.job, "peek-1");
    memset (request.terrain, 'a', FF_TERRAIN_ID_HEX - 1);
    request.rig = (char *) "{\"feet\":[]}";
    request.rig_length = strlen (request.rig);
    if (with_params)
        request.params.steps = steps;
    ff_buf_init (out, 0);
    FF_CHECK (ff_proto_walk_request_encode (&request, out) == 0);
}

//  A hand-made body {params: {steps: text or number}}.
static void
s_steps_body (const char *text, int64_t number, ff_buf_t *out)
{
    ff_buf_init (out, 0);
    ff_mp_write_map (out, 1);
    ff_mp_write_str (out, "params");
    ff_mp_write_map (out, 1);
    ff_mp_write_str (out, "steps");
    if (text)
        ff_mp_write_str (out, text);
    else
        ff_mp_write_int (out, number);
}

void
test_security_peek_steps_and_queries (void)
{
    ff_buf_t body;
    int64_t steps = -1;
    s_walk_body (12345, true, &body);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), 1);
    FF_CHECK_INT (steps, 12345);
    //  Every cut of the body: never a read past it, never a wrong count.
    for (size_t n = 0; n < body.length; n++) {
        uint8_t *copy = malloc (n ? n : 1);
        memcpy (copy, body.data, n);
        int64_t seen = -7;
        int rc = ff_proto_peek_steps (copy, n, &seen);
        FF_CHECK (rc == -1 || (rc == 1 && seen == 12345) || rc == 0);
        free (copy);
    }
    ff_buf_free (&body);
    //  The default steps are not written: absent, 0.
    s_walk_body (0, false, &body);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), 0);
    ff_buf_free (&body);

    //  A query batch: its count, from the array's header alone.
    ff_query_t queries[3];
    memset (queries, 0, sizeof queries);
    for (int i = 0; i < 3; i++) {
        queries[i].op = FF_QUERY_SNAP;
        queries[i].options.reach = NAN;
        queries[i].options.max_angle = NAN;
    }
    ff_proto_query_request_t request = {.count = 3, .queries = queries};
    snprintf (request.job, sizeof request.job, "peek-2");
    memset (request.terrain, 'b', FF_TERRAIN_ID_HEX - 1);
    ff_buf_init (&body, 0);
    FF_CHECK (ff_proto_query_request_encode (&request, &body) == 0);
    uint64_t count = 0;
    FF_CHECK_INT (ff_proto_peek_queries (body.data, body.length, &count), 1);
    FF_CHECK_INT (count, 3);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), 0);
    ff_buf_free (&body);

    //  Hand-made bodies: an enormous declared count is reported, not read
    //  (the array's elements are not there, and are never looked at).
    ff_buf_init (&body, 0);
    ff_mp_write_map (&body, 1);
    ff_mp_write_str (&body, "queries");
    uint8_t huge[] = {0xdd, 0x00, 0x10, 0x00, 0x00}; //  array 32, 1,048,576
    ff_buf_append (&body, huge, sizeof huge);
    FF_CHECK_INT (ff_proto_peek_queries (body.data, body.length, &count), -1);
    ff_buf_free (&body);
    //  steps that are not an integer, a body that is not a map, nothing.
    s_steps_body ("many", 0, &body);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), -1);
    ff_buf_free (&body);
    ff_buf_init (&body, 0);
    ff_mp_write_array (&body, 0);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), -1);
    FF_CHECK_INT (ff_proto_peek_queries (body.data, body.length, &count), -1);
    FF_CHECK_INT (ff_proto_peek_queries (NULL, 0, &count), -1);
    ff_buf_free (&body);
    //  More keys than a peek looks through: unreadable for it (the decoder
    //  then answers), never a long walk.
    ff_buf_init (&body, 0);
    ff_mp_write_map (&body, FF_PROTO_PEEK_KEYS + 1);
    for (int i = 0; i <= FF_PROTO_PEEK_KEYS; i++) {
        ff_mp_write_str (&body, "x");
        ff_mp_write_int (&body, i);
    }
    FF_CHECK_INT (ff_proto_peek_queries (body.data, body.length, &count), -1);
    ff_buf_free (&body);
    //  A negative count is reported as it is: the broker leaves it to the
    //  decoder's bad_request.
    s_steps_body (NULL, -5, &body);
    FF_CHECK_INT (ff_proto_peek_steps (body.data, body.length, &steps), 1);
    FF_CHECK_INT (steps, -5);
    ff_buf_free (&body);
}

//  -------------------------------------------------------------------------
//  Certificates

void
test_security_certificates_load_as_keygen_writes_them (void)
{
    zcert_t *cert = zcert_new ();
    FF_CHECK (cert);
    char pair[1024], secret[1100];
    snprintf (pair, sizeof pair, "%s", ff_test_path ("me"));
    snprintf (secret, sizeof secret, "%s_secret", pair);
    FF_CHECK (zcert_save (cert, pair) == 0);
    ff_curve_cert_t loaded;
    ff_err_t err;
    //  The public file: with NAME_secret beside it, the pair.
    FF_CHECK_MSG (ff_curve_cert_load (pair, true, &loaded, &err) == 0, "%s", err.message);
    FF_CHECK_STR (loaded.public_key, zcert_public_txt (cert));
    FF_CHECK_STR (loaded.secret_key, zcert_secret_txt (cert));
    FF_CHECK_MSG (ff_curve_cert_load (secret, true, &loaded, &err) == 0, "%s", err.message);
    FF_CHECK_STR (loaded.secret_key, zcert_secret_txt (cert));
    //  The public file alone: fine as a server key, refused as one's own.
    char alone[1024];
    snprintf (alone, sizeof alone, "%s", ff_test_path ("public-alone"));
    FF_CHECK (zcert_save_public (cert, alone) == 0);
    FF_CHECK (ff_curve_cert_load (alone, false, &loaded, &err) == 0);
    FF_CHECK_STR (loaded.public_key, zcert_public_txt (cert));
    FF_CHECK_STR (loaded.secret_key, "");
    FF_CHECK (ff_curve_cert_load (alone, true, &loaded, &err) == -1);
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, alone);
    FF_CHECK_CONTAINS (err.message, "no secret key");
    //  Missing, a directory, not a certificate, nothing given.
    FF_CHECK (ff_curve_cert_load (ff_test_path ("nowhere"), false, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "No such file or directory");
    FF_CHECK_CONTAINS (err.message, "nowhere");
    char directory[1024];
    snprintf (directory, sizeof directory, "%s", ff_test_path ("a-directory"));
    FF_CHECK (mkdir (directory, 0700) == 0);
    FF_CHECK (ff_curve_cert_load (directory, false, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "a-directory");
    const char *garbage = ff_test_path ("garbage");
    FILE *file = fopen (garbage, "wb");
    FF_CHECK (file);
    fputs ("curve\n    public-key = \"short\"\n\x01\x02\xff", file);
    fclose (file);
    FF_CHECK (ff_curve_cert_load (garbage, false, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "not a CURVE certificate");
    FF_CHECK (ff_curve_cert_load (NULL, false, &loaded, &err) == -1);
    FF_CHECK (ff_curve_cert_load ("", false, &loaded, &err) == -1);
    zcert_destroy (&cert);

    //  A client takes all three keys or none.
    ff_client_options_t options = ff_client_options_default ();
    options.endpoint = "tcp://127.0.0.1:1";
    options.curve_public_key = loaded.public_key; //  only one
    FF_CHECK (ff_client_new (&options, &err) == NULL);
    FF_CHECK_CONTAINS (err.message, "CURVE");
    options.curve_secret_key = "too short";
    options.curve_server_key = "also too short";
    FF_CHECK (ff_client_new (&options, &err) == NULL);
}

//  -------------------------------------------------------------------------
//  The broker's and the worker's checks of their options

void
test_security_broker_and_worker_check_their_options (void)
{
    zcert_t *cert = zcert_new ();
    char pair[1024], allow[1024];
    snprintf (pair, sizeof pair, "%s", ff_test_path ("broker"));
    snprintf (allow, sizeof allow, "%s", ff_test_path ("allowed"));
    FF_CHECK (zcert_save (cert, pair) == 0);
    FF_CHECK (mkdir (allow, 0700) == 0);
    zcert_destroy (&cert);

    broker_config_t config;
    char error[512];
    broker_config_defaults (&config);
    snprintf (config.data_dir, sizeof config.data_dir, "%s", ff_test_path ("store"));
    FF_CHECK (broker_config_check (&config, error, sizeof error) == 0);
    FF_CHECK_INT (config.max_steps, FF_WALK_MAX_STEPS);
    FF_CHECK_INT (config.max_queries, ff_proto_limits_default ().max_queries);

    broker_config_t c = config;
    c.curve = true;
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--cert");
    snprintf (c.cert, sizeof c.cert, "%s", pair);
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--allow");
    snprintf (c.allow, sizeof c.allow, "%s", ff_test_path ("nothing-here"));
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--allow");
    FF_CHECK_CONTAINS (error, "nothing-here");
    FF_CHECK_CONTAINS (error, "No such file or directory");
    snprintf (c.allow, sizeof c.allow, "%s", pair); //  a file, not a directory
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "not a directory");
    snprintf (c.allow, sizeof c.allow, "%s", allow);
    FF_CHECK_MSG (broker_config_check (&c, error, sizeof error) == 0, "%s", error);
    //  Its public certificate alone cannot serve.
    char secret[1100];
    snprintf (secret, sizeof secret, "%s_secret", pair);
    FF_CHECK (unlink (secret) == 0);
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--cert");
    FF_CHECK_CONTAINS (error, "no secret key");
    //  --cert or --allow without --curve.
    c.curve = false;
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "only with --curve");

    c = config;
    c.max_steps = 0;
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--max-steps");
    c.max_steps = FF_WALK_MAX_STEPS + 1;
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    c = config;
    c.max_queries = 0;
    FF_CHECK (broker_config_check (&c, error, sizeof error) == -1);
    FF_CHECK_CONTAINS (error, "--max-queries");

    //  The worker: the same pairs, refused before any thread starts.
    worker_config_t w = worker_config_default ();
    ff_err_t err;
    w.threads = 1;
    w.curve = true;
    FF_CHECK (worker_new (&w, &err) == NULL);
    FF_CHECK_CONTAINS (err.message, "--cert");
    w.cert = pair; //  its secret was removed above
    w.server_key = pair;
    FF_CHECK (worker_new (&w, &err) == NULL);
    FF_CHECK_INT (err.code, FF_EINVAL);
    FF_CHECK_CONTAINS (err.message, "--cert");
    FF_CHECK_CONTAINS (err.message, "no secret key");
    w.curve = false;
    FF_CHECK (worker_new (&w, &err) == NULL);
    FF_CHECK_CONTAINS (err.message, "only with --curve");
    w = worker_config_default ();
    w.max_steps = FF_WALK_MAX_STEPS + 1;
    FF_CHECK (worker_new (&w, &err) == NULL);
    FF_CHECK_CONTAINS (err.message, "--max-steps");
    //  The bind warning: judged on the address bound (zsock_last_endpoint
    //  writes an interface or a wildcard as its address).
    FF_CHECK (broker_endpoint_is_local ("tcp://127.0.0.1:5555"));
    FF_CHECK (broker_endpoint_is_local ("tcp://[::1]:5555"));
    FF_CHECK (broker_endpoint_is_local ("ipc:///tmp/broker.ipc"));
    FF_CHECK (broker_endpoint_is_local ("inproc://broker"));
    FF_CHECK (!broker_endpoint_is_local ("tcp://0.0.0.0:5555"));
    FF_CHECK (!broker_endpoint_is_local ("tcp://[::]:5555"));
    FF_CHECK (!broker_endpoint_is_local ("tcp://192.168.1.2:5555"));
    FF_CHECK (!broker_endpoint_is_local ("tcp://[::ffff:10.0.0.1]:5555"));
    //  The worker's endpoint probe started libzmq's threads; the runner
    //  ends a test with _exit: join them, so valgrind sees none left.
    zsys_shutdown ();
}

//  -------------------------------------------------------------------------
//  The certificate reader on files keygen never wrote

//  A file at the test's path `name` holding text, with mode.
static const char *
s_write (const char *name, const char *text, mode_t mode)
{
    const char *path = ff_test_path (name);
    FILE *file = fopen (path, "wb");
    FF_CHECK (file);
    fputs (text, file);
    fclose (file);
    FF_CHECK (chmod (path, mode) == 0);
    return path;
}

void
test_security_certificate_reader_refuses_what_it_must (void)
{
    zcert_t *cert = zcert_new (), *other = zcert_new ();
    char text[1024], pub[41], sec[41], wrong[41];
    snprintf (pub, sizeof pub, "%s", zcert_public_txt (cert));
    snprintf (sec, sizeof sec, "%s", zcert_secret_txt (cert));
    snprintf (wrong, sizeof wrong, "%s", zcert_secret_txt (other));
    zcert_destroy (&cert);
    zcert_destroy (&other);
    ff_curve_cert_t loaded;
    ff_err_t err;

    //  Tabs for indentation and around '=', single quotes, a comment after
    //  the value, no newline at the end: as ZPL allows.
    snprintf (text, sizeof text,
              "# a comment\nmetadata\n\tname = 'x'\ncurve\n\tpublic-key\t=\t'%s'  # mine\n"
              "\tsecret-key = \"%s\"",
              pub, sec);
    const char *tabs = s_write ("tabs", text, 0600);
    FF_CHECK_MSG (ff_curve_cert_load (tabs, true, &loaded, &err) == 0, "%s", err.message);
    FF_CHECK_STR (loaded.public_key, pub);
    FF_CHECK_STR (loaded.secret_key, sec);

    //  A secret key other users may read: refused, saying how to mend it;
    //  the same file as a server's key (its public half only) is fine.
    const char *open_secret = s_write ("open_secret", text, 0644);
    FF_CHECK (ff_curve_cert_load (open_secret, true, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "open_secret");
    FF_CHECK_CONTAINS (err.message, "mode 0644");
    FF_CHECK_CONTAINS (err.message, "chmod 600");
    FF_CHECK_STR (loaded.secret_key, "");
    FF_CHECK (ff_curve_cert_load (open_secret, false, &loaded, &err) == 0);
    FF_CHECK_STR (loaded.public_key, pub);
    FF_CHECK_STR (loaded.secret_key, "");
    //  ... and NAME_secret beside a public NAME, readable by others.
    snprintf (text, sizeof text, "curve\n    public-key = \"%s\"\n", pub);
    const char *public_half = s_write ("half", text, 0644);
    snprintf (text, sizeof text, "curve\n    public-key = \"%s\"\n    secret-key = \"%s\"\n", pub,
              sec);
    s_write ("half_secret", text, 0640);
    FF_CHECK (ff_curve_cert_load (public_half, true, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "half_secret");
    FF_CHECK_CONTAINS (err.message, "chmod 600");
    //  A server's key never reads a secret file beside it.
    FF_CHECK (ff_curve_cert_load (public_half, false, &loaded, &err) == 0);
    FF_CHECK_STR (loaded.secret_key, "");

    //  A secret key that is another pair's: refused, not a handshake that
    //  fails later for no reason anyone can see.
    snprintf (text, sizeof text, "curve\n    public-key = \"%s\"\n    secret-key = \"%s\"\n", pub,
              wrong);
    const char *mixed = s_write ("mixed", text, 0600);
    FF_CHECK (ff_curve_cert_load (mixed, true, &loaded, &err) == -1);
    FF_CHECK_CONTAINS (err.message, "not its public key's");
    FF_CHECK_STR (loaded.secret_key, "");

    //  Keys of the wrong length or with characters outside Z85, quotes
    //  unclosed, a section other than curve, the key at the margin.
    char bad[41];
    snprintf (bad, sizeof bad, "%s", pub);
    bad[7] = '~';
    const char *forms[] = {"curve\n    public-key = \"%.39s\"\n",
                           "curve\n    public-key = \"%s0\"\n",
                           "curve\n    public-key = \"%s",
                           "metadata\n    public-key = \"%s\"\n",
                           "public-key = \"%s\"\n",
                           "curve\n    public-key \"%s\"\n",
                           NULL};
    for (int i = 0; forms[i]; i++) {
        snprintf (text, sizeof text, forms[i], pub);
        const char *path = s_write ("form", text, 0600);
        FF_CHECK_MSG (ff_curve_cert_load (path, false, &loaded, &err) == -1, "form %d", i);
        FF_CHECK_CONTAINS (err.message, "not a CURVE certificate");
    }
    snprintf (text, sizeof text, "curve\n    public-key = \"%s\"\n", bad);
    FF_CHECK (ff_curve_cert_load (s_write ("form", text, 0600), false, &loaded, &err) == -1);
    //  Every cut of a good file reads or is refused, never past its end.
    snprintf (text, sizeof text, "curve\n    public-key = \"%s\"\n    secret-key = \"%s\"\n", pub,
              sec);
    size_t length = strlen (text);
    for (size_t n = 0; n <= length; n++) {
        char cut[1024];
        memcpy (cut, text, n);
        cut[n] = '\0';
        int rc = ff_curve_cert_load (s_write ("cut", cut, 0600), true, &loaded, &err);
        FF_CHECK (rc == -1 || (n >= length - 1 && streq (loaded.secret_key, sec)));
    }
    ff_curve_cert_wipe (&loaded);
    FF_CHECK_STR (loaded.public_key, "");
}
