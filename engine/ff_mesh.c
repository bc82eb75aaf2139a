/*  ff_mesh.c - mesh import: an assimp scene becomes world-space triangles,
    welded by position, oriented, given smoothed normals, then sampled by
    maximal Poisson-disk sampling at the point separation.

    The stages share one s_mesh_t and run in order; each returns 0 or -1
    with err filled, and ff_mesh_import frees whatever the stages built.
*/
#include "ff_mesh.h"

#include <assimp/cimport.h>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <errno.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

//  Vertices closer than this fraction of the mesh's diagonal are one vertex.
#define S_WELD_TOLERANCE 1e-6

//  A triangle whose doubled area is below this fraction of its longest edge
//  squared has no usable normal (its angles are all but 0 or 180 degrees).
#define S_DEGENERATE 1e-12

//  Candidate lattice spacing h = S / S_LATTICE_DIVISIONS. FF_MESH_COVERAGE
//  is 1 + (1/sqrt 2 + 1/2) / S_LATTICE_DIVISIONS: keep the two in step.
#define S_LATTICE_DIVISIONS 8

//  Candidates are tried in a pseudo-random order within batches of S_BATCH
//  consecutive ones; a triangle's lattice is generated in tiles of S_TILE x
//  S_TILE points, so a batch is a compact patch. The shuffle is what makes
//  the sampling isotropic (a raster order would pack samples in rows).
#define S_TILE 32
#define S_BATCH (S_TILE * S_TILE)

//  Bounds on work that no realistic file comes near.
#define S_NODE_DEPTH_MAX 1024
#define S_CLUSTERS_MAX 8
#define S_CANDIDATES_PER_POINT 256.0
#define S_CANDIDATES_PER_TRIANGLE 16.0
#define S_SPAN_MAX 1073741824.0 //  2^30 separations across the mesh
#define S_TRIANGLES_HARD_MAX (UINT32_MAX / 3 - 1)

//  The share of the progress bar the stages before sampling take.
#define S_PROGRESS_PREPARE 0.1

//  A piece whose area-weighted normals cancel to below this fraction of its
//  area is a shell, closed but for small holes, and is oriented by its
//  volume. (An open box, one face of six missing, has 0.2: oriented by up.)
#define S_SHELL_OPENNESS 0.1

#define S_NONE UINT32_MAX

//  assimp's C API keeps the last error in one process-wide string.
static pthread_mutex_t s_assimp_lock = PTHREAD_MUTEX_INITIALIZER;

typedef struct
{
    const char *path;
    double separation;
    ff_vec3 up;
    size_t max_points;
    size_t max_triangles;
    double cos_crease;
    ff_mesh_progress_fn *progress;
    void *progress_arg;
    double progress_next; //  the next fraction worth reporting

    double *pos; //  3 per vertex, world space
    size_t vertex_count;
    size_t vertex_capacity;
    uint32_t *tri; //  3 vertex ids per triangle, counter-clockwise once oriented
    size_t tri_count;
    double *face;        //  3 per triangle: its unit normal
    float *corner;       //  9 per triangle: the smoothed normal at each corner
    double lo[3], hi[3]; //  bounds of the vertices
    double area;
} s_mesh_t;

//  -------------------------------------------------------------------------
//  Small helpers

static ff_vec3
s_vertex (const s_mesh_t *self, uint32_t id)
{
    const double *p = self->pos + 3 * (size_t) id;
    return ff_v3 (p[0], p[1], p[2]);
}

static ff_vec3
s_corner_point (const s_mesh_t *self, size_t t, int c)
{
    return s_vertex (self, self->tri[3 * t + c]);
}

//  Twice the triangle's area vector: its normal scaled by 2 x area.
static ff_vec3
s_triangle_cross (const s_mesh_t *self, size_t t)
{
    ff_vec3 a = s_corner_point (self, t, 0);
    return ff_v3_cross (ff_v3_sub (s_corner_point (self, t, 1), a),
                        ff_v3_sub (s_corner_point (self, t, 2), a));
}

