/*  cli_terrain_load.c - reading a terrain file into a built grid. */
#include "cli_terrain_load.h"

ff_grid_t *
cli_load_grid (const char *path, size_t max_points, ff_err_t *err)
{
    ff_terrain_t *terrain = ff_terrain_read (path, max_points, err);
    if (!terrain)
        return NULL;
    ff_grid_t *grid = ff_grid_new (&terrain, NULL, err);
    if (!grid)
        ff_err_prefix (err, "%s: ", path);
    return grid;
}
