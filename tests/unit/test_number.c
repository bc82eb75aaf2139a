/*  test_number.c - ff_format_number against the libc version it replaced.

    s_reference is the first ff_format_number, kept verbatim: a bisection
    over snprintf ("%.*g") and strtof for the fewest digits that read back,
    then "%f" digits for exponents in [-5, 16). The integer version must
    write the same bytes for every float:

    - every edge case: zeros, non-finite values, subnormals, FLT_MIN,
      FLT_MAX, powers of two and ten and their neighbours, the floats either
      side of each power of ten around the plain/exponent boundaries (-5,
      16), integers up to 2^24 and beyond, negatives of all of these, and
      doubles that round to a float on the way in;
    - 1.5 million pseudo-random bit patterns and as many doubles near a
      float (25 thousand of each in a quick run);
    - every one of the 2^32 bit patterns when FF_EXHAUSTIVE=1 is set (on all
      the machine's cores; about half an hour on two), otherwise the 2^20
      patterns around 1.0 (2^14 in a quick run).

    A quick run (valgrind) checks the same kinds of numbers, fewer of each.
*/
#include "ff_test.h"
#include "ff_number.h"

#include <float.h>
#include <pthread.h>
#include <unistd.h>

static int
s_reference (char buf[FF_NUMBER_MAX], double v)
{
    float f = (float) v;
    if (!isfinite (f))
        return snprintf (buf, FF_NUMBER_MAX, "null");
    if (f == 0.0f)
        return snprintf (buf, FF_NUMBER_MAX, "0");
    //  Round-tripping is monotonic in the precision: search the shortest.
    int lo = 1, hi = 9; //  9 significant digits always round-trip a float32
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        snprintf (buf, FF_NUMBER_MAX, "%.*g", mid, (double) f);
        if (strtof (buf, NULL) == f)
            hi = mid;
        else
            lo = mid + 1;
    }
    int length = snprintf (buf, FF_NUMBER_MAX, "%.*g", lo, (double) f);
    //  %g chooses an exponent for 10 ("1e+01") or 120 ("1.2e+02"); people
    //  read plain digits, so within a sane range write the same digits plainly.
    char *e = strchr (buf, 'e');
    if (e) {
        int exponent = atoi (e + 1);
        if (exponent >= -5 && exponent < 16) {
            int decimals = lo - 1 - exponent;
            length = snprintf (buf, FF_NUMBER_MAX, "%.*f", decimals > 0 ? decimals : 0, (double) f);
        }
    }
    return length;
}

static float
s_float (uint32_t bits)
{
    float f;
    memcpy (&f, &bits, sizeof f);
    return f;
}

static uint32_t
s_bits (float f)
{
    uint32_t bits;
    memcpy (&bits, &f, sizeof bits);
    return bits;
}

//  0 when both versions write v alike; otherwise fill why and return -1.
static int
s_compare (double v, char why[128])
{
    char expected[FF_NUMBER_MAX], actual[FF_NUMBER_MAX];
    int expected_length = s_reference (expected, v);
    memset (actual, 'x', sizeof actual);
    int actual_length = ff_format_number (actual, v);
    if (actual_length == expected_length && strcmp (actual, expected) == 0)
        return 0;
    snprintf (why, 128, "%a (bits 0x%08x): \"%s\" (%d) expected \"%s\" (%d)", v, s_bits ((float) v),
              actual_length >= 0 && actual_length < FF_NUMBER_MAX ? actual : "?", actual_length,
              expected, expected_length);
    return -1;
}

static void
s_check (double v)
{
    char why[128];
    if (s_compare (v, why))
        ff_test_fail (__FILE__, __LINE__, "%s", why);
}

//  The float, its neighbours either side, and the negatives of all three.
static void
s_check_around (float f)
{
    uint32_t bits = s_bits (f) & 0x7FFFFFFF;
    for (int delta = -2; delta <= 2; delta++) {
        uint32_t near = bits + (uint32_t) delta;
        if ((int) bits + delta < 0 || near > 0x7F800000)
            continue;
        s_check (s_float (near));
        s_check (-s_float (near));
    }
}