static uint64_t
s_splitmix (uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

//  Report progress when it has moved by a percent since the last report (or
//  reached the end), so the callback runs about a hundred times at most.
static void
s_progress (s_mesh_t *self, double fraction)
{
    if (!self->progress || fraction < self->progress_next)
        return;
    if (fraction > 1)
        fraction = 1;
    self->progress (self->progress_arg, fraction);
    self->progress_next = fraction >= 1 ? 2 : floor (fraction * 100 + 1) / 100;
}

//  -------------------------------------------------------------------------
//  A hash from integer cell coordinates to the head of a chain of items
//  (vertices or samples, numbered below 2^32 - 1). Used to weld vertices
//  (cell = tolerance) and to find accepted samples near a candidate
//  (cell = S). Open addressing, linear probing, at most half full; a slot
//  whose head is S_NONE is empty.

typedef struct
{
    int32_t key[3];
    uint32_t head;
} s_cell_t;

typedef struct
{
    s_cell_t *slots;
    size_t capacity; //  a power of two
    size_t used;
} s_cells_t;

static size_t
s_cells_hash (const int32_t key[3])
{
    uint64_t h = (uint64_t) (uint32_t) key[0] * 0x9E3779B97F4A7C15ULL;
    h ^= (uint64_t) (uint32_t) key[1] * 0xC2B2AE3D27D4EB4FULL;
    h ^= (uint64_t) (uint32_t) key[2] * 0x165667B19E3779F9ULL;
    return (size_t) (h ^ (h >> 29));
}

//  The slot holding key, or the empty slot where it would go.
static s_cell_t *
s_cells_slot (const s_cells_t *self, const int32_t key[3])
{
    size_t mask = self->capacity - 1;
    size_t at = s_cells_hash (key) & mask;
    while (self->slots[at].head != S_NONE
           && (self->slots[at].key[0] != key[0] || self->slots[at].key[1] != key[1]
               || self->slots[at].key[2] != key[2]))
        at = (at + 1) & mask;
    return &self->slots[at];
}

//  Returns 0, or -1 when the table could not be allocated or grown.
static int
s_cells_grow (s_cells_t *self, size_t capacity)
{
    s_cell_t *old = self->slots;
    size_t old_capacity = self->capacity;
    self->slots = malloc (capacity * sizeof *self->slots);
    if (!self->slots) {
        self->slots = old;
        return -1;
    }
    for (size_t i = 0; i < capacity; i++)
        self->slots[i].head = S_NONE;
    self->capacity = capacity;
    for (size_t i = 0; i < old_capacity; i++)
        if (old[i].head != S_NONE)
            *s_cells_slot (self, old[i].key) = old[i];
    free (old);
    return 0;
}

//  The chain head for key, S_NONE when the cell is empty.
static uint32_t
s_cells_find (const s_cells_t *self, const int32_t key[3])
{
    if (self->capacity == 0)
        return S_NONE;
    return s_cells_slot (self, key)->head;
}

//  Put item at the head of key's chain; next[item] takes the old head.
//  -1 when the table cannot grow.
static int
s_cells_push (s_cells_t *self, const int32_t key[3], uint32_t item, uint32_t *next)
{
    if ((self->used + 1) * 2 > self->capacity
        && s_cells_grow (self, self->capacity ? self->capacity * 2 : 1024))
        return -1;
    s_cell_t *slot = s_cells_slot (self, key);
    if (slot->head == S_NONE) {
        memcpy (slot->key, key, sizeof slot->key);
        self->used++;
    }
    next[item] = slot->head;
    slot->head = item;
    return 0;
}

static void
s_cells_free (s_cells_t *self)
{
    free (self->slots);
    self->slots = NULL;
    self->capacity = self->used = 0;
}

//  The cell of p: floor ((p - origin) / cell) per axis. Callers put the
//  origin at least a cell below every point, so the quotient is positive
//  and truncation is the floor; they bound the span so it fits an int32.
static void
s_cell_of (ff_vec3 p, const double origin[3], double inv_cell, int32_t key[3])
{
    key[0] = (int32_t) ((p.x - origin[0]) * inv_cell);
    key[1] = (int32_t) ((p.y - origin[1]) * inv_cell);
    key[2] = (int32_t) ((p.z - origin[2]) * inv_cell);
}

//  The 27 cells around a cell, nearest first: a covering sample is most
//  often found in the candidate's own cell, and the search stops there.
static const int8_t s_around[27][3] = {
    {0, 0, 0},   {-1, 0, 0},  {1, 0, 0},   {0, -1, 0}, {0, 1, 0},   {0, 0, -1},   {0, 0, 1},
    {-1, -1, 0}, {-1, 1, 0},  {1, -1, 0},  {1, 1, 0},  {-1, 0, -1}, {-1, 0, 1},   {1, 0, -1},
    {1, 0, 1},   {0, -1, -1}, {0, -1, 1},  {0, 1, -1}, {0, 1, 1},   {-1, -1, -1}, {-1, -1, 1},
    {-1, 1, -1}, {-1, 1, 1},  {1, -1, -1}, {1, -1, 1}, {1, 1, -1},  {1, 1, 1}};

//  The least squared distance, in cells, from a point at fraction f of its
//  cell to the cell offset by d.
static double
s_cell_gap2 (const double f[3], const int8_t d[3])
{
    double gap2 = 0;
    for (int a = 0; a < 3; a++) {
        double gap = d[a] < 0 ? f[a] : d[a] > 0 ? 1 - f[a] : 0;
        gap2 += gap * gap;
    }
    return gap2;
}

//  -------------------------------------------------------------------------
//  Options

//  Copies the options into self with defaults filled in. -1 with FF_EINVAL
//  naming the option when one is out of range.
static int
s_resolve_options (s_mesh_t *self, const ff_mesh_options_t *options, ff_err_t *err)
{
    const char *path = self->path;
    double s = options->separation;
    if (!(s > 0) || !isfinite (s))
        return ff_err_set (err, FF_EINVAL, "%s: separation %g must be finite and > 0", path, s);
    self->separation = s;

    ff_vec3 up = options->up;
    if (!ff_v3_is_finite (up))
        return ff_err_set (err, FF_EINVAL, "%s: up (%g %g %g) is not finite", path, up.x, up.y,
                           up.z);
    self->up = ff_v3_len2 (up) > 0 ? ff_v3_normalize (up) : ff_v3 (0, 1, 0);
    if (ff_v3_len2 (self->up) == 0)
        return ff_err_set (err, FF_EINVAL, "%s: up (%g %g %g) is too short to give a direction",
                           path, up.x, up.y, up.z);

    self->max_points = options->max_points ? options->max_points : FF_DEFAULT_MAX_POINTS;
    if (self->max_points >= S_NONE)
        return ff_err_set (err, FF_EINVAL, "%s: max_points %zu is beyond the %u indexable", path,
                           self->max_points, (unsigned) S_NONE - 1);
    self->max_triangles =
        options->max_triangles ? options->max_triangles : FF_MESH_DEFAULT_MAX_TRIANGLES;
    if (self->max_triangles > S_TRIANGLES_HARD_MAX)
        return ff_err_set (err, FF_EINVAL, "%s: max_triangles %zu is beyond the %u indexable", path,
                           self->max_triangles, (unsigned) S_TRIANGLES_HARD_MAX);

    double crease =
        options->crease_angle == 0 ? FF_MESH_DEFAULT_CREASE_ANGLE : options->crease_angle;
    if (!(crease > 0 && crease <= 180))
        return ff_err_set (err, FF_EINVAL, "%s: crease_angle %g must be in (0, 180] degrees", path,
                           options->crease_angle);
    self->cos_crease = crease >= 180 ? -2 : cos (crease * FF_DEG);
    self->progress = options->progress;
    self->progress_arg = options->progress_arg;
    return 0;
}

//  -------------------------------------------------------------------------
//  Reading the scene

//  assimp 5.2's PLY reader loops for ever on a header without end_header,
//  so a PLY file (named so, or starting with "ply") must have one within
//  its first S_PLY_HEADER_MAX bytes before assimp sees it.
#define S_PLY_HEADER_MAX (1 << 20)

//  True when path names a PLY file by its extension.
static bool
s_named_ply (const char *path)
{
    size_t length = strlen (path);
    return length >= 4 && strcasecmp (path + length - 4, ".ply") == 0;
}

//  True when the line (of length n, its end of line not included) is
//  assimp's end of a PLY header: the keyword first, after blanks, then a
//  blank or nothing.
static bool
s_ends_ply_header (const char *line, size_t n)
{
    size_t i = 0;
    while (i < n && (line[i] == ' ' || line[i] == '\t'))
        i++;
    if (n - i < 10 || memcmp (line + i, "end_header", 10) != 0)
        return false;
    return i + 10 == n || line[i + 10] == ' ' || line[i + 10] == '\t';
}

//  0 when the file is not a PLY file or its header ends; -1 with FF_EINVAL
//  (or FF_EIO) otherwise. Reads the file line by line, keeping only the
//  start of each line (enough to see the keyword).
static int
s_check_ply_header (const char *path, ff_err_t *err)
{
    FILE *file = fopen (path, "rb");
    if (!file)
        return ff_err_set (err, FF_EIO, "%s: cannot open: %s", path, strerror (errno));
    char line[32], magic[4] = {0};
    size_t length = 0, total = 0;
    bool ply = s_named_ply (path), ended = false;
    int c;
    while (!ended && total < S_PLY_HEADER_MAX && (c = getc (file)) != EOF) {
        if (total < sizeof magic)
            magic[total] = (char) c;
        if (++total == sizeof magic) {
            ply = ply || (memcmp (magic, "ply", 3) == 0 && (magic[3] == '\n' || magic[3] == '\r'));
            if (!ply)
                break; //  not PLY: nothing more to check
        }
        if (c == '\n' || c == '\r') {
            ended = s_ends_ply_header (line, length);
            length = 0;
        } else if (length < sizeof line)
            line[length++] = (char) c;
    }
    ended = ended || s_ends_ply_header (line, length);
    fclose (file);
    if (ply && !ended)
        return ff_err_set (err, FF_EINVAL,
                           "%s: not a PLY file assimp can read: no end_header "
                           "line in its first %d bytes",
                           path, S_PLY_HEADER_MAX);
    return 0;
}

//  The scene assimp reads from path, triangulated and split by primitive
//  type; NULL with err filled when the file cannot be opened (FF_EIO) or
//  assimp cannot read it (FF_EINVAL, its message included). Release it
//  with aiReleaseImport.
static const struct aiScene *
s_scene_read (const char *path, ff_err_t *err)
{
    struct stat info;
    if (stat (path, &info)) {
        ff_err_set (err, FF_EIO, "%s: cannot open: %s", path, strerror (errno));
        return NULL;
    }
    if (!S_ISREG (info.st_mode)) {
        ff_err_set (err, FF_EIO, "%s: cannot open: not a regular file", path);
        return NULL;
    }
    if (s_check_ply_header (path, err))
        return NULL;
    struct aiPropertyStore *store = aiCreatePropertyStore ();
    if (!store) {
        ff_err_set (err, FF_ENOMEM, "%s: out of memory", path);
        return NULL;
    }
    //  A file of bones alone would otherwise come back as a skeleton mesh.
    aiSetImportPropertyInteger (store, AI_CONFIG_IMPORT_NO_SKELETON_MESHES, 1);
    unsigned flags =
        aiProcess_Triangulate | aiProcess_SortByPType | aiProcess_ValidateDataStructure;
    pthread_mutex_lock (&s_assimp_lock);
    const struct aiScene *scene = aiImportFileExWithProperties (path, flags, NULL, store);
    if (!scene) {
        const char *why = aiGetErrorString ();
        ff_err_set (err, FF_EINVAL, "%s: not a mesh assimp can read: %s", path,
                    why && *why ? why : "no reason given");
    }
    pthread_mutex_unlock (&s_assimp_lock);
    aiReleasePropertyStore (store);
    return scene;
}

//  The length of an assimp name, which a hostile file might leave without
//  its terminator.
static int
s_name_length (const struct aiString *name)
{
    return (int) strnlen (name->data, sizeof name->data);
}

//  True for a mesh made of triangles only (SortByPType leaves each mesh a
//  single primitive type; points and lines are skipped).
static bool
s_is_triangle_mesh (const struct aiMesh *mesh)
{
    unsigned types = mesh->mPrimitiveTypes & ~(unsigned) aiPrimitiveType_NGONEncodingFlag;
    return types == aiPrimitiveType_TRIANGLE && mesh->mVertices && mesh->mFaces;
}

//  -------------------------------------------------------------------------
//  Gathering the triangles in world space. A first walk of the node tree
//  counts the triangles of every instance against the limit; the second
//  transforms and stores them.

typedef struct
{
    const struct aiScene *scene;
    size_t *mesh_triangles; //  triangle faces of each mesh
    uint32_t *map;          //  mesh vertex -> vertex id, valid where stamp matches
    uint32_t *stamp;
    uint32_t instance; //  the stamp of the instance being gathered
    unsigned map_size;
    size_t total; //  triangles counted over every instance
} s_gather_t;

//  Walks the node tree, adding each instance's triangles to gather->total.
//  -1 when a node names a mesh that does not exist, the tree is too deep,
//  or the count passes max_triangles.
static int
s_count_node (s_mesh_t *self, s_gather_t *gather, const struct aiNode *node, int depth,
              ff_err_t *err)
{
    if (depth > S_NODE_DEPTH_MAX)
        return ff_err_set (err, FF_ELIMIT, "%s: the node tree is deeper than %d", self->path,
                           S_NODE_DEPTH_MAX);
    for (unsigned i = 0; i < node->mNumMeshes; i++) {
        unsigned m = node->mMeshes[i];
        if (m >= gather->scene->mNumMeshes || !gather->scene->mMeshes[m])
            return ff_err_set (err, FF_EINVAL, "%s: node '%.*s' names mesh %u of %u", self->path,
                               s_name_length (&node->mName), node->mName.data, m,
                               gather->scene->mNumMeshes);
        gather->total += gather->mesh_triangles[m];
        if (gather->total > self->max_triangles)
            return ff_err_set (err, FF_ELIMIT,
                               "%s: more than %zu triangles (the max_triangles limit)", self->path,
                               self->max_triangles);
    }
    for (unsigned i = 0; i < node->mNumChildren; i++)
        if (node->mChildren[i] && s_count_node (self, gather, node->mChildren[i], depth + 1, err))
            return -1;
    return 0;
}

//  Counts each mesh's triangles once, then every instance's. Also sizes the
//  per-instance vertex map. -1 on a limit, a bad scene or no memory.
static int
s_count (s_mesh_t *self, s_gather_t *gather, ff_err_t *err)
{
    const struct aiScene *scene = gather->scene;
    gather->mesh_triangles = calloc (scene->mNumMeshes + 1, sizeof (size_t));
    if (!gather->mesh_triangles)
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory", self->path);
    unsigned largest = 0;
    for (unsigned m = 0; m < scene->mNumMeshes; m++) {
        const struct aiMesh *mesh = scene->mMeshes[m];
        if (!mesh || !s_is_triangle_mesh (mesh))
            continue;
        for (unsigned f = 0; f < mesh->mNumFaces; f++)
            if (mesh->mFaces[f].mNumIndices == 3)
                gather->mesh_triangles[m]++;
        if (mesh->mNumVertices > largest)
            largest = mesh->mNumVertices;
    }
    if (!scene->mRootNode)
        return ff_err_set (err, FF_EINVAL, "%s: the scene has no root node", self->path);
    if (s_count_node (self, gather, scene->mRootNode, 0, err))
        return -1;
    if (gather->total == 0)
        return ff_err_set (err, FF_EINVAL,
                           "%s: the scene holds no triangles (points and lines "
                           "are ignored)",
                           self->path);
    gather->map = malloc ((largest ? largest : 1) * sizeof *gather->map);
    gather->stamp = calloc (largest ? largest : 1, sizeof *gather->stamp);
    self->tri = malloc (gather->total * 3 * sizeof *self->tri);
    if (!gather->map || !gather->stamp || !self->tri)
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory for %zu triangles", self->path,
                           gather->total);
    gather->map_size = largest;
    return 0;
}

