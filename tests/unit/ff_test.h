/*  ff_test.h - the unit test harness: checks, and helpers tests share.

    Each test is a function `void test_NAME (void)` listed in test_list.h.
    The runner (runner.c) runs every test in its own process with a deadline,
    so a crash or a hang fails that test alone, and prints the summary line
    CI reads: "N passed, N failed".
*/
#ifndef FF_TEST_H_INCLUDED
#define FF_TEST_H_INCLUDED

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

//  Every test's prototype, from the one list. FF_TEST_LIST names another
//  list for the runner's own canaries (tests/canary/canary_list.h).
#ifndef FF_TEST_LIST
#    define FF_TEST_LIST "test_list.h"
#endif
#define FF_TEST(name) void test_##name (void);
#include FF_TEST_LIST
#undef FF_TEST

//  Fail the running test: print where and why, end its process.
void ff_test_fail (const char *file, int line, const char *format, ...)
    __attribute__ ((format (printf, 3, 4), noreturn));

//  True when the runner was asked for a quick run (valgrind, --quick):
//  tests use smaller sizes, never weaker checks.
bool ff_test_quick (void);

//  A path under the run's scratch directory (removed by the runner). The
//  text lives until eight more paths have been asked for.
const char *ff_test_path (const char *name);

//  The repository's tests/data directory.
const char *ff_test_data (const char *name);

//  A deterministic pseudo-random generator (splitmix64), so a failing case
//  can be replayed exactly.
typedef struct
{
    uint64_t state;
} ff_rng_t;

static inline uint64_t
ff_rng_next (ff_rng_t *rng)
{
    uint64_t z = (rng->state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

//  Uniform in [0, 1).
static inline double
ff_rng_uniform (ff_rng_t *rng)
{
    return (double) (ff_rng_next (rng) >> 11) * 0x1.0p-53;
}

static inline double
ff_rng_range (ff_rng_t *rng, double lo, double hi)
{
    return lo + (hi - lo) * ff_rng_uniform (rng);
}

static inline double
ff_rng_gauss (ff_rng_t *rng)
{
    double u = ff_rng_uniform (rng), v = ff_rng_uniform (rng);
    return sqrt (-2 * log (1 - u)) * cos (2 * 3.14159265358979323846 * v);
}

#define FF_CHECK(cond)                                                                             \
    do {                                                                                           \
        if (!(cond))                                                                               \
            ff_test_fail (__FILE__, __LINE__, "check failed: %s", #cond);                          \
    } while (0)

#define FF_CHECK_MSG(cond, ...)                                                                    \
    do {                                                                                           \
        if (!(cond))                                                                               \
            ff_test_fail (__FILE__, __LINE__, __VA_ARGS__);                                        \
    } while (0)

#define FF_CHECK_INT(a, b)                                                                         \
    do {                                                                                           \
        long long ff__a = (long long) (a), ff__b = (long long) (b);                                \
        if (ff__a != ff__b)                                                                        \
            ff_test_fail (__FILE__, __LINE__, "%s == %s: %lld != %lld", #a, #b, ff__a, ff__b);     \
    } while (0)

#define FF_CHECK_NEAR(a, b, tolerance)                                                             \
    do {                                                                                           \
        double ff__a = (a), ff__b = (b);                                                           \
        if (!(fabs (ff__a - ff__b) <= (tolerance)))                                                \
            ff_test_fail (__FILE__, __LINE__, "%s ~ %s: %.9g vs %.9g (tolerance %g)", #a, #b,      \
                          ff__a, ff__b, (double) (tolerance));                                     \
    } while (0)

#define FF_CHECK_STR(a, b)                                                                         \
    do {                                                                                           \
        const char *ff__a = (a), *ff__b = (b);                                                     \
        if (!ff__a || !ff__b || strcmp (ff__a, ff__b) != 0)                                        \
            ff_test_fail (__FILE__, __LINE__, "%s == %s: \"%s\" != \"%s\"", #a, #b,                \
                          ff__a ? ff__a : "(null)", ff__b ? ff__b : "(null)");                     \
    } while (0)

//  The message must contain the fragment (errors must name what was wrong).
#define FF_CHECK_CONTAINS(text, fragment)                                                          \
    do {                                                                                           \
        const char *ff__t = (text), *ff__f = (fragment);                                           \
        if (!ff__t || !strstr (ff__t, ff__f))                                                      \
            ff_test_fail (__FILE__, __LINE__, "\"%s\" does not contain \"%s\"",                    \
                          ff__t ? ff__t : "(null)", ff__f);                                        \
    } while (0)

#endif
