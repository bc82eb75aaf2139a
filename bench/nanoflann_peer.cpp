/*  nanoflann_peer.cpp - nanoflann's KD-tree behind the C interface of
    nanoflann_peer.h. No exception crosses into C: a failed build is NULL.
*/
#include "nanoflann_peer.h"

#include <nanoflann.hpp>

#include <cstdio>
#include <new>

namespace {

//  The dataset adaptor nanoflann asks for: the caller's float array, in place.
struct s_cloud
{
    const float *xyz;
    size_t count;

    size_t kdtree_get_point_count () const { return count; }

    float kdtree_get_pt (uint32_t index, size_t dim) const
    {
        return xyz[3 * static_cast<size_t> (index) + dim];
    }

    //  false: let nanoflann compute the bounding box itself, as it does by default.
    template <class BBOX> bool kdtree_get_bbox (BBOX &) const { return false; }
};

typedef nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, s_cloud>, s_cloud,
                                            3, uint32_t>
    s_tree_t;

} // namespace

struct nanoflann_peer
{
    s_cloud cloud;
    s_tree_t *tree;
};

nanoflann_peer_t *
nanoflann_peer_new (const float *xyz, size_t count)
{
    if (!xyz || count == 0 || count >= UINT32_MAX)
        return NULL;
    nanoflann_peer_t *self = new (std::nothrow) nanoflann_peer_t;
    if (!self)
        return NULL;
    self->cloud.xyz = xyz;
    self->cloud.count = count;
    self->tree = NULL;
    try {
        //  The constructor builds the index.
        self->tree = new s_tree_t (3, self->cloud, nanoflann::KDTreeSingleIndexAdaptorParams (10));
    } catch (...) {
        delete self;
        return NULL;
    }
    return self;
}

void
nanoflann_peer_destroy (nanoflann_peer_t **self_p)
{
    if (self_p && *self_p) {
        delete (*self_p)->tree;
        delete *self_p;
        *self_p = NULL;
    }
}

uint32_t
nanoflann_peer_nearest (const nanoflann_peer_t *self, const float query[3], float *d2)
{
    uint32_t index = 0;
    float distance = 0;
    self->tree->knnSearch (query, 1, &index, &distance);
    if (d2)
        *d2 = distance;
    return index;
}

size_t
nanoflann_peer_memory (const nanoflann_peer_t *self)
{
    return self->tree->usedMemory (*self->tree) + sizeof *self + sizeof *self->tree;
}

const char *
nanoflann_peer_version (void)
{
    static char version[16];
    if (!version[0])
        snprintf (version, sizeof version, "%d.%d.%d", NANOFLANN_VERSION >> 8,
                  (NANOFLANN_VERSION >> 4) & 0xf, NANOFLANN_VERSION & 0xf);
    return version;
}