//  m = a x b for row-major 4x4 affine matrices.
static void
s_matrix_multiply (const double a[16], const double b[16], double m[16])
{
    for (int r = 0; r < 4; r++)
        for (int c = 0; c < 4; c++) {
            double sum = 0;
            for (int k = 0; k < 4; k++)
                sum += a[4 * r + k] * b[4 * k + c];
            m[4 * r + c] = sum;
        }
}

//  The id of mesh vertex v of the current instance, transforming and
//  storing it the first time the instance uses it. -1 when the world-space
//  position is not finite or beyond FF_COORD_LIMIT, or out of memory.
static int
s_instance_vertex (s_mesh_t *self, s_gather_t *gather, const struct aiMesh *mesh,
                   const double m[16], unsigned v, uint32_t *id, ff_err_t *err)
{
    if (gather->stamp[v] == gather->instance) {
        *id = gather->map[v];
        return 0;
    }
    struct aiVector3D in = mesh->mVertices[v];
    double p[3];
    for (int r = 0; r < 3; r++) {
        p[r] = m[4 * r] * in.x + m[4 * r + 1] * in.y + m[4 * r + 2] * in.z + m[4 * r + 3];
        if (!isfinite (p[r]) || fabs (p[r]) > FF_COORD_LIMIT)
            return ff_err_set (err, FF_EINVAL,
                               "%s: mesh '%.*s' vertex %u: world coordinate %g is not "
                               "finite or beyond the limit of +/-%g",
                               self->path, s_name_length (&mesh->mName), mesh->mName.data, v, p[r],
                               FF_COORD_LIMIT);
    }
    if (self->vertex_count == self->vertex_capacity) {
        size_t want = self->vertex_capacity ? self->vertex_capacity * 2 : 1024;
        double *pos = realloc (self->pos, want * 3 * sizeof *pos);
        if (!pos)
            return ff_err_set (err, FF_ENOMEM, "%s: out of memory for %zu vertices", self->path,
                               want);
        self->pos = pos;
        self->vertex_capacity = want;
    }
    memcpy (self->pos + 3 * self->vertex_count, p, sizeof p);
    gather->stamp[v] = gather->instance;
    gather->map[v] = *id = (uint32_t) self->vertex_count++;
    return 0;
}

//  Appends the triangles of one mesh instance under the world matrix m.
static int
s_gather_mesh (s_mesh_t *self, s_gather_t *gather, const struct aiMesh *mesh, const double m[16],
               ff_err_t *err)
{
    gather->instance++;
    for (unsigned f = 0; f < mesh->mNumFaces; f++) {
        const struct aiFace *face = &mesh->mFaces[f];
        if (face->mNumIndices != 3 || !face->mIndices)
            continue;
        uint32_t *out = self->tri + 3 * self->tri_count;
        for (int c = 0; c < 3; c++) {
            unsigned v = face->mIndices[c];
            if (v >= mesh->mNumVertices)
                return ff_err_set (err, FF_EINVAL, "%s: mesh '%.*s' face %u names vertex %u of %u",
                                   self->path, s_name_length (&mesh->mName), mesh->mName.data, f, v,
                                   mesh->mNumVertices);
            if (s_instance_vertex (self, gather, mesh, m, v, &out[c], err))
                return -1;
        }
        self->tri_count++;
    }
    return 0;
}

