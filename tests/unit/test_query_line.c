/*  test_query_line.c - JSON-lines queries: answers, and errors naming the field. */
#include "ff_test.h"
#include "ff_query_line.h"
#include "ff_terrain_gen.h"

void
test_query_lines_answer_and_refuse (void)
{
    ff_gen_options_t o = ff_gen_options_default ();
    o.size = 4;
    o.separation = 0.1;
    ff_terrain_t *t = ff_terrain_generate (FF_GEN_PLANE, &o, NULL);
    ff_grid_t *grid = ff_grid_new (&t, NULL, NULL);
    ff_buf_t out;
    ff_buf_init (&out, 0);
    const char *snap = "{\"op\":\"snap\",\"p\":[0.01,5,0.02]}";
    FF_CHECK (ff_query_line_answer (grid, snap, strlen (snap), 1, &out) == 0);
    FF_CHECK_STR (out.data, "{\"index\":820,\"point\":[0.05,0,0.05],\"normal\":[0,1,0]}\n");
    out.length = 0;
    const char *next = "{\"op\":\"next\",\"from\":[0.05,0,0.05],\"dir\":[0,0,1],\"length\":1}";
    FF_CHECK (ff_query_line_answer (grid, next, strlen (next), 2, &out) == 0);
    FF_CHECK_CONTAINS (out.data, "\"point\":[0.05,0,1.05]");
    static const struct
    {
        const char *line, *expect;
    } bad[] = {
        {"{\"op\":\"snap\"}", "line 7: \\\"p\\\" is missing"},
        {"{\"op\":\"snap\",\"p\":[1,2]}", "\\\"p\\\" must be an array of 3 numbers"},
        {"{\"op\":\"jump\",\"p\":[1,2,3]}", "'jump' is not one of snap, next, normal"},
        {"{\"p\":[1,2,3]}", "\\\"op\\\" is missing"},
        {"[1,2,3]", "a query must be a JSON object"},
        {"{\"op\":\"snap\",\"p\":[1,2,3],\"q\":1}", "\\\"q\\\" is not a field of this query"},
        {"not json", "not JSON"},
        {"{\"op\":\"next\",\"from\":[0,0,0],\"dir\":[0,1,0],\"length\":1}",
         "parallel to the surface normal"},
        {"{\"op\":\"next\",\"from\":[0,0,0],\"dir\":[1,0,0],\"length\":1,\"reach\":0.01,"
         "\"max_angle\":0}",
         "\"code\":\"no_foothold\""},
        {"{\"op\":\"next\",\"from\":[0,0,0],\"dir\":[1,0,0],\"length\":-3}",
         "length must be positive"},
        {"{\"op\":\"snap\",\"p\":[1e300,0,0]}", "beyond the query limit"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        out.length = 0;
        FF_CHECK_MSG (ff_query_line_answer (grid, bad[i].line, strlen (bad[i].line), 7, &out) == -1,
                      "case %zu answered: %s", i, out.data);
        FF_CHECK_CONTAINS (out.data, bad[i].expect);
        FF_CHECK_CONTAINS (out.data, "{\"error\":\"line 7: ");
    }
    //  a step off a 4 m plane with a short reach finds nothing
    out.length = 0;
    const char *off = "{\"op\":\"next\",\"from\":[1.95,0,0.05],\"dir\":[1,0,0],\"length\":3,"
                      "\"reach\":0.01}";
    FF_CHECK (ff_query_line_answer (grid, off, strlen (off), 3, &out) == 0); //  itself is in reach
    FF_CHECK (ff_query_line_is_blank (" \t\r", 3));
    FF_CHECK (!ff_query_line_is_blank (" x", 2));
    ff_buf_free (&out);
    ff_grid_destroy (&grid);
}
