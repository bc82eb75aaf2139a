/*  ff_number.c - shortest float32 round-trip formatting, whole-token parsing. */
#include "ff_number.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int
ff_format_number (char buf[FF_NUMBER_MAX], double v)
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