//  Gathers the node's instances under parent x the node's transform, then
//  its children's. The counting walk already checked indices and depth.
static int
s_gather_node (s_mesh_t *self, s_gather_t *gather, const struct aiNode *node,
               const double parent[16], ff_err_t *err)
{
    const struct aiMatrix4x4 *t = &node->mTransformation;
    double local[16] = {t->a1, t->a2, t->a3, t->a4, t->b1, t->b2, t->b3, t->b4,
                        t->c1, t->c2, t->c3, t->c4, t->d1, t->d2, t->d3, t->d4};
    double world[16];
    s_matrix_multiply (parent, local, world);
    for (unsigned i = 0; i < node->mNumMeshes; i++) {
        const struct aiMesh *mesh = gather->scene->mMeshes[node->mMeshes[i]];
        if (s_is_triangle_mesh (mesh) && s_gather_mesh (self, gather, mesh, world, err))
            return -1;
    }
    for (unsigned i = 0; i < node->mNumChildren; i++)
        if (node->mChildren[i] && s_gather_node (self, gather, node->mChildren[i], world, err))
            return -1;
    return 0;
}

//  Reads the file into self->pos and self->tri. -1 with err filled.
static int
s_read_triangles (s_mesh_t *self, ff_err_t *err)
{
    const struct aiScene *scene = s_scene_read (self->path, err);
    if (!scene)
        return -1;
    s_gather_t gather = {.scene = scene};
    static const double identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    int rc = s_count (self, &gather, err);
    if (rc == 0)
        rc = s_gather_node (self, &gather, scene->mRootNode, identity, err);
    free (gather.mesh_triangles);
    free (gather.map);
    free (gather.stamp);
    aiReleaseImport (scene);
    return rc;
}

//  -------------------------------------------------------------------------
//  Welding: vertices within the tolerance of an earlier vertex become that
//  vertex. Triangles that lose a corner to the weld, or have no area, go.

//  Sets self->lo and self->hi to the bounds of the vertices.
static void
s_bounds (s_mesh_t *self)
{
    for (int a = 0; a < 3; a++) {
        self->lo[a] = self->pos[a];
        self->hi[a] = self->pos[a];
    }
    for (size_t v = 1; v < self->vertex_count; v++)
        for (int a = 0; a < 3; a++) {
            self->lo[a] = fmin (self->lo[a], self->pos[3 * v + a]);
            self->hi[a] = fmax (self->hi[a], self->pos[3 * v + a]);
        }
}

//  Welding looks vertices up in cells this many tolerances wide, so that
//  most vertices, far from their cell's faces, look in their cell alone.
#define S_WELD_CELL 4

//  The first earlier representative within tolerance of p, or S_NONE.
static uint32_t
s_weld_find (const s_cells_t *cells, const uint32_t *next, const double *pos, ff_vec3 p,
             const double origin[3], double tolerance)
{
    double inv_cell = 1 / (S_WELD_CELL * tolerance);
    int32_t key[3];
    s_cell_of (p, origin, inv_cell, key);
    double f[3] = {(p.x - origin[0]) * inv_cell - key[0], (p.y - origin[1]) * inv_cell - key[1],
                   (p.z - origin[2]) * inv_cell - key[2]};
    uint32_t best = S_NONE;
    for (int c = 0; c < 27; c++) {
        if (c > 0 && s_cell_gap2 (f, s_around[c]) > 1.0 / (S_WELD_CELL * S_WELD_CELL))
            continue; //  that cell is farther than the tolerance
        int32_t at[3] = {key[0] + s_around[c][0], key[1] + s_around[c][1], key[2] + s_around[c][2]};
        for (uint32_t r = s_cells_find (cells, at); r != S_NONE; r = next[r]) {
            ff_vec3 q = ff_v3 (pos[3 * r], pos[3 * r + 1], pos[3 * r + 2]);
            if (ff_v3_dist2 (p, q) <= tolerance * tolerance && r < best)
                best = r; //  the earliest, whatever order the cells are seen in
        }
    }
    return best;
}

//  Welds self->pos in place (representatives keep their first-seen order)
//  and renumbers self->tri. -1 when out of memory.
static int
s_weld (s_mesh_t *self, ff_err_t *err)
{
    s_bounds (self);
    double diagonal = sqrt (ff_v3_dist2 (ff_v3 (self->lo[0], self->lo[1], self->lo[2]),
                                         ff_v3 (self->hi[0], self->hi[1], self->hi[2])));
    double tolerance = diagonal * S_WELD_TOLERANCE;
    if (!(tolerance > 0))
        return 0; //  every vertex at one place: every triangle is degenerate
    double margin = S_WELD_CELL * tolerance;
    double origin[3] = {self->lo[0] - margin, self->lo[1] - margin, self->lo[2] - margin};
    uint32_t *next = malloc (self->vertex_count * sizeof *next);
    uint32_t *remap = malloc (self->vertex_count * sizeof *remap);
    s_cells_t cells = {0};
    int rc = next && remap ? 0 : -1;
    size_t kept = 0;
    for (size_t v = 0; rc == 0 && v < self->vertex_count; v++) {
        ff_vec3 p = ff_v3 (self->pos[3 * v], self->pos[3 * v + 1], self->pos[3 * v + 2]);
        uint32_t r = s_weld_find (&cells, next, self->pos, p, origin, tolerance);
        if (r != S_NONE) {
            remap[v] = r;
            continue;
        }
        memmove (self->pos + 3 * kept, self->pos + 3 * v, 3 * sizeof *self->pos);
        int32_t key[3];
        s_cell_of (p, origin, 1 / margin, key);
        rc = s_cells_push (&cells, key, (uint32_t) kept, next);
        remap[v] = (uint32_t) kept++;
    }
    if (rc == 0) {
        self->vertex_count = kept;
        for (size_t i = 0; i < 3 * self->tri_count; i++)
            self->tri[i] = remap[self->tri[i]];
    }
    free (next);
    free (remap);
    s_cells_free (&cells);
    if (rc)
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory welding %zu vertices", self->path,
                           self->vertex_count);
    return 0;
}

//  Drops the triangles of zero area (or no usable normal), keeping order,
//  and totals the area. -1 with FF_EINVAL when none is left.
static int
s_drop_degenerate (s_mesh_t *self, ff_err_t *err)
{
    size_t kept = 0;
    self->area = 0;
    for (size_t t = 0; t < self->tri_count; t++) {
        const uint32_t *v = self->tri + 3 * t;
        if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0])
            continue;
        double longest = 0;
        for (int c = 0; c < 3; c++)
            longest = fmax (longest, ff_v3_dist2 (s_corner_point (self, t, c),
                                                  s_corner_point (self, t, (c + 1) % 3)));
        double cross = ff_v3_len (s_triangle_cross (self, t));
        if (!(cross > S_DEGENERATE * longest))
            continue;
        memmove (self->tri + 3 * kept, v, 3 * sizeof *v);
        self->area += cross / 2;
        kept++;
    }
    self->tri_count = kept;
    if (kept == 0)
        return ff_err_set (err, FF_EINVAL, "%s: the scene holds no triangles of non-zero area",
                           self->path);
    return 0;
}

