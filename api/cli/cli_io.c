/* cli_io.c — input helpers shared by the CLI's subcommands. */
#include "cli_io.h"

#include <errno.h>
#include <stdlib.h>

char *ri_cli_read_all(FILE *f, size_t max, size_t *len)
{
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    while (buf) {
        n += fread(buf + n, 1, cap - n, f);
        if (ferror(f)) {
            break;
        }
        if (n < cap) {
            *len = n;
            return buf;
        }
        if (cap >= max) {
            errno = EFBIG;
            break;
        }
        char *nb = realloc(buf, cap * 2);
        if (!nb) {
            break;
        }
        buf = nb;
        cap *= 2;
    }
    free(buf);
    return NULL;
}
