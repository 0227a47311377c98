/* strbuf.h — a growable, NUL-terminated byte buffer for response bodies. An allocation
 * failure latches `failed`; callers check once at the end (sb_take returns NULL). */
#ifndef RID_STRBUF_H
#define RID_STRBUF_H

#include <stddef.h>

typedef struct rid_strbuf {
    char *data; /* owned; NULL until the first append */
    size_t len, cap;
    int failed;
} rid_strbuf;

void sb_append(rid_strbuf *b, const char *s, size_t n);
void sb_puts(rid_strbuf *b, const char *s);
void sb_printf(rid_strbuf *b, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Returns the buffer (caller frees with free(); "" if empty) or NULL if any append failed.
 * The strbuf is reset either way. */
char *sb_take(rid_strbuf *b, size_t *len);
void sb_free(rid_strbuf *b);

#endif
