/*  fuzz_walk_json.c - the walk JSON reader on untrusted bytes.

    A walk that reads is written as JSON, which must read again and write
    the same bytes a second time; and every writer (MEL, .anim, CSV, SVG,
    USD, glTF) must take it, since `footfall export` hands them walks read
    from files.
*/
#include "ff_walk_read.h"
#include "ff_writers.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput (const uint8_t *data, size_t size);

int
LLVMFuzzerTestOneInput (const uint8_t *data, size_t size)
{
    ff_err_t err;
    ff_walk_t *walk = ff_walk_read_json ((const char *) data, size, "fuzz", &err);
    if (!walk)
        return 0;
    ff_buf_t one, two;
    ff_buf_init (&one, 0);
    ff_buf_init (&two, 0);
    if (ff_write_json (walk, &one) != 0)
        abort ();
    ff_walk_t *again = ff_walk_read_json (one.data, one.length, "again", &err);
    if (!again)
        abort ();
    if (ff_write_json (again, &two) != 0)
        abort ();
    if (one.length != two.length || memcmp (one.data, two.data, one.length) != 0)
        abort ();
    for (int f = 0; f < FF_FORMAT_COUNT; f++) {
        ff_buf_t out;
        ff_buf_init (&out, 64u << 20);
        //  a writer may refuse (a limit), never crash
        (void) ff_walk_write (walk, (ff_walk_format_t) f, NULL, &out, &err);
        ff_buf_free (&out);
    }
    ff_buf_free (&one);
    ff_buf_free (&two);
    ff_walk_destroy (&walk);
    ff_walk_destroy (&again);
    return 0;
}
