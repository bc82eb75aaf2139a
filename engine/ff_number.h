/*  ff_number.h - numbers as text, the same way everywhere.

    Footfall writes every number as the shortest decimal that reads back to
    the same float32 value: sample coordinates are float32 already, and
    computed positions and angles are rounded to float32 precision (about
    seven significant digits, a micrometre at a kilometre) so that output is
    short, stable and identical in-process and on the farm.
*/
#ifndef FF_NUMBER_H_INCLUDED
#define FF_NUMBER_H_INCLUDED

#include <stdbool.h>
#include <stddef.h>

#define FF_NUMBER_MAX 32 //  longest text ff_format_number writes, with the terminator

//  Write v as the shortest decimal whose float32 reading equals (float) v.
//  -0 is written as 0. Non-finite values (never produced by the engine) are
//  written as null so JSON stays parseable. Returns the length written.
int ff_format_number (char buf[FF_NUMBER_MAX], double v);

//  The magnitude below which the walk writers write a value as 0: a
//  computed angle or position of 4.97e-17 is a rounding's remainder, not a
//  value (docs/walk-format.md, "Numbers"). In the walk's units (metres,
//  degrees, frames), and for a quaternion's components.
#define FF_NUMBER_SNAP 1e-12

//  v, or 0 when its float32 value's magnitude is below FF_NUMBER_SNAP. The
//  Python client's number.snap is the same rule.
double ff_number_snap (double v);

//  Parse a whole token as a finite or non-finite double. Returns false when
//  the token is not entirely a number (trailing bytes, empty, hex is allowed
//  as strtod allows it).
bool ff_parse_double (const char *text, size_t length, double *value);

#endif
