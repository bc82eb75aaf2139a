/*  ff_number.c - shortest float32 round-trip formatting, whole-token parsing.

    ff_format_number writes what the first version wrote with libc: the
    fewest significant digits P (searched 1..9 by bisection) whose "%.*g"
    text strtof reads back as the same float, then those digits plainly
    ("%f" style) for decimal exponents in [-5, 16). It now computes the same
    text with integers alone:

    A float is c * 2^q exactly (c < 2^24). Scaled by 10^k, with k chosen so
    that it has ten digits before the point, its integer part and whether
    anything was dropped (exact, see s_scale) give its correct rounding to
    any P <= 9 digits, ties to even as glibc's printf rounds them. The
    midpoints between the float and its neighbours, scaled the same way,
    bound the decimals strtof reads back as the float (ties to even: a
    midpoint itself belongs to the float when c is even). The bisection
    then runs as before, on integer comparisons: the same steps, not a
    direct search for the shortest digits, because at a power of two (whose
    interval is lopsided) reading back need not be monotonic in P, and the
    bytes must stay what they were. The unit test compares
    this against the libc version on every edge case and many random bit
    patterns; FF_EXHAUSTIVE=1 compares all 2^32 of them.
*/
#include "ff_number.h"

#include <assert.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define S_FAST_POW5_MAX 16 //  c * 5^k < 2^64 for c < 2^26 and k <= 16
#define S_BIG_LIMBS 8      //  256 bits: c * 5^54 and c * 2^127 both fit

static const uint64_t s_pow10[] = {1ULL,         10ULL,         100ULL,        1000ULL,
                                   10000ULL,     100000ULL,     1000000ULL,    10000000ULL,
                                   100000000ULL, 1000000000ULL, 10000000000ULL};

static const uint64_t s_pow5[S_FAST_POW5_MAX + 1] = {
    1ULL,         5ULL,          25ULL,         125ULL,         625ULL,         3125ULL,
    15625ULL,     78125ULL,      390625ULL,     1953125ULL,     9765625ULL,     48828125ULL,
    244140625ULL, 1220703125ULL, 6103515625ULL, 30517578125ULL, 152587890625ULL};

//  -------------------------------------------------------------------------
//  A small unsigned integer of 32-bit limbs, least significant first, for
//  the scales 64 bits cannot hold (numbers below 1e-7 or from 1e10 up).

typedef struct
{
    uint32_t limb[S_BIG_LIMBS];
} s_big_t;

static void
s_big_mul (s_big_t *self, uint32_t factor)
{
    uint64_t carry = 0;
    for (int i = 0; i < S_BIG_LIMBS; i++) {
        uint64_t product = (uint64_t) self->limb[i] * factor + carry;
        self->limb[i] = (uint32_t) product;
        carry = product >> 32;
    }
    assert (carry == 0);
}

//  Divide in place; true when the division was not exact.
static bool
s_big_div (s_big_t *self, uint32_t divisor)
{
    uint64_t remainder = 0;
    for (int i = S_BIG_LIMBS - 1; i >= 0; i--) {
        uint64_t part = remainder << 32 | self->limb[i];
        self->limb[i] = (uint32_t) (part / divisor);
        remainder = part % divisor;
    }
    return remainder != 0;
}

static void
s_big_shift_left (s_big_t *self, int bits)
{
    assert (bits <= 32 * S_BIG_LIMBS - 26); //  only ever applied to c < 2^26
    int limbs = bits / 32, rest = bits % 32;
    for (int i = S_BIG_LIMBS - 1; i >= 0; i--) {
        uint64_t wide = 0;
        if (i - limbs >= 0)
            wide = (uint64_t) self->limb[i - limbs] << rest;
        if (i - limbs - 1 >= 0)
            wide |= (uint64_t) self->limb[i - limbs - 1] << rest >> 32;
        self->limb[i] = (uint32_t) wide;
    }
}

//  Shift right in place; true when a one bit was shifted out.
static bool
s_big_shift_right (s_big_t *self, int bits)
{
    bool dropped = false;
    for (int b = bits; b > 0; b -= 31) {
        int step = b < 31 ? b : 31;
        dropped |= (self->limb[0] & ((1U << step) - 1)) != 0;
        for (int i = 0; i < S_BIG_LIMBS; i++) {
            uint32_t next = i + 1 < S_BIG_LIMBS ? self->limb[i + 1] : 0;
            self->limb[i] = self->limb[i] >> step | (uint32_t) ((uint64_t) next << (32 - step));
        }
    }
    return dropped;
}