void
test_number_format_equals_libc_on_edge_cases (void)
{
    s_check (0.0);
    s_check (-0.0);
    s_check (INFINITY);
    s_check (-INFINITY);
    s_check (NAN);
    s_check (1e300); //  doubles beyond float range round to infinity
    s_check (-1e300);
    s_check (1e-300); //  ... or to zero
    s_check (FLT_MAX);
    s_check (-FLT_MAX);
    s_check ((double) FLT_MAX * (1 + 0x1p-25)); //  rounds down to FLT_MAX
    s_check ((double) FLT_MAX * (1 + 0x1p-24)); //  rounds up to infinity
    s_check (0.1);
    s_check (1.0 / 3.0);
    s_check (2.5);
    s_check (0.125);
    //  subnormals: the smallest, the largest, and every one-bit pattern
    for (uint32_t bits = 1; bits < 0x800000; bits <<= 1) {
        s_check_around (s_float (bits));
        s_check_around (s_float (bits | 0x7FFFFF));
    }
    s_check_around (s_float (0x7FFFFF));
    s_check_around (FLT_MIN);
    s_check_around (FLT_MAX);
    s_check_around (FLT_EPSILON);
    //  every power of two, and every power of ten a float comes near
    for (int e = -149; e <= 127; e++)
        s_check_around (ldexpf (1.0f, e));
    for (int e = -45; e <= 38; e++) {
        s_check_around ((float) pow (10, e));
        s_check_around ((float) (5 * pow (10, e)));
        s_check_around ((float) (9.5 * pow (10, e)));
        s_check_around ((float) (9.9999999 * pow (10, e)));
    }
    //  the plain/exponent boundaries: exponents -6..-4 and 15..17, by 1 to 9
    //  digits, rounding either way into the next decade
    for (int e = -7; e <= 18; e++)
        for (int digits = 1; digits <= 9; digits++) {
            double nines = 1 - 0.5 * pow (10, -digits);
            s_check_around ((float) (nines * pow (10, e)));
            s_check_around ((float) (1.5 * pow (10, e)));
        }
    //  integers: every one up to 2^17, a stride up to 2^24, then beyond
    //  (a quick run: up to 2^12, a stride 16 times as long, 1/8 of the rest)
    bool quick = ff_test_quick ();
    for (int i = 1; i <= (quick ? 1 << 12 : 1 << 17); i++)
        s_check (i);
    for (int i = 1 << 17; i <= 1 << 24; i += quick ? 16 * 127 : 127)
        s_check_around ((float) i);
    for (double i = 1 << 24; i < 1e17; i *= 1.37)
        s_check_around ((float) i);
    //  frame-like halves and the engine's typical sizes
    for (int i = quick ? -500 : -4000; i <= (quick ? 500 : 4000); i++) {
        s_check (i + 0.5);
        s_check (i * 0.001);
        s_check (i * 0.05);
        s_check (i * 3.6);
    }
}

void
test_number_format_equals_libc_on_random_bits (void)
{
    ff_rng_t rng = {20240601};
    int rounds = ff_test_quick () ? 25000 : 1500000;
    for (int i = 0; i < rounds; i++) {
        uint64_t r = ff_rng_next (&rng);
        s_check (s_float ((uint32_t) r));
        //  and a double near a float, which must round to it first
        double near = (double) s_float ((uint32_t) (r >> 32) & 0x7F7FFFFF);
        s_check (near * (1 + ((double) (r & 0xFFFF) - 0x8000) * 0x1p-40));
    }
}

typedef struct
{
    uint64_t first, end; //  bit patterns [first, end)
    uint64_t failures;
    char why[128]; //  the first failure
} s_range_t;

static void *
s_check_range (void *arg)
{
    s_range_t *range = (s_range_t *) arg;
    for (uint64_t bits = range->first; bits < range->end; bits++) {
        char why[128];
        if (s_compare (s_float ((uint32_t) bits), why) && range->failures++ == 0)
            memcpy (range->why, why, sizeof why);
    }
    return NULL;
}

void
test_number_format_equals_libc_everywhere (void)
{
    const char *exhaustive = getenv ("FF_EXHAUSTIVE");
    bool all = exhaustive && strcmp (exhaustive, "1") == 0;
    uint64_t half = ff_test_quick () ? 1 << 13 : 1 << 19;
    uint64_t first = all ? 0 : s_bits (1.0f) - half;
    uint64_t end = all ? (uint64_t) 1 << 32 : s_bits (1.0f) + half;
    long cores = all ? sysconf (_SC_NPROCESSORS_ONLN) : 1;
    int threads = cores < 1 ? 1 : cores > 64 ? 64 : (int) cores;
    s_range_t ranges[64];
    pthread_t ids[64];
    uint64_t share = (end - first + (uint64_t) threads - 1) / (uint64_t) threads;
    for (int t = 0; t < threads; t++) {
        uint64_t from = first + (uint64_t) t * share;
        ranges[t] = (s_range_t){from, from + share < end ? from + share : end, 0, ""};
        FF_CHECK (pthread_create (&ids[t], NULL, s_check_range, &ranges[t]) == 0);
    }
    uint64_t failures = 0;
    const char *why = NULL;
    for (int t = 0; t < threads; t++) {
        FF_CHECK (pthread_join (ids[t], NULL) == 0);
        failures += ranges[t].failures;
        if (ranges[t].failures && !why)
            why = ranges[t].why;
    }
    if (all)
        fprintf (stderr, "    FF_EXHAUSTIVE: %llu bit patterns on %d threads, %llu differ\n",
                 (unsigned long long) (end - first), threads, (unsigned long long) failures);
    FF_CHECK_MSG (failures == 0, "%llu of %llu bit patterns differ; the first: %s",
                  (unsigned long long) failures, (unsigned long long) (end - first), why);
}