//  -------------------------------------------------------------------------
//  Orientation. Each triangle edge is paired with the other triangle that
//  shares it when exactly one does; a breadth-first walk over the pairs
//  makes every piece's winding agree, and each piece is then turned to face
//  outward (closed) or along up (open).

typedef struct
{
    uint32_t lo, hi; //  the edge's vertex ids, lo < hi
    uint32_t corner; //  3 x triangle + the edge's first corner
} s_edge_t;

static int
s_edge_compare (const void *a, const void *b)
{
    const s_edge_t *x = a, *y = b;
    if (x->lo != y->lo)
        return x->lo < y->lo ? -1 : 1;
    if (x->hi != y->hi)
        return x->hi < y->hi ? -1 : 1;
    return x->corner < y->corner ? -1 : x->corner > y->corner;
}

//  For every corner (edge) the corner of the one other triangle on the same
//  edge, or S_NONE when the edge is on a border or shared by more than two.
//  NULL when out of memory.
static uint32_t *
s_edge_partners (const s_mesh_t *self)
{
    size_t count = 3 * self->tri_count;
    s_edge_t *edges = malloc (count * sizeof *edges);
    uint32_t *partner = malloc (count * sizeof *partner);
    if (!edges || !partner) {
        free (edges);
        free (partner);
        return NULL;
    }
    for (size_t i = 0; i < count; i++) {
        uint32_t a = self->tri[i], b = self->tri[i - i % 3 + (i + 1) % 3];
        edges[i].lo = a < b ? a : b;
        edges[i].hi = a < b ? b : a;
        edges[i].corner = (uint32_t) i;
        partner[i] = S_NONE;
    }
    qsort (edges, count, sizeof *edges, s_edge_compare);
    for (size_t i = 0; i < count;) {
        size_t j = i + 1;
        while (j < count && edges[j].lo == edges[i].lo && edges[j].hi == edges[i].hi)
            j++;
        if (j - i == 2) {
            partner[edges[i].corner] = edges[i + 1].corner;
            partner[edges[i + 1].corner] = edges[i].corner;
        }
        i = j;
    }
    free (edges);
    return partner;
}

//  What one piece adds up to while it is walked.
typedef struct
{
    ff_vec3 origin; //  volumes are taken about a point of the piece, for precision
    double volume;  //  6 x signed volume
    ff_vec3 normal; //  sum of 2 x area x normal
    double area;
    bool closed; //  every edge paired
} s_piece_t;

//  Adds triangle t, wound as flipped says, to the piece's sums.
static void
s_piece_add (s_piece_t *piece, const s_mesh_t *self, size_t t, bool flipped)
{
    ff_vec3 a = ff_v3_sub (s_corner_point (self, t, 0), piece->origin);
    ff_vec3 b = ff_v3_sub (s_corner_point (self, t, flipped ? 2 : 1), piece->origin);
    ff_vec3 c = ff_v3_sub (s_corner_point (self, t, flipped ? 1 : 2), piece->origin);
    ff_vec3 cross = ff_v3_cross (ff_v3_sub (b, a), ff_v3_sub (c, a));
    piece->volume += ff_v3_dot (a, ff_v3_cross (b, c));
    piece->normal = ff_v3_add (piece->normal, cross);
    piece->area += ff_v3_len (cross) / 2;
}

//  True when the piece as walked must be turned over. A closed piece, or a
//  shell closed but for small holes, must enclose a positive volume; any
//  other (or one too flat to have a volume) must face along up.
static bool
s_piece_turns (const s_piece_t *piece, ff_vec3 up)
{
    double volume = piece->volume / 6;
    bool shell = piece->closed || ff_v3_len (piece->normal) / 2 < S_SHELL_OPENNESS * piece->area;
    if (shell && fabs (volume) > 1e-9 * piece->area * sqrt (piece->area))
        return volume < 0;
    return ff_v3_dot (piece->normal, up) < 0;
}

//  Walks the piece holding seed breadth-first, appending its triangles to
//  queue from *tail and deciding each one's flip relative to the seed.
static void
s_walk_piece (const s_mesh_t *self, const uint32_t *partner, uint32_t seed, uint32_t *queue,
              size_t *tail, uint8_t *flip, uint8_t *seen, s_piece_t *piece)
{
    size_t head = *tail;
    queue[(*tail)++] = seed;
    seen[seed] = 1;
    while (head < *tail) {
        uint32_t t = queue[head++];
        s_piece_add (piece, self, t, flip[t]);
        for (int e = 0; e < 3; e++) {
            uint32_t other = partner[3 * t + e];
            if (other == S_NONE) {
                piece->closed = false;
                continue;
            }
            uint32_t u = other / 3;
            //  Consistent neighbours run the shared edge in opposite directions.
            bool same_way = self->tri[3 * t + e] == self->tri[other];
            if (!seen[u]) {
                seen[u] = 1;
                flip[u] = flip[t] ^ same_way;
                queue[(*tail)++] = u;
            }
        }
    }
}

//  Orients every triangle as the module header says. -1 when out of memory.
static int
s_orient (s_mesh_t *self, ff_err_t *err)
{
    uint32_t *partner = s_edge_partners (self);
    uint32_t *queue = malloc (self->tri_count * sizeof *queue);
    uint8_t *flip = calloc (self->tri_count, 1);
    uint8_t *seen = calloc (self->tri_count, 1);
    if (!partner || !queue || !flip || !seen) {
        free (partner), free (queue), free (flip), free (seen);
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory orienting %zu triangles", self->path,
                           self->tri_count);
    }
    size_t tail = 0;
    for (uint32_t seed = 0; seed < self->tri_count; seed++) {
        if (seen[seed])
            continue;
        s_piece_t piece = {.origin = s_corner_point (self, seed, 0), .closed = true};
        size_t start = tail;
        s_walk_piece (self, partner, seed, queue, &tail, flip, seen, &piece);
        uint8_t turn = s_piece_turns (&piece, self->up);
        for (size_t i = start; i < tail; i++) {
            uint32_t *v = self->tri + 3 * (size_t) queue[i];
            if (flip[queue[i]] ^ turn) {
                uint32_t swap = v[1];
                v[1] = v[2];
                v[2] = swap;
            }
        }
    }
    free (partner), free (queue), free (flip), free (seen);
    return 0;
}

//  -------------------------------------------------------------------------
//  Normals. Around each vertex the faces are grouped: a face joins the first
//  group whose first face is within the crease angle of it. A corner's
//  normal is the angle-weighted mean of its group's face normals.

//  atan (t) for t in [0, 1], to within 2e-6 radians, by arithmetic alone: libm's
//  atan2 may differ between machines in the last bit (glibc picks an FMA
//  variant at run time), and normals must be the same bytes everywhere.
static double
s_atan01 (double t)
{
    double t2 = t * t;
    return t
           * (0.99997726
              + t2
                    * (-0.33262347
                       + t2
                             * (0.19354346
                                + t2 * (-0.11643287 + t2 * (0.05265332 + t2 * -0.01172120)))));
}

//  The angle, in [0, pi], whose sine and cosine are proportional to s >= 0
//  and c.
static double
s_angle (double s, double c)
{
    if (c >= s)
        return c > 0 ? s_atan01 (s / c) : 0;
    if (c > -s)
        return FF_PI / 2 - s_atan01 (c / s);
    return FF_PI - s_atan01 (s / -c);
}

//  The angle of triangle t at corner c, radians: the corner's weight.
static double
s_corner_angle (const s_mesh_t *self, size_t t, int c)
{
    ff_vec3 p = s_corner_point (self, t, c);
    ff_vec3 u = ff_v3_sub (s_corner_point (self, t, (c + 1) % 3), p);
    ff_vec3 w = ff_v3_sub (s_corner_point (self, t, (c + 2) % 3), p);
    return s_angle (ff_v3_len (ff_v3_cross (u, w)), ff_v3_dot (u, w));
}