//  floor (c * 2^e2 * 10^k), the long way; *inexact when that dropped a
//  fraction. Every factor is applied exactly: the floor of a floor is the
//  floor of the whole for positive integers, so dividing by 5 in chunks and
//  shifting right may come in any order.
static uint64_t
s_scale_big (uint32_t c, int e2, int k, bool *inexact)
{
    s_big_t big = {{c}};
    int twos = e2 + k;
    bool dropped = false;
    if (twos > 0)
        s_big_shift_left (&big, twos);
    for (int fives = k; fives > 0; fives -= 13)
        s_big_mul (&big, (uint32_t) s_pow5[fives < 13 ? fives : 13]);
    for (int fives = -k; fives > 0; fives -= 13)
        dropped |= s_big_div (&big, (uint32_t) s_pow5[fives < 13 ? fives : 13]);
    if (twos < 0)
        dropped |= s_big_shift_right (&big, -twos);
    for (int i = 2; i < S_BIG_LIMBS; i++)
        assert (big.limb[i] == 0); //  the scale keeps every result below 2^64
    *inexact = dropped;
    return (uint64_t) big.limb[1] << 32 | big.limb[0];
}

//  floor (c * 2^e2 * 10^k) for c < 2^26, and in *inexact whether a fraction
//  was dropped. The callers pick k so the result is near 10^10.
static inline uint64_t
s_scale (uint32_t c, int e2, int k, bool *inexact)
{
    if (k >= 0 && k <= S_FAST_POW5_MAX) {
        uint64_t m = c * s_pow5[k]; //  exact: below 2^26 * 5^16 < 2^64
        int twos = e2 + k;
        if (twos >= 0 && twos < 24) {
            *inexact = false;
            return m << twos;
        }
        if (twos < 0 && twos > -64) {
            *inexact = (m & ((1ULL << -twos) - 1)) != 0;
            return m >> -twos;
        }
    }
    return s_scale_big (c, e2, k, inexact);
}

//  -------------------------------------------------------------------------
//  The float and the interval of decimals that read back as it, all scaled
//  by 10^(9 - exponent), so the float has ten digits before the point.

typedef struct
{
    uint64_t value, lower, upper; //  integer parts of the float and the midpoints
    bool value_inexact, lower_inexact, upper_inexact;
    bool even;    //  the midpoints themselves read back as the float
    int exponent; //  floor (log10 (float))
} s_scaled_t;

//  floor (e * log10 (2)), within one, for the first guess of the exponent.
static int
s_log10_pow2 (int e)
{
    int product = e * 78913; //  78913 / 2^18 ~ log10 (2); |e| < 200
    return (int) (product >= 0 ? product / 262144 : -((-product + 262143) / 262144));
}

static void
s_scaled_init (s_scaled_t *self, uint32_t c, int q, bool closer_below)
{
    //  In quarters of the float's step: the float is 4c, its upper midpoint
    //  4c + 2, its lower 4c - 2, or 4c - 1 when the float is a power of two
    //  whose lower neighbour is half as far.
    int e2 = q - 2, bits = 24; //  a normal float's c has 24 bits
    if (c < 0x800000)
        for (bits = 0; c >> bits; bits++)
            ;
    int exponent = s_log10_pow2 (q + bits - 1);
    for (;;) {
        self->value = s_scale (4 * c, e2, 9 - exponent, &self->value_inexact);
        if (self->value >= s_pow10[10])
            exponent++;
        else if (self->value < s_pow10[9])
            exponent--;
        else
            break;
    }
    self->exponent = exponent;
    self->lower = s_scale (4 * c - (closer_below ? 1 : 2), e2, 9 - exponent, &self->lower_inexact);
    self->upper = s_scale (4 * c + 2, e2, 9 - exponent, &self->upper_inexact);
    self->even = (c & 1) == 0;
}

//  n / 10^(10 - digits) for digits 1 to 9, each a division by a constant
//  (which compilers make a multiplication) rather than by a variable.
static inline uint64_t
s_drop_digits (uint64_t n, int digits)
{
    switch (digits) {
        case 1:
            return n / 1000000000;
        case 2:
            return n / 100000000;
        case 3:
            return n / 10000000;
        case 4:
            return n / 1000000;
        case 5:
            return n / 100000;
        case 6:
            return n / 10000;
        case 7:
            return n / 1000;
        case 8:
            return n / 100;
        default:
            return n / 10;
    }
}

//  The float rounded to digits significant digits (1 to 9), ties to even:
//  the digits as an integer, which is 10^digits when rounding carried.
static inline uint64_t
s_round (const s_scaled_t *self, int digits)
{
    uint64_t unit = s_pow10[10 - digits], half = unit / 2;
    uint64_t n = s_drop_digits (self->value, digits), rest = self->value - n * unit;
    if (rest > half || (rest == half && (self->value_inexact || (n & 1))))
        n++;
    return n;
}

//  True when strtof reads those digits back as the float.
static inline bool
s_reads_back (const s_scaled_t *self, int digits, uint64_t n)
{
    uint64_t scaled = n * s_pow10[10 - digits];
    bool above =
        scaled > self->lower || (scaled == self->lower && !self->lower_inexact && self->even);
    bool below =
        scaled < self->upper || (scaled == self->upper && (self->upper_inexact || self->even));
    return above && below;
}

//  -------------------------------------------------------------------------
//  Text

//  Write n's decimal digits; returns how many.
static int
s_put_digits (char *out, uint64_t n)
{
    int count = 1;
    for (uint64_t rest = n / 10; rest; rest /= 10)
        count++;
    for (int i = count - 1; i >= 0; i--, n /= 10)
        out[i] = (char) ('0' + n % 10);
    return count;
}

