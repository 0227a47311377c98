/* fuzz_csv.c — libFuzzer target for the server's CSV renderer (server/src/csv.c): input
 * that is JSON is rendered as the "scalars" table and then as every table the renderer
 * says the document has (the X-Tables list), as GET ... Accept: text/csv ?table=NAME
 * does. Each rendering must be a NUL-free string of the announced length; an unknown
 * table must be NULL. Seeds (fuzz/csv_corpus/) are result documents of the API layer
 * (with history, contact losses, spectra, analysis and radiation), so mutations start
 * from the shapes the daemon really renders.
 *   clang -fsanitize=fuzzer,address,undefined; see fuzz/CMakeLists.txt, tests/fuzz.cmake. */
#include <jansson.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "csv.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void render(const json_t *doc, const char *name, char *tables, size_t cap)
{
    size_t len = 0;
    char *csv = rid_csv_render(doc, name, &len, tables, cap);
    if (csv && strlen(csv) != len) {
        abort(); /* a NUL inside, or a wrong length: the HTTP layer sends len bytes */
    }
    free(csv);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    json_error_t e;
    json_t *doc = json_loadb((const char *)data, size, JSON_DECODE_ANY, &e);
    if (!doc) {
        return 0;
    }
    char tables[4096], again[4096];
    render(doc, "scalars", tables, sizeof tables);
    for (char *name = tables, *next = NULL; *name; name = next) { /* "a,b,c" */
        next = name + strcspn(name, ",");
        if (*next) {
            *next++ = '\0';
        }
        render(doc, name, again, sizeof again);
    }
    size_t len = 0;
    if (rid_csv_render(doc, "no such table \x01", &len, again, sizeof again)) {
        abort();
    }
    json_decref(doc);
    return 0;
}
