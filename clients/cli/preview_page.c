/*  preview_page.c - assembling the preview page from its template.

    clients/preview/page.html is the page with @@NAME@@ where the data goes;
    this file fills each one. Everything inlined is made safe for where it
    lands: base64 (three.js, the samples) has no markup characters at all,
    the walk's JSON has every '<' written as \u003c (it can only occur
    inside strings, where the escape reads back the same), the page's facts
    are numbers and rig names (letters, digits, '_', ':' and '|' only: the
    rig's parser refuses any other), and the viewer, inlined as source, is
    refused if it holds "</script" or "<!--".
*/
#include "preview_page.h"
#include "ff_bytes.h"
#include "ff_preview_assets.h"
#include "ff_writers.h"

#include <stdint.h>
#include <string.h>
#include <strings.h>

//  Samples encoded per base64 chunk (ff_write_base64): 12 position bytes
//  (and 3 colour bytes) a sample are whole groups of 3, so chunks need no
//  padding between them.
#define S_CHUNK_SAMPLES 256

int
cli_colour_from_name (const char *name, cli_colour_t *colour)
{
    if (strcmp (name, "height") == 0)
        *colour = CLI_COLOUR_HEIGHT;
    else if (strcmp (name, "normal") == 0)
        *colour = CLI_COLOUR_NORMAL;
    else
        return -1;
    return 0;
}

size_t
cli_preview_pick (size_t count, size_t max_samples, size_t i)
{
    if (count <= max_samples)
        return i;
    //  i * count / max_samples in 64 bits: i < max_samples <= CLI_PREVIEW_MAX_SAMPLES
    //  and count is a terrain's (at most 2^32), so the product cannot overflow
    return (size_t) ((uint64_t) i * count / max_samples);
}

//  A colour from a low-to-high ramp (viridis' five stops), t in [0, 1].
static void
s_ramp (double t, unsigned char rgb[3])
{
    static const unsigned char stops[5][3] = {
        {68, 1, 84}, {59, 82, 139}, {33, 145, 140}, {94, 201, 98}, {253, 231, 37}};
    if (!(t > 0))
        t = 0;
    if (t > 1)
        t = 1;
    double at = t * 4;
    int k = at >= 4 ? 3 : (int) at;
    double f = at - k;
    for (int c = 0; c < 3; c++)
        rgb[c] = (unsigned char) (stops[k][c] + (stops[k + 1][c] - stops[k][c]) * f + 0.5);
}

static void
s_colour (const ff_terrain_t *terrain, size_t i, cli_colour_t colour, double low, double high,
          unsigned char rgb[3])
{
    if (colour == CLI_COLOUR_NORMAL) {
        for (int c = 0; c < 3; c++) {
            double n = terrain->nrm[3 * i + c];
            rgb[c] = (unsigned char) ((n * 0.5 + 0.5) * 255 + 0.5);
        }
        return;
    }
    double y = terrain->xyz[3 * i + 1];
    s_ramp (high > low ? (y - low) / (high - low) : 0.5, rgb);
}

//  The shown samples' positions (colours false) or colours, as base64.
static int
s_samples (ff_buf_t *out, const ff_terrain_t *terrain, size_t shown, size_t max_samples,
           cli_colour_t colour, bool colours)
{
    ff_vec3 min, max;
    ff_terrain_bounds (terrain, &min, &max);
    uint8_t bytes[S_CHUNK_SAMPLES * 12];
    size_t used = 0;
    for (size_t s = 0; s < shown; s++) {
        size_t i = cli_preview_pick (terrain->count, max_samples, s);
        if (colours) {
            s_colour (terrain, i, colour, min.y, max.y, bytes + used);
            used += 3;
        } else {
            for (int c = 0; c < 3; c++)
                ff_put_f32le (bytes + used + 4 * c, terrain->xyz[3 * i + c]);
            used += 12;
        }
        if (used == sizeof bytes || (colours && used == S_CHUNK_SAMPLES * 3)) {
            if (ff_write_base64 (out, bytes, used))
                return -1;
            used = 0;
        }
    }
    return ff_write_base64 (out, bytes, used);
}

