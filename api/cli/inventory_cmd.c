/* inventory_cmd.c — `railimpact inventory`: a network inventory in, result files out.
 *
 *   railimpact inventory [options] INVENTORY.json
 *   railimpact inventory [options] --joints J.csv|.geojson --sections S.csv|.geojson
 *                        [--traffic T.csv]
 *   options: --out DIR (default inventory-results), --threads N, --cache N,
 *            --rank-by peak_force_ratio|excess_over_rolling_dba|lden_contribution_dba_per_m,
 *            --top N, --threshold METRIC=VALUE (repeatable), --options FILE.json
 *            (periods, ranking, analysis, trains for file inputs)
 *
 * Design: a shell over railimpact_api/inventory.h — read the files, parse (every error is
 * reported before any computation, exit 2), run on a thread pool with progress on stderr
 * when stderr is a terminal, write DIR through ri_inventory_write_dir (temporary files,
 * renamed only when all are complete). Exit status as predict: 0, 1 failure, 2 bad input. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli_io.h"
#include "inventory_cmd.h"
#include "railimpact_api/inventory.h"

#define MAX_INPUT_BYTES (1024u << 20)

typedef struct inv_args {
    const char *json, *joints, *sections, *traffic, *out, *options;
    unsigned threads;
    size_t cache;
    int rank_by; /* -1: the inventory's */
    long top;    /* -1: the inventory's */
    double threshold[RI_RANK_METRIC_COUNT];
} inv_args;

static char *slurp(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf = f ? ri_cli_read_all(f, MAX_INPUT_BYTES, len) : NULL;
    if (f) {
        fclose(f);
    }
    return buf;
}

static int problem_exit(const ri_api_problem *pb)
{
    json_t *j = ri_api_problem_json(pb);
    char *s = j ? ri_api_dumps(j) : NULL;
    fprintf(stderr, "%s\n", s ? s : pb->detail);
    free(s);
    json_decref(j);
    return ri_api_exit_code(pb);
}

static int usage_error(const char *msg, const char *arg)
{
    fprintf(stderr, "railimpact inventory: %s%s%s\n(see railimpact --help)\n", msg,
            arg ? " " : "", arg ? arg : "");
    return 2;
}

static int metric_index(const char *name)
{
    for (int k = 0; k < RI_RANK_METRIC_COUNT; k++) {
        if (strcmp(ri_rank_metric_names[k], name) == 0) {
            return k;
        }
    }
    return -1;
}

static int parse_threshold(inv_args *a, const char *spec)
{
    const char *eq = strchr(spec, '=');
    char name[96];
    if (!eq || (size_t)(eq - spec) >= sizeof name) {
        return -1;
    }
    snprintf(name, sizeof name, "%.*s", (int)(eq - spec), spec);
    const int k = metric_index(name);
    char *end;
    const double v = strtod(eq + 1, &end);
    if (k < 0 || end == eq + 1 || *end || !isfinite(v)) {
        return -1;
    }
    a->threshold[k] = v;
    return 0;
}

