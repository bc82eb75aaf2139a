/*  ff_bytes.h - little-endian encoding of fixed-width values.

    Every file and wire format Footfall defines is little-endian. These helpers
    assemble and split values byte by byte, so the code is right on any host
    and never reads through a misaligned pointer.
*/
#ifndef FF_BYTES_H_INCLUDED
#define FF_BYTES_H_INCLUDED

#include <stdint.h>
#include <string.h>

static inline void
ff_put_u16le (uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t) v;
    p[1] = (uint8_t) (v >> 8);
}

static inline void
ff_put_u32le (uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t) (v >> (8 * i));
}

static inline void
ff_put_u64le (uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t) (v >> (8 * i));
}

static inline void
ff_put_f32le (uint8_t *p, float f)
{
    uint32_t bits;
    memcpy (&bits, &f, 4);
    ff_put_u32le (p, bits);
}

static inline uint16_t
ff_get_u16le (const uint8_t *p)
{
    return (uint16_t) (p[0] | (p[1] << 8));
}

static inline uint32_t
ff_get_u32le (const uint8_t *p)
{
    return (uint32_t) p[0] | ((uint32_t) p[1] << 8) | ((uint32_t) p[2] << 16)
           | ((uint32_t) p[3] << 24);
}

static inline uint64_t
ff_get_u64le (const uint8_t *p)
{
    return (uint64_t) ff_get_u32le (p) | ((uint64_t) ff_get_u32le (p + 4) << 32);
}

static inline float
ff_get_f32le (const uint8_t *p)
{
    uint32_t bits = ff_get_u32le (p);
    float f;
    memcpy (&f, &bits, 4);
    return f;
}

#endif