//  The walk's JSON, every '<' as \u003c so no "</script>" can end the
//  element early.
static int
s_walk_json (ff_buf_t *out, const ff_walk_t *walk, ff_err_t *err)
{
    ff_buf_t json;
    ff_buf_init (&json, out->limit);
    int rc = ff_write_json (walk, &json);
    if (rc == 0) {
        const char *from = json.data;
        const char *lt;
        while ((lt = strchr (from, '<'))) {
            ff_buf_append (out, from, (size_t) (lt - from));
            ff_buf_puts (out, "\\u003c");
            from = lt + 1;
        }
        ff_buf_puts (out, from);
    }
    ff_buf_free (&json);
    if (rc || out->failed)
        return ff_err_set (err, FF_ELIMIT, "preview: the page is larger than %zu bytes",
                           out->limit);
    return 0;
}

//  True when source, to be inlined in a <script>, could end the element or
//  change how the HTML parser reads it.
static bool
s_unsafe_inline (const unsigned char *source, size_t size)
{
    for (size_t i = 0; i + 4 <= size; i++) {
        if (source[i] != '<')
            continue;
        if (strncmp ((const char *) source + i, "<!--", 4) == 0
            || (i + 8 <= size && strncasecmp ((const char *) source + i, "</script", 8) == 0))
            return true;
    }
    return false;
}

static int
s_data_module (ff_buf_t *out, const char *name, const unsigned char *source, size_t size)
{
    ff_buf_printf (out, "\"%s\": \"data:text/javascript;base64,", name);
    ff_write_base64 (out, source, size);
    ff_buf_puts (out, "\"");
    return out->failed ? -1 : 0;
}

//  The rig's facts the page draws the feet by, as a member of the page's
//  facts: its name, rest axes and sole.
static void
s_rig_facts (ff_buf_t *out, const ff_rig_t *rig)
{
    ff_buf_puts (out, ", \"rig\": {\"name\": ");
    ff_buf_json_string (out, rig->name);
    ff_buf_puts (out, ", \"forward\": ");
    ff__write_vec3 (out, rig->forward, "[", "]");
    ff_buf_puts (out, ", \"up\": ");
    ff__write_vec3 (out, rig->up, "[", "]");
    ff_buf_puts (out, ", \"sole\": {\"length\": ");
    ff_buf_number (out, rig->sole.length);
    ff_buf_puts (out, ", \"width\": ");
    ff_buf_number (out, rig->sole.width);
    ff_buf_puts (out, ", \"heel\": ");
    ff_buf_number (out, rig->sole.heel);
    ff_buf_puts (out, ", \"ball\": ");
    ff_buf_number (out, rig->sole.ball);
    ff_buf_puts (out, "}}");
}

//  The rig's legs, as a member of the page's facts beside its "rig": the
//  body's pivot and mode, and each foot's hip and leg length, in the rig's
//  coordinates and the walk's order of feet (the caller checked they are the
//  rig's), so that the page can draw each leg from its hip on the body.
static void
s_leg_facts (ff_buf_t *out, const ff_rig_t *rig)
{
    ff_buf_puts (out, ", \"legs\": {\"pivot\": ");
    ff__write_vec3 (out, rig->pivot, "[", "]");
    ff_buf_printf (out, ", \"body_mode\": \"%s\", \"feet\": [",
                   rig->body_mode == FF_BODY_ALIGNED ? "aligned" : "upright");
    for (int f = 0; f < rig->foot_count; f++) {
        ff_buf_puts (out, f ? ", {\"name\": " : "{\"name\": ");
        ff_buf_json_string (out, rig->feet[f].name);
        ff_buf_puts (out, ", \"hip\": ");
        ff__write_vec3 (out, rig->feet[f].hip, "[", "]");
        ff_buf_puts (out, ", \"leg_length\": ");
        ff_buf_number (out, rig->feet[f].leg_length);
        ff_buf_puts (out, "}");
    }
    ff_buf_puts (out, "]}");
}

//  What fills the template's fields.
typedef struct
{
    const ff_walk_t *walk;
    const ff_terrain_t *terrain;
    const char *terrain_name; //  or NULL
    const ff_rig_t *rig;      //  or NULL
    size_t max_samples;
    cli_colour_t colour;
} s_page_t;

