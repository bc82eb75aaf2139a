/*  walk-write-timing.c - how long the writers take, apart from the walk.

    walk-write-timing TERRAIN [STEPS [REPS [FORMAT]]]

    Loads the terrain once, makes the engine benchmark's walk (a biped,
    STEPS steps (100) turning 3.6 degrees each), then times ff_walk_generate
    and ff_walk_write in FORMAT (json) REPS times (200) each and prints the
    medians, the output's size and an FNV-1a hash of its bytes (so a change
    to a writer can be checked to keep them). Built on demand, not by make:

    make && cc -std=c11 -D_POSIX_C_SOURCE=200809L -O2 -Iengine -Iengine/writers \
        tools/walk-write-timing.c build/lib/libfootfall.a \
        -lsodium -ljansson -lassimp -lm -lpthread -o build/bin/walk-write-timing
*/
#include "ff_grid.h"
#include "ff_terrain_io.h"
#include "ff_writers.h"

#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double
s_now (void)
{
    struct timespec ts;
    clock_gettime (CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static int
s_compare (const void *a, const void *b)
{
    double x = *(const double *) a, y = *(const double *) b;
    return (x > y) - (x < y);
}

static double
s_median (double *times, int count)
{
    qsort (times, (size_t) count, sizeof *times, s_compare);
    return times[count / 2];
}

int
main (int argc, char **argv)
{
    if (argc < 2) {
        fprintf (stderr, "usage: %s TERRAIN [STEPS [REPS [FORMAT]]]\n", argv[0]);
        return 64;
    }
    int steps = argc > 2 ? atoi (argv[2]) : 100;
    int reps = argc > 3 ? atoi (argv[3]) : 200;
    ff_walk_format_t format = FF_FORMAT_JSON;
    if (argc > 4 && ff_walk_format_from_name (argv[4], &format)) {
        fprintf (stderr, "unknown format %s\n", argv[4]);
        return 64;
    }
    if (reps < 1)
        reps = 1;
    ff_err_t err;
    ff_terrain_t *terrain = ff_terrain_read (argv[1], 0, &err);
    ff_grid_t *grid = terrain ? ff_grid_new (&terrain, NULL, &err) : NULL;
    ff_rig_t rig;
    if (!grid || ff_rig_template (&rig, FF_RIG_BIPED, 1, &err)) {
        fprintf (stderr, "%s\n", err.message);
        return 1;
    }
    ff_walk_params_t params = ff_walk_params_default ();
    params.steps = steps;
    params.turn = 3.6;
    double *generate = calloc ((size_t) reps, sizeof *generate);
    double *write = calloc ((size_t) reps, sizeof *write);
    size_t length = 0;
    uint64_t hash = 0;
    for (int rep = 0; rep < reps; rep++) {
        double start = s_now ();
        ff_walk_t *walk = ff_walk_generate (grid, &rig, &params, &err);
        double made = s_now ();
        if (!walk) {
            fprintf (stderr, "%s\n", err.message);
            return 1;
        }
        ff_buf_t out;
        ff_buf_init (&out, 0);
        if (ff_walk_write (walk, format, grid, &out, &err)) {
            fprintf (stderr, "%s\n", err.message);
            return 1;
        }
        double written = s_now ();
        generate[rep] = made - start;
        write[rep] = written - made;
        length = out.length;
        hash = 14695981039346656037ULL;
        for (size_t i = 0; i < out.length; i++)
            hash = (hash ^ (unsigned char) out.data[i]) * 1099511628211ULL;
        ff_buf_free (&out);
        ff_walk_destroy (&walk);
    }
    printf ("%s, %d steps, %d reps: generate %.1f us, write %.1f us (median), %zu bytes, "
            "fnv1a %016" PRIx64 "\n",
            ff_walk_format_name (format), steps, reps, s_median (generate, reps) * 1e6,
            s_median (write, reps) * 1e6, length, hash);
    free (generate);
    free (write);
    ff_grid_destroy (&grid);
    return 0;
}
