/*  ff_json_fields.h - what the JSON readers share.

    The rig, query and walk readers refuse any field they do not know, so
    that a misspelt one is never silently ignored; each names it in its own
    words.
*/
#ifndef FF_JSON_FIELDS_H_INCLUDED
#define FF_JSON_FIELDS_H_INCLUDED

#include <jansson.h>

//  The first key of object that is not in known (a NULL-terminated list), or
//  NULL when every key is known.
const char *ff_json_unknown_key (json_t *object, const char *const *known);

#endif