//  Fill one @@NAME@@ of the template.
static int
s_fill (ff_buf_t *out, const char *name, size_t length, const s_page_t *page, ff_err_t *err)
{
    const ff_walk_t *walk = page->walk;
    const ff_terrain_t *terrain = page->terrain;
    size_t max_samples = page->max_samples;
    cli_colour_t colour = page->colour;
    size_t shown = terrain->count < max_samples ? terrain->count : max_samples;
#define S_IS(token) (length == strlen (token) && strncmp (name, token, length) == 0)
    if (S_IS ("TITLE")) {
        ff_buf_puts (out, "footfall preview: ");
        ff_buf_xml_text (out, walk->rig.name);
        ff_buf_printf (out, ", %d steps on ", walk->steps_done);
        //  the terrain as its file is named (its base name), and its id's
        //  first 12 digits, as `footfall terrain info` prints them
        if (page->terrain_name) {
            const char *slash = strrchr (page->terrain_name, '/');
            ff_buf_xml_text (out, slash && slash[1] ? slash + 1 : page->terrain_name);
            ff_buf_puts (out, " (");
        }
        ff_buf_printf (out, "terrain %.12s", walk->terrain);
        if (page->terrain_name)
            ff_buf_puts (out, ")");
    } else if (S_IS ("IMPORTS")) {
        ff_buf_puts (out, "{\"imports\": {");
        s_data_module (out, "three", ff_asset_three_js, ff_asset_three_js_size);
        ff_buf_puts (out, ", ");
        s_data_module (out, "three/addons/controls/OrbitControls.js", ff_asset_orbit_js,
                       ff_asset_orbit_js_size);
        ff_buf_puts (out, "}}");
    } else if (S_IS ("WALK")) {
        return s_walk_json (out, walk, err);
    } else if (S_IS ("META")) {
        ff_vec3 min, max;
        ff_terrain_bounds (terrain, &min, &max);
        ff_buf_printf (out, "{\"samples_total\": %zu, \"samples_shown\": %zu, \"colour\": \"%s\", ",
                       terrain->count, shown, colour == CLI_COLOUR_NORMAL ? "normal" : "height");
        ff_buf_puts (out, "\"height_range\": [");
        ff_buf_number (out, min.y);
        ff_buf_puts (out, ", ");
        ff_buf_number (out, max.y);
        ff_buf_puts (out, "]");
        if (page->rig) {
            s_rig_facts (out, page->rig);
            s_leg_facts (out, page->rig);
        }
        ff_buf_puts (out, "}");
    } else if (S_IS ("NOTE")) {
        if (shown < terrain->count)
            ff_buf_printf (out, "showing %zu of %zu samples (decimated for display)", shown,
                           terrain->count);
        else
            ff_buf_printf (out, "showing all %zu samples", terrain->count);
    } else if (S_IS ("POSITIONS")) {
        return s_samples (out, terrain, shown, max_samples, colour, false);
    } else if (S_IS ("COLOURS")) {
        return s_samples (out, terrain, shown, max_samples, colour, true);
    } else if (S_IS ("VIEWER")) {
        if (s_unsafe_inline (ff_asset_viewer_js, ff_asset_viewer_js_size))
            return ff_err_set (err, FF_EINTERNAL,
                               "preview: clients/preview/viewer.js holds \"</script\" or \"<!--\": "
                               "it cannot be inlined (a build error)");
        ff_buf_append (out, ff_asset_viewer_js, ff_asset_viewer_js_size);
    } else {
        return ff_err_set (err, FF_EINTERNAL,
                           "preview: clients/preview/page.html: unknown field @@%.*s@@ (a build "
                           "error)",
                           (int) length, name);
    }
#undef S_IS
    return out->failed ? -1 : 0;
}

int
cli_preview_page (const ff_walk_t *walk, const ff_terrain_t *terrain, const char *terrain_name,
                  const ff_rig_t *rig, size_t max_samples, cli_colour_t colour, ff_buf_t *out,
                  ff_err_t *err)
{
    s_page_t page = {walk, terrain, terrain_name, rig, max_samples, colour};
    const char *from = (const char *) ff_asset_page_html;
    const char *end = from + ff_asset_page_html_size;
    while (from < end) {
        const char *open = strstr (from, "@@");
        const char *name = open ? open + 2 : NULL;
        const char *close = name ? strstr (name, "@@") : NULL;
        if (!close) {
            ff_buf_append (out, from, (size_t) (end - from));
            break;
        }
        ff_buf_append (out, from, (size_t) (open - from));
        if (s_fill (out, name, (size_t) (close - name), &page, err)) {
            if (out->failed)
                ff_err_set (err, FF_ELIMIT, "preview: the page is larger than %zu bytes",
                            out->limit);
            return -1;
        }
        from = close + 2;
    }
    if (out->failed)
        return ff_err_set (err, FF_ELIMIT, "preview: the page is larger than %zu bytes",
                           out->limit);
    return 0;
}