//  The group for a face of normal n: the first whose seed is within the
//  crease, a new one (seeded by n) while there is room, else the nearest.
static int
s_group_for (ff_vec3 *seeds, ff_vec3 *sums, int *count, ff_vec3 n, double cos_crease)
{
    int nearest = 0;
    double best = -3;
    for (int g = 0; g < *count; g++) {
        double d = ff_v3_dot (seeds[g], n);
        if (d >= cos_crease)
            return g;
        if (d > best)
            best = d, nearest = g;
    }
    if (*count == S_CLUSTERS_MAX)
        return nearest;
    seeds[*count] = n;
    sums[*count] = ff_v3 (0, 0, 0);
    return (*count)++;
}

//  Sets the normals of the corners listed, all at one vertex. group is
//  scratch for count entries.
static void
s_vertex_normals (s_mesh_t *self, const uint32_t *corners, size_t count, uint8_t *group)
{
    ff_vec3 seeds[S_CLUSTERS_MAX], sums[S_CLUSTERS_MAX];
    int groups = 0;
    for (size_t i = 0; i < count; i++) {
        size_t t = corners[i] / 3;
        ff_vec3 n = ff_v3 (self->face[3 * t], self->face[3 * t + 1], self->face[3 * t + 2]);
        int g = s_group_for (seeds, sums, &groups, n, self->cos_crease);
        group[i] = (uint8_t) g;
        sums[g] = ff_v3_madd (sums[g], n, s_corner_angle (self, t, (int) (corners[i] % 3)));
    }
    for (size_t i = 0; i < count; i++) {
        size_t t = corners[i] / 3;
        ff_vec3 n = ff_v3_normalize (sums[group[i]]);
        if (ff_v3_len2 (n) == 0)
            n = ff_v3 (self->face[3 * t], self->face[3 * t + 1], self->face[3 * t + 2]);
        float *out = self->corner + 3 * (size_t) corners[i];
        out[0] = (float) n.x, out[1] = (float) n.y, out[2] = (float) n.z;
    }
}

//  Sets self->face (unit face normals) and self->corner (smoothed corner
//  normals), listing the corners at each vertex in triangle order so the
//  result does not depend on anything but the mesh. -1 when out of memory.
static int
s_normals (s_mesh_t *self, ff_err_t *err)
{
    size_t corners = 3 * self->tri_count;
    self->face = malloc (self->tri_count * 3 * sizeof *self->face);
    self->corner = malloc (corners * 3 * sizeof *self->corner);
    size_t *offset = calloc (self->vertex_count + 1, sizeof *offset);
    uint32_t *list = malloc (corners * sizeof *list);
    uint8_t *group = NULL;
    int rc = self->face && self->corner && offset && list ? 0 : -1;
    if (rc == 0) {
        for (size_t t = 0; t < self->tri_count; t++) {
            ff_vec3 n = ff_v3_normalize (s_triangle_cross (self, t));
            memcpy (self->face + 3 * t, &n, sizeof n);
        }
        size_t largest = 0;
        for (size_t i = 0; i < corners; i++)
            offset[self->tri[i] + 1]++;
        for (size_t v = 0; v < self->vertex_count; v++) {
            largest = offset[v + 1] > largest ? offset[v + 1] : largest;
            offset[v + 1] += offset[v];
        }
        for (size_t i = 0; i < corners; i++)
            list[offset[self->tri[i]]++] = (uint32_t) i;
        for (size_t v = self->vertex_count; v > 0; v--)
            offset[v] = offset[v - 1];
        offset[0] = 0;
        group = malloc (largest ? largest : 1);
        rc = group ? 0 : -1;
    }
    for (size_t v = 0; rc == 0 && v < self->vertex_count; v++)
        s_vertex_normals (self, list + offset[v], offset[v + 1] - offset[v], group);
    free (offset);
    free (list);
    free (group);
    if (rc)
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory for the normals of %zu triangles",
                           self->path, self->tri_count);
    return 0;
}

//  -------------------------------------------------------------------------
//  Limits on the sampling, checked before it starts

//  Candidates triangle t will generate, about: its lattice, its edges.
static double
s_candidate_estimate (const s_mesh_t *self, size_t t, double h)
{
    double perimeter = 0;
    for (int c = 0; c < 3; c++)
        perimeter +=
            sqrt (ff_v3_dist2 (s_corner_point (self, t, c), s_corner_point (self, t, (c + 1) % 3)));
    double area = ff_v3_len (s_triangle_cross (self, t)) / 2;
    return area / (h * h) + 2 * perimeter / h + 3;
}

//  Checks the sample estimate, the candidate count and the span against
//  their limits; sets *candidates to the candidate estimate. -1 with
//  FF_ELIMIT naming the limit.
static int
s_check_budget (s_mesh_t *self, double *candidates, ff_err_t *err)
{
    double s = self->separation;
    double estimate = FF_MESH_DENSITY * self->area / (s * s);
    if (estimate > (double) self->max_points)
        return ff_err_set (err, FF_ELIMIT,
                           "%s: the surface (area %g) at separation %g needs about "
                           "%.0f samples, more than the max_points limit of %zu",
                           self->path, self->area, s, ceil (estimate), self->max_points);
    double span = 0;
    for (int a = 0; a < 3; a++)
        span = fmax (span, self->hi[a] - self->lo[a]);
    if (span / s > S_SPAN_MAX)
        return ff_err_set (err, FF_ELIMIT,
                           "%s: the mesh spans %g, more than %.0f separations of %g", self->path,
                           span, S_SPAN_MAX, s);
    double h = s / S_LATTICE_DIVISIONS, total = 0;
    for (size_t t = 0; t < self->tri_count; t++)
        total += s_candidate_estimate (self, t, h);
    double budget = S_CANDIDATES_PER_POINT * (double) self->max_points
                    + S_CANDIDATES_PER_TRIANGLE * (double) self->tri_count;
    if (total > budget)
        return ff_err_set (err, FF_ELIMIT,
                           "%s: sampling at separation %g would try about %.0f "
                           "candidate points (the triangles are long and thin), more than %.0f x "
                           "the max_points limit of %zu",
                           self->path, s, total, S_CANDIDATES_PER_POINT, self->max_points);
    *candidates = total;
    return 0;
}

//  -------------------------------------------------------------------------
//  Sampling. Candidates are generated triangle by triangle, collected in
//  batches, shuffled, and each accepted when no accepted sample facing the
//  same way lies within S of it. Accepted samples are found through a hash
//  of cells of edge S, so a candidate looks at 27 cells.

typedef struct
{
    float point[3]; //  compared as it will be stored
    int32_t key[3]; //  its cell
    uint32_t triangle;
    double bary[3];
} s_candidate_t;

static ff_vec3
s_candidate_point (const s_candidate_t *self)
{
    return ff_v3 (self->point[0], self->point[1], self->point[2]);
}

//  A batch's candidates lie in a small box of cells; their chain heads are
//  copied into a dense window once per batch, so a candidate looks its
//  neighbours up without hashing (the hash is the cost of sampling).
#define S_WINDOW_MAX 8192

typedef struct
{
    s_mesh_t *mesh;
    ff_terrain_t *terrain;
    uint32_t *next; //  per sample: the next sample in its cell
    size_t next_capacity;
    s_cells_t cells;
    double origin[3];
    double inv_cell; //  1 / S
    double s2;       //  S^2
    double h;        //  lattice spacing
    uint64_t rng;
    double work_total; //  candidates estimated
    double work_done;  //  candidates tried
    bool window_on;
    int32_t window_lo[3], window_dims[3];
    uint32_t window[S_WINDOW_MAX];
    size_t batch_count;
    s_candidate_t batch[S_BATCH];
} s_sampler_t;