static int parse_count(const char *s, long lo, long hi, long *out)
{
    char *end;
    errno = 0;
    const long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < lo || v > hi) {
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_args(int argc, char **argv, inv_args *a)
{
    for (int k = 0; k < argc; k++) {
        const char *o = argv[k], *v = k + 1 < argc ? argv[k + 1] : NULL;
        long n = 0;
        const char **dest = strcmp(o, "--joints") == 0     ? &a->joints
                            : strcmp(o, "--sections") == 0 ? &a->sections
                            : strcmp(o, "--traffic") == 0  ? &a->traffic
                            : strcmp(o, "--out") == 0      ? &a->out
                            : strcmp(o, "--options") == 0  ? &a->options
                                                           : NULL;
        if (o[0] != '-' || strcmp(o, "-") == 0) {
            if (a->json) {
                return usage_error("more than one inventory file:", o);
            }
            a->json = o;
            continue;
        }
        if (!v) {
            return usage_error("missing value after", o);
        }
        k++;
        if (dest) {
            *dest = v;
        } else if (strcmp(o, "--threads") == 0 && parse_count(v, 1, 256, &n) == 0) {
            a->threads = (unsigned)n;
        } else if (strcmp(o, "--cache") == 0 && parse_count(v, 1, 100000000, &n) == 0) {
            a->cache = (size_t)n;
        } else if (strcmp(o, "--top") == 0 && parse_count(v, 0, 1000000000, &n) == 0) {
            a->top = n;
        } else if (strcmp(o, "--rank-by") == 0 && metric_index(v) >= 0) {
            a->rank_by = metric_index(v);
        } else if (strcmp(o, "--threshold") == 0 && parse_threshold(a, v) == 0) {
            continue;
        } else {
            return usage_error("bad option or value:", o);
        }
    }
    if (!a->json == !(a->joints || a->sections)) {
        return usage_error("give an inventory JSON file, or --joints and --sections", NULL);
    }
    if (!a->json && (!a->joints || !a->sections)) {
        return usage_error("--joints and --sections go together", NULL);
    }
    return 0;
}

static void progress(void *ctx, const ri_inventory_progress *p)
{
    (void)ctx;
    fprintf(stderr, "\rcases %zu / %zu (%.0f %%), computed %zu, cache hits %zu   ",
            p->cases_done, p->cases_total,
            p->cases_total ? 100.0 * (double)p->cases_done / (double)p->cases_total : 100.0,
            p->cases_computed, p->cache_hits);
    if (p->cases_done == p->cases_total) {
        fputc('\n', stderr);
    }
}

typedef struct inputs {
    char *buf[4];
    size_t len[4];
    json_t *options;
} inputs;

static void inputs_free(inputs *in)
{
    for (int k = 0; k < 4; k++) {
        free(in->buf[k]);
    }
    json_decref(in->options);
}

static int read_input(const char *path, inputs *in, int k, ri_api_problem *pb)
{
    if (!path) {
        return 0;
    }
    in->buf[k] = slurp(path, &in->len[k]);
    if (!in->buf[k]) {
        memset(pb, 0, sizeof *pb);
        pb->status = 422;
        snprintf(pb->title, sizeof pb->title, "Invalid request");
        snprintf(pb->detail, sizeof pb->detail, "%s: cannot read the file", path);
        return -1;
    }
    return 0;
}

static int load(const inv_args *a, inputs *in, ri_inventory **inv, ri_api_problem *pb)
{
    if (read_input(a->json, in, 0, pb) || read_input(a->joints, in, 1, pb) ||
        read_input(a->sections, in, 2, pb) || read_input(a->traffic, in, 3, pb)) {
        return -1;
    }
    if (a->json) {
        return ri_inventory_parse(in->buf[0], in->len[0], a->json, inv, pb);
    }
    if (a->options) {
        json_error_t e;
        in->options = json_load_file(a->options, JSON_REJECT_DUPLICATES, &e);
        if (!json_is_object(in->options)) {
            memset(pb, 0, sizeof *pb);
            pb->status = 422;
            snprintf(pb->title, sizeof pb->title, "Invalid request");
            snprintf(pb->detail, sizeof pb->detail, "%s: line %d: %s", a->options, e.line,
                     in->options ? "the options must be a JSON object" : e.text);
            return -1;
        }
    }
    const ri_inventory_file j = {a->joints, in->buf[1], in->len[1]};
    const ri_inventory_file s = {a->sections, in->buf[2], in->len[2]};
    const ri_inventory_file t = {a->traffic, in->buf[3], in->len[3]};
    return ri_inventory_parse_files(&j, &s, a->traffic ? &t : NULL, in->options, inv, pb);
}

static void apply_ranking(const inv_args *a, ri_inventory *inv)
{
    ri_inventory_ranking rk = ri_inventory_get_ranking(inv);
    if (a->rank_by >= 0) {
        rk.metric = (ri_rank_metric)a->rank_by;
    }
    if (a->top >= 0) {
        rk.top_n = (size_t)a->top;
    }
    for (int k = 0; k < RI_RANK_METRIC_COUNT; k++) {
        if (!isnan(a->threshold[k])) {
            rk.threshold[k] = a->threshold[k];
        }
    }
    ri_inventory_set_ranking(inv, &rk);
}

int ri_cli_inventory(int argc, char **argv)
{
    inv_args a = {.out = "inventory-results", .rank_by = -1, .top = -1};
    for (int k = 0; k < RI_RANK_METRIC_COUNT; k++) {
        a.threshold[k] = NAN;
    }
    if (parse_args(argc, argv, &a)) {
        return 2;
    }
    inputs in;
    memset(&in, 0, sizeof in);
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    ri_inventory *inv = NULL;
    ri_inventory_result *res = NULL;
    int rc = load(&a, &in, &inv, &pb);
    inputs_free(&in);
    if (rc == 0) {
        apply_ranking(&a, inv);
        ri_inventory_run_opts o;
        ri_inventory_run_opts_default(&o);
        o.threads = a.threads;
        o.cache_capacity = a.cache;
        o.progress = isatty(STDERR_FILENO) ? progress : NULL;
        rc = ri_inventory_run(inv, &o, &res, &pb);
    }
    rc = rc ? rc : ri_inventory_write_dir(res, a.out, &pb);
    if (rc == 0) {
        json_t *s = ri_inventory_summary(res);
        fprintf(stderr,
                "railimpact inventory: %zu joints, %lld cases (%lld computed, %lld "
                "cache hits) in %.1f s -> %s\n",
                ri_inventory_joint_count(inv),
                (long long)json_integer_value(json_object_get(s, "cases")),
                (long long)json_integer_value(json_object_get(s, "cases_computed")),
                (long long)json_integer_value(json_object_get(s, "cache_hits")),
                json_number_value(json_object_get(s, "elapsed_s")), a.out);
        json_decref(s);
    }
    ri_inventory_result_free(&res);
    ri_inventory_free(&inv);
    return rc ? problem_exit(&pb) : 0;
}
