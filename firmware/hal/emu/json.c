#include "firmware/hal/emu/json.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define JSON_MAX_DEPTH 32

typedef struct {
    const char *p;
    int line, col;
    char *err;
    size_t err_cap;
    int failed;
} reader;

static void advance(reader *r)
{
    if (*r->p == '\n') {
        r->line++;
        r->col = 1;
    } else {
        r->col++;
    }
    r->p++;
}

static void skip_space(reader *r)
{
    while (*r->p == ' ' || *r->p == '\t' || *r->p == '\n' || *r->p == '\r')
        advance(r);
}

static dc_json *error(reader *r, const char *what)
{
    if (!r->failed)
        snprintf(r->err, r->err_cap, "line %d, column %d: %s", r->line, r->col, what);
    r->failed = 1;
    return NULL;
}

static dc_json *node(reader *r, dc_json_kind kind)
{
    dc_json *j = calloc(1, sizeof *j);
    if (j == NULL)
        return error(r, "out of memory");
    j->kind = kind;
    j->line = r->line;
    j->col = r->col;
    return j;
}

static char *read_string(reader *r)
{
    size_t cap = 32, n = 0;
    char *s = malloc(cap);
    if (s == NULL)
        return (char *)error(r, "out of memory");
    advance(r); /* opening quote */
    for (;;) {
        char c = *r->p;
        if (c == '\0' || c == '\n') {
            free(s);
            return (char *)error(r, "unterminated string");
        }
        if ((unsigned char)c < 0x20) {
            free(s);
            return (char *)error(r, "control character in string");
        }
        advance(r);
        if (c == '"')
            break;
        if (c == '\\') {
            char e = *r->p;
            const char *map = "\"\"\\\\//b\bf\fn\nr\rt\t";
            const char *hit = NULL;
            for (const char *m = map; *m; m += 2)
                if (*m == e)
                    hit = m;
            if (hit == NULL) {
                free(s);
                return (char *)error(r, "unsupported escape in string (\\u is not accepted)");
            }
            c = hit[1];
            advance(r);
        }
        if (n + 2 > cap) {
            char *t = realloc(s, cap *= 2);
            if (t == NULL) {
                free(s);
                return (char *)error(r, "out of memory");
            }
            s = t;
        }
        s[n++] = c;
    }
    s[n] = '\0';
    return s;
}

static dc_json *parse_value(reader *r, int depth);

static dc_json *parse_container(reader *r, int depth, int object)
{
    dc_json *j = node(r, object ? DC_JSON_OBJECT : DC_JSON_ARRAY);
    if (j == NULL)
        return NULL;
    char close = object ? '}' : ']';
    advance(r);
    skip_space(r);
    if (*r->p == close) {
        advance(r);
        return j;
    }
    dc_json **tail = &j->child;
    for (;;) {
        skip_space(r);
        char *key = NULL;
        if (object) {
            if (*r->p != '"') {
                dc_json_free(j);
                return error(r, "expected a quoted key");
            }
            key = read_string(r);
            if (key == NULL) {
                dc_json_free(j);
                return NULL;
            }
            for (dc_json *m = j->child; m; m = m->next)
                if (strcmp(m->key, key) == 0) {
                    free(key);
                    dc_json_free(j);
                    return error(r, "duplicate key");
                }
            skip_space(r);
            if (*r->p != ':') {
                free(key);
                dc_json_free(j);
                return error(r, "expected ':' after the key");
            }
            advance(r);
        }
        dc_json *v = parse_value(r, depth + 1);
        if (v == NULL) {
            free(key);
            dc_json_free(j);
            return NULL;
        }
        v->key = key;
        *tail = v;
        tail = &v->next;
        skip_space(r);
        if (*r->p == ',') {
            advance(r);
            continue;
        }
        if (*r->p == close) {
            advance(r);
            return j;
        }
        dc_json_free(j);
        return error(r, object ? "expected ',' or '}'" : "expected ',' or ']'");
    }
}

static int match_word(reader *r, const char *w)
{
    size_t n = strlen(w);
    if (strncmp(r->p, w, n) != 0)
        return 0;
    for (size_t k = 0; k < n; k++)
        advance(r);
    return 1;
}

static dc_json *parse_value(reader *r, int depth)
{
    if (depth > JSON_MAX_DEPTH)
        return error(r, "nested too deeply");
    skip_space(r);
    char c = *r->p;
    if (c == '{' || c == '[')
        return parse_container(r, depth, c == '{');
    if (c == '"') {
        dc_json *j = node(r, DC_JSON_STRING);
        if (j == NULL)
            return NULL;
        j->string = read_string(r);
        if (j->string == NULL) {
            free(j);
            return NULL;
        }
        return j;
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
        dc_json *j = node(r, DC_JSON_NUMBER);
        if (j == NULL)
            return NULL;
        char *end = NULL;
        j->number = strtod(r->p, &end);
        if (end == r->p) {
            free(j);
            return error(r, "bad number");
        }
        while (r->p < end)
            advance(r);
        return j;
    }
    dc_json_kind kind = DC_JSON_NULL;
    double value = 0;
    if (match_word(r, "true")) {
        kind = DC_JSON_BOOL;
        value = 1;
    } else if (match_word(r, "false")) {
        kind = DC_JSON_BOOL;
    } else if (!match_word(r, "null")) {
        return error(r, c == '\0' ? "unexpected end of text" : "expected a value");
    }
    dc_json *j = node(r, kind);
    if (j != NULL)
        j->number = value;
    return j;
}

dc_json *dc_json_parse(const char *text, char *err, size_t err_cap)
{
    reader r = {text, 1, 1, err, err_cap, 0};
    dc_json *root = parse_value(&r, 0);
    if (root == NULL)
        return NULL;
    skip_space(&r);
    if (*r.p != '\0') {
        dc_json_free(root);
        return error(&r, "text after the end of the value");
    }
    return root;
}

void dc_json_free(dc_json *j)
{
    while (j != NULL) {
        dc_json *next = j->next;
        dc_json_free(j->child);
        free(j->string);
        free(j->key);
        free(j);
        j = next;
    }
}

const dc_json *dc_json_get(const dc_json *obj, const char *key)
{
    if (obj == NULL || obj->kind != DC_JSON_OBJECT)
        return NULL;
    for (const dc_json *m = obj->child; m; m = m->next)
        if (strcmp(m->key, key) == 0)
            return m;
    return NULL;
}

size_t dc_json_count(const dc_json *arr)
{
    size_t n = 0;
    for (const dc_json *m = arr ? arr->child : NULL; m; m = m->next)
        n++;
    return n;
}

const char *dc_json_kind_name(dc_json_kind k)
{
    static const char *const names[] = {"null", "a boolean", "a number", "a string", "an array", "an object"};
    return names[k];
}
