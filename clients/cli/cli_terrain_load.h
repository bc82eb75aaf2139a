/*  cli_terrain_load.h - a terrain file, read and indexed. */
#ifndef FF_CLI_TERRAIN_LOAD_H_INCLUDED
#define FF_CLI_TERRAIN_LOAD_H_INCLUDED

#include "ff_grid.h"
#include "ff_terrain_io.h"

//  Read the terrain at path (either format) and build its grid. NULL with
//  err filled (naming the file) on failure.
ff_grid_t *cli_load_grid (const char *path, size_t max_points, ff_err_t *err);

#endif
