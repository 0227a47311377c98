/* fuzz_request.c — libFuzzer target for the request path of railimpactd: the bytes of a
 * request body go through ri_api_parse() exactly as the daemon does on POST; on failure
 * the problem document is built and serialised (what the client receives); on success the
 * case count is read and the request freed. Independently, input that is JSON is fed to
 * the server's CSV renderer (it flattens arbitrary JSON). No computation is run: cases
 * are bounded by the API layer's limits, parsing is what untrusted input reaches first.
 *   clang -fsanitize=fuzzer,address,undefined; see fuzz/CMakeLists.txt, tests/fuzz.cmake. */
#include <jansson.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "csv.h"
#include "railimpact_api/api.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_problem(const ri_api_problem *pb)
{
    if (pb->status < 400 || pb->status > 599) {
        abort(); /* every refusal maps to an HTTP error status */
    }
    json_t *p = ri_api_problem_json(pb);
    char *s = p ? ri_api_dumps(p) : NULL;
    if (!s) {
        abort();
    }
    free(s);
    json_decref(p);
}

static void feed_csv(const uint8_t *data, size_t size)
{
    json_error_t e;
    json_t *doc = json_loadb((const char *)data, size, 0, &e);
    if (!doc) {
        return;
    }
    char tables[512];
    size_t len = 0;
    char *csv = rid_csv_render(doc, "scalars", &len, tables, sizeof tables);
    if (csv && strlen(csv) != len) {
        abort();
    }
    free(csv);
    json_decref(doc);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ri_request *rq = NULL;
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (ri_api_parse((const char *)data, size, &rq, &pb) == 0) {
        if (!rq || ri_request_case_count(rq) == 0) {
            abort();
        }
        ri_request_free(&rq);
        if (rq) {
            abort();
        }
    } else {
        if (rq) {
            abort();
        }
        check_problem(&pb);
    }
    feed_csv(data, size);
    return 0;
}