//  The smoothed normal at bary in triangle t, not yet normalised: the
//  corner normals blended (the face normal where they cancel).
static ff_vec3
s_blend_normal (const s_mesh_t *self, size_t t, const double bary[3])
{
    const float *c = self->corner + 9 * t;
    ff_vec3 n = ff_v3 (0, 0, 0);
    for (int k = 0; k < 3; k++)
        n = ff_v3_madd (n, ff_v3 (c[3 * k], c[3 * k + 1], c[3 * k + 2]), bary[k]);
    if (!(ff_v3_len2 (n) > 1e-12))
        n = ff_v3 (self->face[3 * t], self->face[3 * t + 1], self->face[3 * t + 2]);
    return n;
}

//  True when unit m is within 120 degrees of the direction of v: the cosine
//  v.m / |v| above -1/2, without the square root.
static bool
s_faces_with (ff_vec3 v, ff_vec3 m)
{
    double d = ff_v3_dot (v, m);
    return d >= 0 || d * d < 0.25 * ff_v3_len2 (v);
}

//  The place of key in the window, or -1 when it lies outside.
static long
s_window_at (const s_sampler_t *self, const int32_t key[3])
{
    long at = 0;
    for (int a = 2; a >= 0; a--) {
        int32_t d = key[a] - self->window_lo[a];
        if (!self->window_on || d < 0 || d >= self->window_dims[a])
            return -1;
        at = at * self->window_dims[a] + d;
    }
    return at;
}

//  The head of the chain of samples in the cell key.
static uint32_t
s_head (const s_sampler_t *self, const int32_t key[3])
{
    long at = s_window_at (self, key);
    return at >= 0 ? self->window[at] : s_cells_find (&self->cells, key);
}

//  Opens the window over the batch's cells, one margin cell around, when
//  it fits; otherwise lookups go to the hash.
static void
s_window_open (s_sampler_t *self)
{
    int32_t lo[3], hi[3];
    for (int a = 0; a < 3; a++)
        lo[a] = hi[a] = self->batch[0].key[a];
    for (size_t i = 1; i < self->batch_count; i++)
        for (int a = 0; a < 3; a++) {
            int32_t k = self->batch[i].key[a];
            lo[a] = k < lo[a] ? k : lo[a];
            hi[a] = k > hi[a] ? k : hi[a];
        }
    self->window_on = false;
    double cells = 1;
    for (int a = 0; a < 3; a++) {
        self->window_lo[a] = lo[a] - 1;
        self->window_dims[a] = hi[a] - lo[a] + 3;
        cells *= self->window_dims[a];
    }
    if (cells > S_WINDOW_MAX)
        return;
    int32_t key[3];
    size_t at = 0;
    for (key[2] = lo[2] - 1; key[2] <= hi[2] + 1; key[2]++)
        for (key[1] = lo[1] - 1; key[1] <= hi[1] + 1; key[1]++)
            for (key[0] = lo[0] - 1; key[0] <= hi[0] + 1; key[0]++)
                self->window[at++] = s_cells_find (&self->cells, key);
    self->window_on = true;
}

//  True when an accepted sample facing within 120 degrees of the
//  candidate's normal lies closer than S to it. Blends the normal into *n
//  on demand (only when some sample is that close), saying so in
//  *have_normal.
static bool
s_is_covered (s_sampler_t *self, const s_candidate_t *candidate, ff_vec3 *n, bool *have_normal)
{
    const float *xyz = self->terrain->xyz, *nrm = self->terrain->nrm;
    ff_vec3 p = s_candidate_point (candidate);
    const int32_t *key = candidate->key;
    double f[3] = {(p.x - self->origin[0]) * self->inv_cell - key[0],
                   (p.y - self->origin[1]) * self->inv_cell - key[1],
                   (p.z - self->origin[2]) * self->inv_cell - key[2]};
    for (int c = 0; c < 27; c++) {
        if (c >= 7 && s_cell_gap2 (f, s_around[c]) >= 1)
            continue; //  no point of that cell is within S
        int32_t at[3] = {key[0] + s_around[c][0], key[1] + s_around[c][1], key[2] + s_around[c][2]};
        for (uint32_t j = s_head (self, at); j != S_NONE; j = self->next[j]) {
            ff_vec3 q = ff_v3 (xyz[3 * j], xyz[3 * j + 1], xyz[3 * j + 2]);
            if (ff_v3_dist2 (p, q) >= self->s2)
                continue;
            if (!*have_normal) {
                *n = s_blend_normal (self->mesh, candidate->triangle, candidate->bary);
                *have_normal = true;
            }
            if (s_faces_with (*n, ff_v3 (nrm[3 * j], nrm[3 * j + 1], nrm[3 * j + 2])))
                return true;
        }
    }
    return false;
}

//  Tries one candidate, accepting it as a sample unless covered. -1 when
//  the terrain's limit is reached or memory runs out.
static int
s_try (s_sampler_t *self, const s_candidate_t *candidate, ff_err_t *err)
{
    const s_mesh_t *mesh = self->mesh;
    ff_vec3 n;
    bool have_normal = false;
    if (s_is_covered (self, candidate, &n, &have_normal))
        return 0;
    if (!have_normal)
        n = s_blend_normal (mesh, candidate->triangle, candidate->bary);
    size_t index = self->terrain->count;
    if (index == self->next_capacity) {
        size_t want = self->next_capacity ? self->next_capacity * 2 : 1024;
        uint32_t *next = realloc (self->next, want * sizeof *next);
        if (!next)
            return ff_err_set (err, FF_ENOMEM, "%s: out of memory for %zu samples", mesh->path,
                               want);
        self->next = next;
        self->next_capacity = want;
    }
    if (ff_terrain_append (self->terrain, s_candidate_point (candidate), ff_v3_normalize (n), err))
        return ff_err_prefix (err, "%s: sampling at separation %g: ", mesh->path, mesh->separation);
    if (s_cells_push (&self->cells, candidate->key, (uint32_t) index, self->next))
        return ff_err_set (err, FF_ENOMEM, "%s: out of memory for %zu samples", mesh->path,
                           index + 1);
    long at = s_window_at (self, candidate->key);
    if (at >= 0)
        self->window[at] = (uint32_t) index;
    return 0;
}

//  Shuffles the batch (Fisher-Yates on a fixed-seed generator), tries each
//  candidate, empties the batch and reports progress.
static int
s_flush (s_sampler_t *self, ff_err_t *err)
{
    if (self->batch_count == 0)
        return 0;
    for (size_t i = self->batch_count; i > 1; i--) {
        size_t j = (size_t) (s_splitmix (&self->rng) % i);
        s_candidate_t swap = self->batch[i - 1];
        self->batch[i - 1] = self->batch[j];
        self->batch[j] = swap;
    }
    s_window_open (self);
    for (size_t i = 0; i < self->batch_count; i++)
        if (s_try (self, &self->batch[i], err))
            return -1;
    self->work_done += (double) self->batch_count;
    self->batch_count = 0;
    double done = self->work_total > 0 ? fmin (self->work_done / self->work_total, 1) : 1;
    s_progress (self->mesh, S_PROGRESS_PREPARE + (1 - S_PROGRESS_PREPARE) * done * 0.999);
    return 0;
}

