/*  ff_query_line.h - batched queries as JSON lines: parse, answer, write.

    One query a line:
      {"op":"snap","p":[x,y,z]}
      {"op":"next","from":[x,y,z],"dir":[x,y,z],"length":L}   (+ "reach", "max_angle")
      {"op":"normal","p":[x,y,z]}
    One answer a line, in order:
      {"index":i,"point":[x,y,z],"normal":[x,y,z]}
      {"error":"line 3: ...","code":"bad_request"}
    The in-process command and the farm client share this code, so an answer
    is the same bytes whichever answered it. See docs/query-format.md.
*/
#ifndef FF_QUERY_LINE_H_INCLUDED
#define FF_QUERY_LINE_H_INCLUDED

#include "ff_buf.h"
#include "ff_grid.h"

#define FF_QUERY_LINE_MAX 65536

typedef enum
{
    FF_QUERY_SNAP,
    FF_QUERY_NEXT,
    FF_QUERY_NORMAL
} ff_query_op_t;

typedef struct
{
    ff_query_op_t op;
    ff_vec3 p;                 //  snap, normal: the point; next: `from`
    ff_vec3 dir;               //  next only
    double length;             //  next only
    ff_next_options_t options; //  next only; NAN fields take the defaults
} ff_query_t;

//  Parse one line (not NUL-terminated; length bytes). -1 with err naming the
//  field when it is not a query.
int ff_query_parse (const char *line, size_t length, ff_query_t *query, ff_err_t *err);

//  Answer a parsed query on a grid.
int ff_query_run (const ff_grid_t *grid, const ff_query_t *query, ff_hit_t *hit, ff_err_t *err);

//  Write an answer line, and an error line ("line N: message" when number
//  is not 0), each ending in a newline.
void ff_query_write_hit (ff_buf_t *out, const ff_hit_t *hit);
void ff_query_error_line (ff_buf_t *out, size_t number, ff_status_t code, const char *message);

//  Parse, run and write the answer to one line. 0 for an answer, -1 when the
//  answer written is an error.
int ff_query_line_answer (const ff_grid_t *grid, const char *line, size_t length, size_t number,
                          ff_buf_t *out);

//  True for a line of only white space: it is skipped, not answered.
bool ff_query_line_is_blank (const char *line, size_t length);

#endif
