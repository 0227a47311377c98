/* cli_io.h — input helpers shared by the CLI's subcommands (cli_io.c). */
#ifndef RI_CLI_IO_H
#define RI_CLI_IO_H

#include <stddef.h>
#include <stdio.h>

/* Reads all of f (at most max bytes) into a malloc'ed buffer (caller frees) and its length
 * into *len; NULL on error (errno set, EFBIG when larger than max). */
char *ri_cli_read_all(FILE *f, size_t max, size_t *len);

#endif
