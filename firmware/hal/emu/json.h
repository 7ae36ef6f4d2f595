/* A small JSON reader for the emulator's scenario files: the whole text is
 * parsed into a tree (heap, at start-up only); errors name line and column. */
#ifndef DC_EMU_JSON_H
#define DC_EMU_JSON_H

#include <stddef.h>

typedef enum { DC_JSON_NULL, DC_JSON_BOOL, DC_JSON_NUMBER, DC_JSON_STRING, DC_JSON_ARRAY, DC_JSON_OBJECT } dc_json_kind;

typedef struct dc_json dc_json;
struct dc_json {
    dc_json_kind kind;
    double number;  /* NUMBER; BOOL as 0/1 */
    char *string;   /* STRING value; key of an object member */
    char *key;      /* set on object members */
    dc_json *child; /* first element or member */
    dc_json *next;  /* next sibling */
    int line, col;  /* where the value starts */
};

/* Parses text; returns the root, or NULL with a message in err. */
dc_json *dc_json_parse(const char *text, char *err, size_t err_cap);
void dc_json_free(dc_json *j);

/* Member of an object by key, NULL when absent. */
const dc_json *dc_json_get(const dc_json *obj, const char *key);
size_t dc_json_count(const dc_json *arr);
const char *dc_json_kind_name(dc_json_kind k);

#endif