//  The float (c * 2^q) rounded to an integer, ties to even, as "%.0f" does.
static uint64_t
s_round_to_integer (uint32_t c, int q)
{
    if (q >= 0)
        return (uint64_t) c << q;
    if (q < -25)
        return 0; //  c < 2^24: below one half
    uint64_t whole = c >> -q, rest = c & ((1U << -q) - 1), half = 1U << (-q - 1);
    return whole + (rest > half || (rest == half && (whole & 1)));
}

//  n (digits long) as d.ddd, trailing zeros dropped, then e+XX, as %g does.
static int
s_put_exponent_form (char *out, uint64_t n, int digits, int exponent)
{
    while (digits > 1 && n % 10 == 0) {
        n /= 10;
        digits--;
    }
    char text[12];
    s_put_digits (text, n);
    int length = 0;
    out[length++] = text[0];
    if (digits > 1) {
        out[length++] = '.';
        memcpy (out + length, text + 1, (size_t) digits - 1);
        length += digits - 1;
    }
    out[length++] = 'e';
    out[length++] = exponent < 0 ? '-' : '+';
    int magnitude = abs (exponent);
    if (magnitude < 10)
        out[length++] = '0';
    return length + s_put_digits (out + length, (uint64_t) magnitude);
}

//  n (digits long) times 10^(exponent - digits + 1) with plain digits, the
//  decimal point where it falls; trailing fraction zeros dropped when
//  strip (as %g does), kept otherwise (as %f does). exponent < digits.
//  Written from the last digit back: n's digits, then the zeros that pad a
//  number below one.
static int
s_put_plain (char *out, uint64_t n, int digits, int exponent, bool strip)
{
    int fraction = digits - 1 - exponent; //  digits after the point
    while (strip && fraction > 0 && n % 10 == 0) {
        n /= 10;
        fraction--;
    }
    int length = (exponent >= 0 ? exponent + 1 : 1) + (fraction > 0 ? fraction + 1 : 0);
    char *p = out + length;
    for (int i = 0; i < fraction; i++, n /= 10)
        *--p = (char) ('0' + n % 10); //  0 once n is used up: the padding
    if (fraction > 0)
        *--p = '.';
    for (; p > out; n /= 10)
        *--p = (char) ('0' + n % 10); //  a number below one: the single 0
    return length;
}

int
ff_format_number (char buf[FF_NUMBER_MAX], double v)
{
    float f = (float) v;
    if (!isfinite (f)) {
        memcpy (buf, "null", 5);
        return 4;
    }
    if (f == 0.0f) {
        memcpy (buf, "0", 2);
        return 1;
    }
    uint32_t bits;
    memcpy (&bits, &f, sizeof bits);
    uint32_t biased = bits >> 23 & 0xFF, fraction = bits & 0x7FFFFF;
    uint32_t c = biased ? fraction | 0x800000 : fraction;
    int q = biased ? (int) biased - 150 : -149;
    s_scaled_t scaled;
    s_scaled_init (&scaled, c, q, fraction == 0 && biased > 1);

    //  The bisection the libc version ran, on the same predicate.
    int lo = 1, hi = 9;
    while (lo < hi) {
        int mid = (lo + hi) / 2;
        if (s_reads_back (&scaled, mid, s_round (&scaled, mid)))
            hi = mid;
        else
            lo = mid + 1;
    }
    int digits = lo, exponent = scaled.exponent;
    uint64_t n = s_round (&scaled, digits);
    if (n == s_pow10[digits]) {
        n = s_pow10[digits - 1];
        exponent++;
    }
    int length = 0;
    if (bits >> 31)
        buf[length++] = '-';
    bool exponent_form = exponent < -4 || exponent >= digits;
    if (!exponent_form)
        length += s_put_plain (buf + length, n, digits, exponent, true);
    else if (exponent < -5 || exponent >= 16)
        length += s_put_exponent_form (buf + length, n, digits, exponent);
    else if (exponent == -5) //  "%.*f" with digits + 4 decimals
        length += s_put_plain (buf + length, n, digits, exponent, false);
    else //  exponent >= digits: "%.0f", the float's own integer
        length += s_put_digits (buf + length, s_round_to_integer (c, q));
    buf[length] = '\0';
    return length;
}

bool
ff_parse_double (const char *text, size_t length, double *value)
{
    char token[64];
    if (length == 0 || length >= sizeof token)
        return false;
    memcpy (token, text, length);
    token[length] = '\0';
    if (memchr (token, '\0', length))
        return false; //  an embedded NUL byte is never part of a number
    char *end = NULL;
    double v = strtod (token, &end);
    if (end != token + length)
        return false;
    *value = v;
    return true;
}

double
ff_number_snap (double v)
{
    //  judged on the float32 value every writer writes (what the JSON holds,
    //  so a walk and its JSON read back snap alike)
    return fabs ((double) (float) v) < FF_NUMBER_SNAP ? 0.0 : v;
}
