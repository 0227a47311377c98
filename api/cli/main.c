/* railimpact — command-line front end of the JSON contract.
 *
 *   railimpact predict [FILE]   request from FILE (or stdin) → response JSON on stdout
 *   railimpact inventory ...    a network inventory → result files (inventory_cmd.c)
 *   railimpact --help | --version
 *
 * Design: a thin shell over ri_api_predict() and ri_api_dumps(), so the CLI prints exactly
 * what the server serves. Exit status: 0 success; 2 invalid request (the problem JSON on
 * stderr, nothing on stdout); 1 computation failure (problem on stderr); 2 for bad usage. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli_io.h"
#include "inventory_cmd.h"
#include "railimpact_api/api.h"

#ifndef RI_VERSION
#define RI_VERSION "unknown"
#endif

#define MAX_REQUEST_BYTES (64u << 20)

static void usage(FILE *to)
{
    fputs(
        "usage: railimpact predict [FILE]\n"
        "       railimpact inventory [--out DIR] INVENTORY.json\n"
        "       railimpact inventory [--out DIR] --joints FILE --sections FILE [--traffic "
        "FILE]\n"
        "           [--threads N] [--cache N] [--top N] [--rank-by METRIC]\n"
        "           [--threshold METRIC=VALUE] [--options FILE.json]\n"
        "       railimpact --help | --version\n"
        "\n"
        "Reads a railimpact v1 request (JSON) from FILE, or from standard input when FILE is\n"
        "absent or \"-\", predicts the wheel/rail impact at the rail joint it describes and\n"
        "writes the response JSON to standard output.\n"
        "\n"
        "Exit status: 0 success; 1 computation failure; 2 invalid request or bad usage.\n"
        "Errors are RFC 9457 problem JSON on standard error. See docs/api.md.\n"
        "\n"
        "inventory ranks every joint of a network (JSON, or CSV/GeoJSON files) and writes\n"
        "joints.csv, sections.csv, lw_railway.csv, joints.geojson, lw_railway.geojson (when\n"
        "sections have geometries) and summary.json into DIR (default inventory-results).\n"
        "METRIC: peak_force_ratio, excess_over_rolling_dba, lden_contribution_dba_per_m.\n"
        "See docs/inventory.md.\n",
        to);
}

/* errno's text in buf (owned by the caller): the POSIX strerror_r, since strerror may
 * share a static buffer between threads. */
static const char *errno_text(int e, char *buf, size_t n)
{
    if (strerror_r(e, buf, n) != 0) {
        snprintf(buf, n, "error %d", e);
    }
    return buf;
}

static void print_problem(const ri_api_problem *pb)
{
    json_t *j = ri_api_problem_json(pb);
    char *s = j ? ri_api_dumps(j) : NULL;
    if (s) {
        fprintf(stderr, "%s\n", s);
    } else {
        fprintf(stderr, "railimpact: %s\n", pb->detail);
    }
    free(s);
    json_decref(j);
}

/* A problem of our own (I/O, usage), printed like the library's. */
static int fail(int status, const char *fmt, const char *arg)
{
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    pb.status = status;
    snprintf(pb.title, sizeof pb.title, "%s", status == 400 ? "Bad input" : "I/O error");
    snprintf(pb.detail, sizeof pb.detail, fmt, arg);
    print_problem(&pb);
    return status >= 500 ? 1 : 2;
}

static int predict(const char *path)
{
    const int from_stdin = !path || strcmp(path, "-") == 0;
    FILE *f = from_stdin ? stdin : fopen(path, "rb");
    char msg[128];
    if (!f) {
        return fail(400, "cannot open the request file: %s",
                    errno_text(errno, msg, sizeof msg));
    }
    size_t len = 0;
    char *body = ri_cli_read_all(f, MAX_REQUEST_BYTES, &len);
    const int read_errno = errno; /* fclose may change errno */
    if (!from_stdin) {
        fclose(f);
    }
    if (!body) {
        return fail(400, "cannot read the request: %s",
                    errno_text(read_errno, msg, sizeof msg));
    }
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    json_t *resp = ri_api_predict(body, len, &pb);
    free(body);
    if (!resp) {
        print_problem(&pb);
        return ri_api_exit_code(&pb);
    }
    char *s = ri_api_dumps(resp);
    json_decref(resp);
    if (!s) {
        return fail(500, "%s", "out of memory serialising the response");
    }
    const int ok = fputs(s, stdout) >= 0 && fputc('\n', stdout) != EOF && fflush(stdout) == 0;
    free(s);
    return ok ? 0 : 1;
}

int main(int argc, char **argv)
{
    if (argc >= 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        usage(stdout);
        return 0;
    }
    if (argc >= 2 && strcmp(argv[1], "--version") == 0) {
        printf("railimpact %s (request contract v1)\n", RI_VERSION);
        return 0;
    }
    if (argc >= 2 && strcmp(argv[1], "inventory") == 0) {
        return ri_cli_inventory(argc - 2, argv + 2);
    }
    if (argc >= 2 && argc <= 3 && strcmp(argv[1], "predict") == 0) {
        return predict(argc == 3 ? argv[2] : NULL);
    }
    usage(stderr);
    return 2;
}
