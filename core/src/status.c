/* status.c — the status table and the error out-parameter (see railimpact/status.h). */
#include "railimpact/status.h"

#include <stdarg.h>
#include <stdio.h>

struct status_entry {
    int code;
    const char *name;
    const char *text;
};

static const struct status_entry status_table[] = {
#define RI_STATUS_ROW(sym, val, text) {(val), #sym, (text)},
    RI_STATUS_LIST(RI_STATUS_ROW)
#undef RI_STATUS_ROW
};

static const struct status_entry *status_find(int code)
{
    for (size_t i = 0; i < sizeof status_table / sizeof status_table[0]; i++) {
        if (status_table[i].code == code) {
            return &status_table[i];
        }
    }
    return NULL;
}

const char *ri_status_name(int code)
{
    const struct status_entry *e = status_find(code);
    return e ? e->name : "RI_UNKNOWN";
}

const char *ri_status_text(int code)
{
    const struct status_entry *e = status_find(code);
    return e ? e->text : "unknown status code";
}

int ri_error_set(ri_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        err->code = code;
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
    }
    return code;
}
