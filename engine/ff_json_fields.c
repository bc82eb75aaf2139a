/*  ff_json_fields.c - what the JSON readers share. */
#include "ff_json_fields.h"

#include <stdbool.h>
#include <string.h>

const char *
ff_json_unknown_key (json_t *object, const char *const *known)
{
    const char *key;
    json_t *value;
    json_object_foreach (object, key, value)
    {
        bool found = false;
        for (int i = 0; known[i] && !found; i++)
            found = strcmp (key, known[i]) == 0;
        if (!found)
            return key;
    }
    return NULL;
}
