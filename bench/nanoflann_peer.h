/*  nanoflann_peer.h - nanoflann's KD-tree behind a C interface, the peer the
    benchmark measures the grid beside.

    The tree is nanoflann's KDTreeSingleIndexAdaptor over float points with
    L2_Simple_Adaptor<float>, 3 dimensions, leaf size 10 (nanoflann's
    default): the configuration a C++ user would reach for first. It indexes
    points only (no normals), and it reads them in place from the caller's
    array, which it never copies.
*/
#ifndef NANOFLANN_PEER_H_INCLUDED
#define NANOFLANN_PEER_H_INCLUDED

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct nanoflann_peer nanoflann_peer_t;

//  Build a KD-tree over count points, xyz holding x y z of each. The array is
//  borrowed, not copied: it must outlive the peer and stay unchanged. count
//  must be at least 1 and below 2^32. Returns NULL when out of memory.
nanoflann_peer_t *nanoflann_peer_new (const float *xyz, size_t count);

//  Free the tree and set *self_p to NULL. Safe on NULL and twice.
void nanoflann_peer_destroy (nanoflann_peer_t **self_p);

//  The index of the point nearest query (knnSearch with k = 1), and its
//  squared distance as nanoflann computes it (in float) in *d2.
uint32_t nanoflann_peer_nearest (const nanoflann_peer_t *self, const float query[3], float *d2);

//  Bytes the tree holds (its node pool and index array, as nanoflann counts
//  them), not counting the borrowed points.
size_t nanoflann_peer_memory (const nanoflann_peer_t *self);

//  The nanoflann version compiled in, such as "1.4.2".
const char *nanoflann_peer_version (void);

#ifdef __cplusplus
}
#endif

#endif
