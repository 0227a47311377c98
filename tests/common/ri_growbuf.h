/* ri_growbuf.h — the growable, NUL-terminated byte buffer shared by the test-side libcurl
 * clients (tests/http/http_harness.c, tests/bench/bench_load.c). Header-only: each client
 * keeps its own struct and passes its fields. Growth is geometric (results can be tens of
 * MB). The buffer is owned by the caller and released with free(). */
#ifndef RI_GROWBUF_H
#define RI_GROWBUF_H

#include <stdlib.h>
#include <string.h>

/* Appends len bytes of src to *p (holding *n bytes in *cap) and keeps it NUL-terminated.
 * Returns len, or 0 when memory runs out (libcurl then aborts the transfer). */
static inline size_t ri_growbuf_append(char **p, size_t *n, size_t *cap, const char *src,
                                       size_t len)
{
    if (*n + len + 1 > *cap) {
        size_t c = *cap ? 2 * *cap : 65536;
        while (c < *n + len + 1) {
            c *= 2;
        }
        char *q = realloc(*p, c);
        if (!q) {
            return 0;
        }
        *p = q;
        *cap = c;
    }
    memcpy(*p + *n, src, len);
    *n += len;
    (*p)[*n] = '\0';
    return len;
}

#endif
