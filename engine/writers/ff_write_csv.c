/*  ff_write_csv.c - one row per key, for spreadsheets and game pipelines.

        kind,name,frame,tx,ty,tz,rx,ry,rz
        foot,foot_l,1,0.1,0,0,0,0,0

    kind is "foot" or "body", or for an upper-body node its role ("pelvis",
    "chest", "head", "shoulders", "tail", "arm", "knee"), name the node; rows
    go node by node (feet in rig order, the body, then the upper body's
    nodes in the rig's order), each node's keys in frame order. Positions
    are metres, rotations Euler XYZ degrees (Maya's default order xyz),
    numbers as ff_format_number writes them. Rows end with a line feed.
    Rig names never need quoting (they are validated), but a field that
    could break the row is quoted as RFC 4180 says.
*/
#include "ff_writers.h"

#include <string.h>

//  A text field, quoted (with quotes doubled) when it holds a comma, a
//  quote or a line break.
static void
s_field (ff_buf_t *out, const char *text)
{
    if (!strpbrk (text, ",\"\r\n")) {
        ff_buf_puts (out, text);
        return;
    }
    ff_buf_puts (out, "\"");
    for (const char *c = text; *c; c++)
        ff_buf_append (out, *c == '"' ? "\"\"" : c, *c == '"' ? 2 : 1);
    ff_buf_puts (out, "\"");
}

//  One row per key of a track, in the track's (frame) order.
static void
s_track (ff_buf_t *out, const char *kind, const char *name, const ff_track_t *track)
{
    for (int k = 0; k < track->count && !out->failed; k++) {
        const ff_key_t *key = &track->keys[k];
        double values[7] = {key->frame, key->pos.x, key->pos.y, key->pos.z,
                            key->rot.x, key->rot.y, key->rot.z};
        ff_buf_puts (out, kind);
        ff_buf_puts (out, ",");
        s_field (out, name);
        for (int v = 0; v < 7; v++) {
            ff_buf_puts (out, ",");
            ff__write_number (out, values[v]);
        }
        ff_buf_puts (out, "\n");
    }
}

//  Returns 0, or -1 when the buffer's limit was reached (out->failed).
int
ff_write_csv (const ff_walk_t *walk, ff_buf_t *out)
{
    ff_buf_puts (out, "kind,name,frame,tx,ty,tz,rx,ry,rz\n");
    for (int t = 0; t < ff__walk_track_count (walk); t++) {
        const ff_rig_node_t *node = ff__walk_track_node (walk, t);
        const char *kind = node                       ? ff_node_role_name (node->role)
                           : t < walk->rig.foot_count ? "foot"
                                                      : "body";
        s_track (out, kind, ff__walk_track_name (walk, t), ff__walk_track (walk, t));
    }
    return out->failed ? -1 : 0;
}