//  Adds a candidate to the batch, flushing it when full.
static int
s_push (s_sampler_t *self, size_t t, double b0, double b1, double b2, ff_err_t *err)
{
    s_candidate_t *c = &self->batch[self->batch_count++];
    c->triangle = (uint32_t) t;
    c->bary[0] = b0, c->bary[1] = b1, c->bary[2] = b2;
    ff_vec3 p = ff_v3 (0, 0, 0);
    for (int k = 0; k < 3; k++)
        p = ff_v3_madd (p, s_corner_point (self->mesh, t, k), c->bary[k]);
    //  Stored as float, not merely cast: GCC 12's SLP vectoriser drops the
    //  rounding of (double) (float) x held in a double (the Makefile turns
    //  that pass off; this does not depend on it).
    c->point[0] = (float) p.x, c->point[1] = (float) p.y, c->point[2] = (float) p.z;
    s_cell_of (s_candidate_point (c), self->origin, self->inv_cell, c->key);
    return self->batch_count == S_BATCH ? s_flush (self, err) : 0;
}

//  A triangle in the plane frame of its longest edge: corner r at (0, 0),
//  corner r+1 at (length, 0), corner r+2 at (cx, cy) with 0 <= cx <= length
//  and cy > 0.
typedef struct
{
    int r;
    double length, cx, cy;
} s_frame_t;

static s_frame_t
s_frame_of (const s_mesh_t *mesh, size_t t)
{
    s_frame_t f = {0, 0, 0, 0};
    double longest = -1;
    for (int c = 0; c < 3; c++) {
        double d = ff_v3_dist2 (s_corner_point (mesh, t, c), s_corner_point (mesh, t, (c + 1) % 3));
        if (d > longest)
            longest = d, f.r = c;
    }
    ff_vec3 a = s_corner_point (mesh, t, f.r);
    ff_vec3 ab = ff_v3_sub (s_corner_point (mesh, t, (f.r + 1) % 3), a);
    ff_vec3 ac = ff_v3_sub (s_corner_point (mesh, t, (f.r + 2) % 3), a);
    f.length = ff_v3_len (ab);
    f.cx = ff_v3_dot (ac, ab) / f.length;
    f.cy = ff_v3_len (ff_v3_cross (ab, ac)) / f.length;
    return f;
}

//  Pushes lattice point (x, y) of the frame as barycentric coordinates.
static int
s_push_lattice (s_sampler_t *self, size_t t, const s_frame_t *f, double x, double y, ff_err_t *err)
{
    double b[3];
    double lc = y / f->cy;
    double lb = (x - f->cx * lc) / f->length;
    b[f->r] = 1 - lb - lc;
    b[(f->r + 1) % 3] = lb;
    b[(f->r + 2) % 3] = lc;
    return s_push (self, t, b[0], b[1], b[2], err);
}

//  Pushes the lattice points strictly inside the triangle in rows j0..j1,
//  columns i0..i1 (one tile).
static int
s_push_tile (s_sampler_t *self, size_t t, const s_frame_t *f, int64_t j0, int64_t j1, int64_t i0,
             int64_t i1, ff_err_t *err)
{
    double h = self->h;
    for (int64_t j = j0; j <= j1; j++) {
        double y = (double) j * h;
        double left = f->cx * y / f->cy, right = f->length + (f->cx - f->length) * y / f->cy;
        int64_t from = (int64_t) floor (left / h) + 1, to = (int64_t) ceil (right / h) - 1;
        for (int64_t i = from > i0 ? from : i0; i <= to && i <= i1; i++) {
            double x = (double) i * h;
            if (y < f->cy && x > left && x < right && s_push_lattice (self, t, f, x, y, err))
                return -1;
        }
    }
    return 0;
}

//  Pushes the triangle's lattice interior, tile by tile, so that each batch
//  is a compact patch, then the points along its edges (vertices included)
//  at spacing at most h.
static int
s_sample_triangle (s_sampler_t *self, size_t t, ff_err_t *err)
{
    const s_mesh_t *mesh = self->mesh;
    double h = self->h;
    s_frame_t f = s_frame_of (mesh, t);
    int64_t rows = (int64_t) ceil (f.cy / h) - 1;
    for (int64_t top = 0; top <= rows; top += S_TILE) {
        int64_t j0 = top > 1 ? top : 1, j1 = top + S_TILE - 1 < rows ? top + S_TILE - 1 : rows;
        if (j0 > j1)
            continue;
        //  Over these rows the triangle spans from the left edge's least x to
        //  the right edge's greatest.
        double left = f.cx * (double) j0 * h / f.cy;
        double right = f.length + (f.cx - f.length) * (double) j0 * h / f.cy;
        int64_t first = (int64_t) floor (left / h) + 1, last = (int64_t) ceil (right / h) - 1;
        for (int64_t i0 = first - first % S_TILE; i0 <= last; i0 += S_TILE)
            if (s_push_tile (self, t, &f, j0, j1, i0, i0 + S_TILE - 1, err))
                return -1;
    }
    for (int c = 0; c < 3; c++) {
        double length =
            sqrt (ff_v3_dist2 (s_corner_point (mesh, t, c), s_corner_point (mesh, t, (c + 1) % 3)));
        int64_t steps = (int64_t) ceil (length / h);
        steps = steps < 1 ? 1 : steps;
        for (int64_t k = 0; k < steps; k++) {
            double u = (double) k / (double) steps;
            double b[3] = {0, 0, 0};
            b[c] = 1 - u;
            b[(c + 1) % 3] = u;
            if (s_push (self, t, b[0], b[1], b[2], err))
                return -1;
        }
    }
    return 0;
}

//  The terrain of samples, or NULL with err filled.
static ff_terrain_t *
s_sample (s_mesh_t *mesh, double candidates, ff_err_t *err)
{
    s_sampler_t *self = calloc (1, sizeof *self);
    ff_terrain_t *terrain = ff_terrain_new (mesh->max_points);
    if (!self || !terrain) {
        free (self);
        ff_terrain_destroy (&terrain);
        ff_err_set (err, FF_ENOMEM, "%s: out of memory", mesh->path);
        return NULL;
    }
    self->mesh = mesh;
    self->terrain = terrain;
    for (int a = 0; a < 3; a++)
        self->origin[a] = mesh->lo[a] - 2 * mesh->separation;
    self->inv_cell = 1 / mesh->separation;
    self->s2 = mesh->separation * mesh->separation;
    self->h = mesh->separation / S_LATTICE_DIVISIONS;
    self->rng = 0x666f6f7466616c6cULL; //  "footfall"
    self->work_total = candidates;
    s_progress (mesh, S_PROGRESS_PREPARE);
    int rc = 0;
    for (size_t t = 0; rc == 0 && t < mesh->tri_count; t++)
        rc = s_sample_triangle (self, t, err);
    if (rc == 0)
        rc = s_flush (self, err);
    free (self->next);
    s_cells_free (&self->cells);
    free (self);
    if (rc)
        ff_terrain_destroy (&terrain);
    return terrain;
}

//  -------------------------------------------------------------------------

ff_terrain_t *
ff_mesh_import (const char *path, const ff_mesh_options_t *options, ff_err_t *err)
{
    if (!path || !options) {
        ff_err_set (err, FF_EINVAL, "ff_mesh_import: a path and options are required");
        return NULL;
    }
    s_mesh_t self = {.path = path};
    ff_terrain_t *terrain = NULL;
    double candidates = 0;
    int rc = s_resolve_options (&self, options, err);
    if (rc == 0) {
        s_progress (&self, 0);
        rc = s_read_triangles (&self, err);
    }
    if (rc == 0)
        rc = s_weld (&self, err);
    if (rc == 0)
        rc = s_drop_degenerate (&self, err);
    if (rc == 0)
        rc = s_orient (&self, err);
    if (rc == 0)
        rc = s_normals (&self, err);
    if (rc == 0)
        rc = s_check_budget (&self, &candidates, err);
    if (rc == 0)
        terrain = s_sample (&self, candidates, err);
    if (terrain)
        s_progress (&self, 1);
    free (self.pos);
    free (self.tri);
    free (self.face);
    free (self.corner);
    return terrain;
}
