/*  ff_write.c - choosing a writer by format. */
#include "ff_writers.h"

#include <string.h>

static const char *s_names[FF_FORMAT_COUNT] = {"json", "mel", "anim", "csv", "svg"};

int
ff_walk_format_from_name (const char *name, ff_walk_format_t *format)
{
    for (int f = 0; f < FF_FORMAT_COUNT; f++)
        if (strcmp (name, s_names[f]) == 0) {
            *format = (ff_walk_format_t) f;
            return 0;
        }
    return -1;
}

const char *
ff_walk_format_name (ff_walk_format_t format)
{
    return (unsigned) format < FF_FORMAT_COUNT ? s_names[format] : "unknown";
}

int
ff_walk_write (const ff_walk_t *walk, ff_walk_format_t format, const ff_grid_t *grid, ff_buf_t *out,
               ff_err_t *err)
{
    int rc;
    switch (format) {
        case FF_FORMAT_JSON:
            rc = ff_write_json (walk, out);
            break;
        case FF_FORMAT_MEL:
            rc = ff_write_mel (walk, out);
            break;
        case FF_FORMAT_ANIM:
            rc = ff_write_anim (walk, out);
            break;
        case FF_FORMAT_CSV:
            rc = ff_write_csv (walk, out);
            break;
        case FF_FORMAT_SVG:
            rc = ff_write_svg (walk, grid, out);
            break;
        default:
            return ff_err_set (err, FF_EINVAL, "unknown output format %d", (int) format);
    }
    if (rc || out->failed)
        return ff_err_set (err, FF_ELIMIT, "the %s output exceeds its size limit of %zu bytes",
                           ff_walk_format_name (format), out->limit);
    return 0;
}
