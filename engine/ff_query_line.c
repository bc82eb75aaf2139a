/*  ff_query_line.c - JSON-lines queries. */
#include "ff_query_line.h"
#include "ff_json_fields.h"

#include <jansson.h>
#include <string.h>

static int
s_vector (json_t *root, const char *field, ff_vec3 *out, ff_err_t *err)
{
    json_t *value = json_object_get (root, field);
    if (!value)
        return ff_err_set (err, FF_EINVAL, "\"%s\" is missing", field);
    if (!json_is_array (value) || json_array_size (value) != 3)
        return ff_err_set (err, FF_EINVAL, "\"%s\" must be an array of 3 numbers", field);
    double v[3];
    for (int a = 0; a < 3; a++) {
        json_t *item = json_array_get (value, (size_t) a);
        if (!json_is_number (item))
            return ff_err_set (err, FF_EINVAL, "\"%s\"[%d] must be a number", field, a);
        v[a] = json_number_value (item);
    }
    *out = ff_v3 (v[0], v[1], v[2]);
    return 0;
}

static int
s_number (json_t *root, const char *field, bool required, double *out, ff_err_t *err)
{
    json_t *value = json_object_get (root, field);
    if (!value) {
        if (required)
            return ff_err_set (err, FF_EINVAL, "\"%s\" is missing", field);
        return 0;
    }
    if (!json_is_number (value))
        return ff_err_set (err, FF_EINVAL, "\"%s\" must be a number", field);
    *out = json_number_value (value);
    return 0;
}

static int
s_known (json_t *root, const char *const *known, ff_err_t *err)
{
    const char *key = ff_json_unknown_key (root, known);
    if (key)
        return ff_err_set (err, FF_EINVAL, "\"%.60s\" is not a field of this query", key);
    return 0;
}

int
ff_query_parse (const char *line, size_t length, ff_query_t *query, ff_err_t *err)
{
    static const char *const point_fields[] = {"op", "p", NULL};
    static const char *const next_fields[] = {"op",    "from",      "dir", "length",
                                              "reach", "max_angle", NULL};
    if (length > FF_QUERY_LINE_MAX)
        return ff_err_set (err, FF_ELIMIT, "longer than %d bytes", FF_QUERY_LINE_MAX);
    json_error_t parse_error;
    json_t *root = json_loadb (line, length, JSON_REJECT_DUPLICATES, &parse_error);
    if (!root)
        return ff_err_set (err, FF_EINVAL, "not JSON: %s (column %d)", parse_error.text,
                           parse_error.column);
    int rc = -1;
    memset (query, 0, sizeof *query);
    query->options.reach = query->options.max_angle = NAN;
    json_t *op = json_is_object (root) ? json_object_get (root, "op") : NULL;
    const char *name = json_is_string (op) ? json_string_value (op) : NULL;
    if (!json_is_object (root))
        ff_err_set (err, FF_EINVAL, "a query must be a JSON object");
    else if (!name)
        ff_err_set (err, FF_EINVAL, "\"op\" is missing (one of snap, next, normal)");
    else if (strcmp (name, "snap") == 0 || strcmp (name, "normal") == 0) {
        query->op = name[0] == 's' ? FF_QUERY_SNAP : FF_QUERY_NORMAL;
        if (s_known (root, point_fields, err) == 0 && s_vector (root, "p", &query->p, err) == 0)
            rc = 0;
    } else if (strcmp (name, "next") == 0) {
        query->op = FF_QUERY_NEXT;
        if (s_known (root, next_fields, err) == 0 && s_vector (root, "from", &query->p, err) == 0
            && s_vector (root, "dir", &query->dir, err) == 0
            && s_number (root, "length", true, &query->length, err) == 0
            && s_number (root, "reach", false, &query->options.reach, err) == 0
            && s_number (root, "max_angle", false, &query->options.max_angle, err) == 0)
            rc = 0;
    } else
        ff_err_set (err, FF_EINVAL, "\"op\": '%.40s' is not one of snap, next, normal", name);
    json_decref (root);
    return rc;
}

int
ff_query_run (const ff_grid_t *grid, const ff_query_t *query, ff_hit_t *hit, ff_err_t *err)
{
    switch (query->op) {
        case FF_QUERY_SNAP:
            return ff_grid_snap (grid, query->p, hit, err);
        case FF_QUERY_NORMAL:
            return ff_grid_normal (grid, query->p, hit, err);
        case FF_QUERY_NEXT:
            return ff_grid_next (grid, query->p, query->dir, query->length, &query->options, hit,
                                 err);
        default:
            return ff_err_set (err, FF_EINVAL, "unknown query op %d", (int) query->op);
    }
}

static void
s_vector_out (ff_buf_t *out, ff_vec3 v)
{
    ff_buf_puts (out, "[");
    ff_buf_number (out, v.x);
    ff_buf_puts (out, ",");
    ff_buf_number (out, v.y);
    ff_buf_puts (out, ",");
    ff_buf_number (out, v.z);
    ff_buf_puts (out, "]");
}

void
ff_query_write_hit (ff_buf_t *out, const ff_hit_t *hit)
{
    ff_buf_printf (out, "{\"index\":%u,\"point\":", hit->index);
    s_vector_out (out, hit->point);
    ff_buf_puts (out, ",\"normal\":");
    s_vector_out (out, hit->normal);
    ff_buf_puts (out, "}\n");
}

void
ff_query_error_line (ff_buf_t *out, size_t number, ff_status_t code, const char *message)
{
    char text[FF_ERR_MESSAGE_MAX + 32];
    if (number)
        snprintf (text, sizeof text, "line %zu: %s", number, message);
    else
        snprintf (text, sizeof text, "%s", message);
    ff_buf_puts (out, "{\"error\":");
    ff_buf_json_string (out, text);
    ff_buf_printf (out, ",\"code\":\"%s\"}\n", ff_status_name (code));
}

int
ff_query_line_answer (const ff_grid_t *grid, const char *line, size_t length, size_t number,
                      ff_buf_t *out)
{
    ff_query_t query;
    ff_hit_t hit;
    ff_err_t err;
    if (ff_query_parse (line, length, &query, &err) || ff_query_run (grid, &query, &hit, &err)) {
        ff_query_error_line (out, number, err.code, err.message);
        return -1;
    }
    ff_query_write_hit (out, &hit);
    return 0;
}

bool
ff_query_line_is_blank (const char *line, size_t length)
{
    for (size_t i = 0; i < length; i++)
        if (line[i] != ' ' && line[i] != '\t' && line[i] != '\r')
            return false;
    return true;
}
