/*  test_client.c - what ff_client says while it waits (issue 15): a refused
    connection, told to the wait callback and in the error, after one
    attempt; an endpoint without a scheme. Port 1 on loopback: nothing
    listens there.
*/
#include "ff_test.h"

#include "ff_client.h"
#include "ff_mp.h"

#include <czmq.h>

typedef struct
{
    int calls, ends, refused, last_attempt;
    int64_t first_refused_ms; //  waited_ms when first told "refused"
} s_waits_t;

static void
s_on_wait (void *arg, const ff_client_wait_t *wait)
{
    s_waits_t *waits = arg;
    if (!wait) {
        waits->ends++;
        return;
    }
    waits->calls++;
    waits->last_attempt = wait->attempt;
    if (wait->state == FF_CLIENT_REFUSED && !waits->refused++)
        waits->first_refused_ms = wait->waited_ms;
}

void
test_client_tells_a_refused_connection (void)
{
    s_waits_t waits = {0};
    ff_client_options_t options = ff_client_options_default ();
    options.endpoint = "tcp://127.0.0.1:1";
    options.timeout_ms = 1000;
    options.attempts = 3;
    options.on_wait = s_on_wait;
    options.wait_arg = &waits;
    ff_err_t err;
    ff_client_t *client = ff_client_new (&options, &err);
    FF_CHECK_MSG (client != NULL, "%s", err.message);
    if (!client)
        return;
    ff_buf_t body, reply;
    ff_buf_init (&body, 0);
    ff_buf_init (&reply, 0);
    ff_mp_write_map (&body, 1);
    ff_mp_write_str (&body, "v");
    ff_mp_write_int (&body, 1);
    int64_t started = zclock_mono ();
    FF_CHECK (ff_client_call (client, FF_SERVICE_STATUS, NULL, &body, &reply, &err) == -1);
    int64_t took = zclock_mono () - started;
    FF_CHECK_INT (err.code, FF_EUNAVAILABLE);
    FF_CHECK_CONTAINS (err.message, "tcp://127.0.0.1:1 refused the connection (attempt 1 of 3)");
    //  one attempt of 1 s, not three
    FF_CHECK_MSG (took >= 1000 && took < 2500, "took %lld ms", (long long) took);
    FF_CHECK (waits.refused > 0 && waits.first_refused_ms < 1000);
    FF_CHECK (waits.calls >= 3 && waits.last_attempt == 1);
    FF_CHECK_INT (waits.ends, 1);
    ff_buf_free (&body);
    ff_buf_free (&reply);
    ff_client_destroy (&client);
    ff_client_destroy (&client);
}

void
test_client_suggests_a_scheme (void)
{
    ff_client_options_t options = ff_client_options_default ();
    options.endpoint = "localhost:5555";
    ff_err_t err;
    FF_CHECK (ff_client_new (&options, &err) == NULL);
    FF_CHECK_CONTAINS (err.message, "did you mean tcp://localhost:5555?");
    options.endpoint = "tcp://";
    FF_CHECK (ff_client_new (&options, &err) == NULL);
    FF_CHECK (strstr (err.message, "did you mean") == NULL);
}
