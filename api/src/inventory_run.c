/* inventory_run.c — computing an inventory: the cases on a small thread pool, then the
 * sections' emission and the joints' ranking from the streamed case records.
 *
 * Design: case c is (joint k, traffic entry t of k's section); cases are numbered joint by
 * joint. Workers take case numbers from an atomic counter, answer each from the cache or
 * by running predict's pipeline on the case's request (the class template + the joint,
 * parsed and run by ri_api_parse_json / ri_api_run_case: the same numbers as predict), and
 * write a fixed-size record at offset c of an unlinked temporary file (pwrite: no lock).
 * After the pool, one sequential pass over the records (in case order, so the sums do not
 * depend on the scheduling) accumulates each section's impact roughness per train type
 * and the joints' ranking metrics; the section spectra follow from the accumulations. Only
 * these sums and three doubles per joint stay in memory.
 *
 * Section emission (CNOSSOS-EU Annex II 2.3, docs/inventory.md): per traffic entry the
 * total roughness L_R,TOT (G-1a, G-1b, A_3) plus the impact roughness of the section's
 * computed joints, sum_k 10^((L_req,k + 10 lg(T V / length))/10) (each joint's window energy
 * spread over the section: n_l = joints / length for identical joints), through the
 * continuous-track transfer functions L_H,TR and L_H,VEH (per wheel, + 10 lg(2 N_a) per
 * vehicle), + 10 lg(Q / (1000 v)) per metre; summed over the traffic entries. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "inventory_internal.h"

#define PROGRESS_PERIOD_S 0.2
#define KEY_EXTRA 32
#define STOP_EVERY 256 /* joints of the pass over the records between stop polls */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void ri_inventory_run_opts_default(ri_inventory_run_opts *o)
{
    memset(o, 0, sizeof *o);
}

typedef struct run_ctx {
    const ri_inventory *inv;
    const ri_inventory_run_opts *o;
    ri_inv_cache *cache;
    int fd;
    atomic_size_t next, done;
    atomic_int failed;
    pthread_mutex_t mu; /* pb, progress */
    ri_api_problem pb;
    double last_progress;
} run_ctx;

/* ---------------------------------------------------------------- one case */

static size_t joint_of_case(const ri_inventory *inv, size_t c)
{
    size_t lo = 0, hi = inv->n_joints; /* the last joint with case0 <= c */
    while (hi - lo > 1) {
        const size_t mid = lo + (hi - lo) / 2;
        if (inv->joints[mid].case0 <= c) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    return lo;
}

static int stop_cb(void *ctx)
{
    run_ctx *r = ctx;
    return atomic_load(&r->failed) || (r->o->stop && r->o->stop(r->o->stop_ctx));
}

static double num(const json_t *o, const char *key)
{
    const json_t *v = json_object_get(o, key);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

/* The case's numbers from predict's case object. -1 if one is missing. */
static int extract(const json_t *cj, ri_inv_caseval *v)
{
    memset(v, 0, sizeof *v);
    v->peak_force_kn = num(cj, "peak_force_kn");
    v->peak_force_ratio = num(cj, "peak_force_ratio");
    v->window_s = num(cj, "analysis_window_s");
    v->lwa_wheel_dba = num(json_object_get(cj, "sound_power_dba"), "total");
    v->rolling_dba = num(cj, "rolling_noise_dba");
    v->not_settled = strcmp(json_string_value(json_object_get(cj, "status")), "ok") != 0;
    size_t k;
    const json_t *iv;
    json_array_foreach(json_object_get(cj, "contact_loss"), k, iv)
    {
        v->contact_loss_s += num(iv, "end_s") - num(iv, "start_s");
    }
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        v->L_req_db[i] = NAN;
    }
    const json_t *bands = json_object_get(cj, "bands_hz");
    const json_t *L = json_object_get(cj, "equivalent_roughness_db");
    json_array_foreach(bands, k, iv)
    {
        size_t i;
        if (ri_band_index(json_number_value(iv), &i, NULL) != RI_OK) {
            return -1;
        }
        const json_t *x = json_array_get(L, k);
        v->L_req_db[i] = json_is_number(x) ? json_number_value(x) : -INFINITY;
    }
    return isfinite(v->peak_force_kn) && isfinite(v->window_s) && json_array_size(bands) > 0
               ? 0
               : -1;
}

json_t *ri_inv_case_request(const ri_inventory *inv, const ri_inv_joint *j, size_t t)
{
    const ri_inv_class *u = &inv->ucls[inv->sections[j->section].traffic[t].ucls];
    json_t *req = json_copy(u->tmpl);
    if (req && json_object_set(req, "joint", j->joint)) {
        json_decref(req);
        return NULL;
    }
    return req;
}

static int simulate(const ri_inventory *inv, const ri_inv_joint *j, size_t t, ri_api_worker *wk,
                    ri_api_stop_fn stop, void *stop_ctx, ri_inv_caseval *v, ri_api_problem *pb)
{
    json_t *req = ri_inv_case_request(inv, j, t), *cj = NULL;
    ri_request *rq = NULL;
    if (!req) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    int rc = ri_api_parse_json(req, &rq, pb);
    json_decref(req);
    rc = rc ? rc : ri_api_run_case(rq, 0, wk, stop, stop_ctx, &cj, pb);
    ri_request_free(&rq);
    if (rc == 0 && extract(cj, v) < 0) {
        rc = ri_api_fail(pb, 500, "", "the case result lacks a value the inventory needs");
    }
    json_decref(cj);
    return rc;
}

/* Prefixes pb's detail with the case it is about. Returns -1. */
static int case_failed(const ri_inventory *inv, const ri_inv_joint *j, const ri_inv_traffic *tf,
                       ri_api_problem *pb)
{
    const ri_inv_section *s = &inv->sections[j->section];
    char detail[sizeof pb->detail];
    snprintf(detail, sizeof detail, "%s", pb->detail);
    const int w = snprintf(pb->detail, sizeof pb->detail,
                           "joint \"%s\" (section \"%s\") x train \"%s\": ", j->id, s->id,
                           inv->trains[tf->train].id);
    if (w > 0 && (size_t)w < sizeof pb->detail) {
        snprintf(pb->detail + w, sizeof pb->detail - (size_t)w, "%.*s",
                 (int)(sizeof pb->detail - (size_t)w - 1), detail);
    }
    return -1;
}

/* Case c's record (joint k, its traffic entry t, the values) from the cache or computed. */
static int case_value(const ri_inventory *inv, ri_inv_cache *cache, size_t c, ri_api_worker *wk,
                      ri_api_stop_fn stop, void *stop_ctx, ri_inv_record *rec,
                      ri_api_problem *pb)
{
    const size_t k = joint_of_case(inv, c);
    const ri_inv_joint *j = &inv->joints[k];
    const size_t t = c - j->case0;
    const ri_inv_traffic *tf = &inv->sections[j->section].traffic[t];
    memset(rec, 0, sizeof *rec);
    rec->joint = k;
    rec->traffic = t;
    const size_t klen = strlen(j->key) + KEY_EXTRA;
    char *key = malloc(klen);
    if (!key) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    snprintf(key, klen, "%zu|%s", tf->ucls, j->key);
    if (!ri_inv_cache_get(cache, key, &rec->v)) {
        if (simulate(inv, j, t, wk, stop, stop_ctx, &rec->v, pb)) {
            ri_inv_cache_abandon(cache, key);
            free(key);
            return case_failed(inv, j, tf, pb);
        }
        ri_inv_cache_put(cache, key, &rec->v);
    }
    free(key);
    return 0;
}

static int run_one(run_ctx *r, size_t c, ri_api_worker *wk, ri_api_problem *pb)
{
    ri_inv_record rec;
    if (case_value(r->inv, r->cache, c, wk, stop_cb, r, &rec, pb)) {
        return -1;
    }
    const off_t at = (off_t)(c * sizeof rec);
    if (pwrite(r->fd, &rec, sizeof rec, at) != (ssize_t)sizeof rec) {
        return ri_api_fail(pb, 500, "", "writing the case records: %s",
                           errno == ENOSPC ? "no space left on the device" : "I/O error");
    }
    return 0;
}

static void report_progress(run_ctx *r, int final)
{
    if (!r->o->progress) {
        return;
    }
    const double t = now_s();
    if (!final && (t - r->last_progress < PROGRESS_PERIOD_S || pthread_mutex_trylock(&r->mu))) {
        return;
    }
    if (final) {
        pthread_mutex_lock(&r->mu);
    }
    ri_inventory_progress p;
    size_t misses = 0;
    ri_inv_cache_stats(r->cache, &p.cache_hits, &misses);
    p.cases_done = atomic_load(&r->done);
    p.cases_total = r->inv->n_cases;
    p.cases_computed = misses;
    r->last_progress = t;
    r->o->progress(r->o->progress_ctx, &p);
    pthread_mutex_unlock(&r->mu);
}

static void *worker(void *arg)
{
    run_ctx *r = arg;
    ri_api_worker *wk = ri_api_worker_new();
    ri_api_problem pb;
    memset(&pb, 0, sizeof pb);
    if (!wk) {
        ri_api_fail(&pb, 500, "", "out of memory (worker)");
    }
    while (wk && !stop_cb(r)) {
        const size_t c = atomic_fetch_add(&r->next, 1);
        if (c >= r->inv->n_cases) {
            break;
        }
        if (run_one(r, c, wk, &pb)) {
            break;
        }
        atomic_fetch_add(&r->done, 1);
        report_progress(r, 0);
    }
    if (pb.status && !atomic_exchange(&r->failed, 1)) {
        pthread_mutex_lock(&r->mu);
        r->pb = pb;
        pthread_mutex_unlock(&r->mu);
    }
    ri_api_worker_free(&wk);
    return NULL;
}

static int run_pool(run_ctx *r, unsigned n, ri_api_problem *pb)
{
    pthread_t *th = calloc(n, sizeof *th);
    unsigned started = 0;
    if (!th) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    for (; started < n; started++) {
        if (pthread_create(&th[started], NULL, worker, r) != 0) {
            break;
        }
    }
    if (started == 0) {
        free(th);
        return ri_api_fail(pb, 500, "", "cannot start a worker thread");
    }
    for (unsigned k = 0; k < started; k++) {
        pthread_join(th[k], NULL);
    }
    free(th);
    if (atomic_load(&r->failed)) {
        *pb = r->pb;
        return -1;
    }
    if (atomic_load(&r->done) < r->inv->n_cases) {
        return ri_api_fail(pb, 503, "",
                           "the inventory run was cancelled after %zu of %zu cases",
                           atomic_load(&r->done), r->inv->n_cases);
    }
    report_progress(r, 1);
    return 0;
}

/* ---------------------------------------------------------------- emission helpers */

int ri_inv_read_record(const ri_inventory_result *r, size_t c, ri_inv_record *rec)
{
    const off_t at = (off_t)(c * sizeof *rec);
    return pread(r->fd, rec, sizeof *rec, at) == (ssize_t)sizeof *rec ? 0 : -1;
}

static const ri_inv_traffic *traffic_of(const ri_inventory *inv, const ri_inv_record *rec)
{
    return &inv->sections[inv->joints[rec->joint].section].traffic[rec->traffic];
}

/* 10 lg(T V / length): the case's window energy spread along its section. */
static double spread_offset_db(const ri_inventory *inv, const ri_inv_record *rec)
{
    const ri_inv_section *s = &inv->sections[inv->joints[rec->joint].section];
    const double V = traffic_of(inv, rec)->speed_kmh / 3.6;
    return 10.0 * log10(rec->v.window_s * V / s->length_m);
}

double ri_inv_spread_db(const ri_inventory *inv, const ri_inv_record *rec, size_t band)
{
    return rec->v.L_req_db[band] + spread_offset_db(inv, rec);
}

double ri_inv_line_offset_db(const ri_inventory *inv, const ri_inv_section *s,
                             const ri_inv_traffic *t, size_t p)
{
    (void)s;
    const ri_inv_train *tr = &inv->trains[t->train];
    const double Q = t->per_h[p] * tr->vehicles; /* vehicles per hour */
    if (!(Q > 0.0)) {
        return -INFINITY;
    }
    return 10.0 * log10(2.0 * tr->axles) + 10.0 * log10(Q / (1000.0 * t->speed_kmh));
}

double ri_inv_case_energy_a(const ri_inventory_result *r, const ri_inv_record *rec, size_t p)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_section *s = &inv->sections[inv->joints[rec->joint].section];
    const ri_inv_traffic *t = traffic_of(inv, rec);
    const ri_inv_class_em *em = &r->em[t->ucls];
    const double off = ri_inv_line_offset_db(inv, s, t, p);
    if (!isfinite(off)) {
        return 0.0;
    }
    /* ri_inv_spread_db per band, its offset (and the A-weights) computed once */
    const double spread = spread_offset_db(inv, rec);
    double e = 0.0;
    for (size_t i = em->bands.lo; i <= em->bands.hi; i++) {
        const double L = rec->v.L_req_db[i] + spread;
        if (isfinite(L)) {
            e += pow(10.0, (L + em->transfer_wheel_db[i] + off + r->a_weight_db[i]) / 10.0);
        }
    }
    return e;
}

static void rolling_config(const ri_inv_class *u, ri_rolling_config *rc)
{
    ri_rolling_config_default(rc, u->speed_kmh / 3.6);
    rc->wheel_rough = u->rq->wheel_rough;
    rc->rail_rough = u->rq->rail_rough;
}

static int class_transfer(const ri_inventory *inv, size_t ui, ri_inv_class_em *em,
                          ri_api_problem *pb)
{
    const ri_inv_class *u = &inv->ucls[ui];
    ri_rolling_config rc;
    ri_radiation_result roll;
    ri_error err = {0};
    rolling_config(u, &rc);
    if (ri_rolling_noise(u->rq->rad[0], &rc, &roll, &err) < 0) {
        return ri_api_fail(pb, 422, "", "rolling noise at %g km/h: %s", u->speed_kmh, err.msg);
    }
    em->bands = roll.bands;
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        em->transfer_wheel_db[i] =
            i >= roll.bands.lo && i <= roll.bands.hi ? roll.L_total[i] - roll.L_R[i] : NAN;
    }
    return 0;
}

/* ---------------------------------------------------------------- the pass over records */

/* 1 (with the 503 in *pb) when the run is to stop; the pass after the cases can take
 * seconds for a large network, and a drain must not wait for it. */
static int stopped(const ri_inventory_result *r, ri_api_problem *pb)
{
    if (!r->stop || !r->stop(r->stop_ctx)) {
        return 0;
    }
    ri_api_fail(pb, 503, "",
                "the inventory run was cancelled after its cases, in the emission");
    return 1;
}

static void energy_add(double *sum_w, double L_db)
{
    if (isfinite(L_db)) {
        *sum_w += pow(10.0, L_db / 10.0);
    }
}

static void joint_metrics(ri_inventory_result *r, size_t k, const ri_inv_record *recs, size_t n)
{
    const ri_inventory *inv = r->inv;
    static const double weight_db[RI_INV_PERIODS] = {0.0, 5.0, 10.0}; /* L_den */
    double *m = &r->metric[k * RI_RANK_METRIC_COUNT];
    double e_den = 0.0;
    m[RI_RANK_PEAK_FORCE_RATIO] = NAN;
    m[RI_RANK_EXCESS_DBA] = NAN;
    for (size_t a = 0; a < n; a++) {
        const ri_inv_caseval *v = &recs[a].v;
        const double ex = v->lwa_wheel_dba - v->rolling_dba;
        m[RI_RANK_PEAK_FORCE_RATIO] =
            isnan(m[RI_RANK_PEAK_FORCE_RATIO])
                ? v->peak_force_ratio
                : fmax(m[RI_RANK_PEAK_FORCE_RATIO], v->peak_force_ratio);
        if (isfinite(ex)) {
            m[RI_RANK_EXCESS_DBA] =
                isnan(m[RI_RANK_EXCESS_DBA]) ? ex : fmax(m[RI_RANK_EXCESS_DBA], ex);
        }
        for (size_t p = 0; p < RI_INV_PERIODS; p++) {
            e_den += inv->period_h[p] / 24.0 * pow(10.0, weight_db[p] / 10.0) *
                     ri_inv_case_energy_a(r, &recs[a], p);
        }
    }
    m[RI_RANK_LDEN_DBA] = e_den > 0.0 ? 10.0 * log10(e_den) : NAN;
}

/* Reads the records in order; sums each traffic entry's impact energy per band into
 * imp[(traffic0[s] + t) * RI_BANDS_N + i] and fills the joints' metrics. */
static int records_pass(ri_inventory_result *r, double *imp, ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    size_t max_t = 1;
    for (size_t s = 0; s < inv->n_sections; s++) {
        max_t = inv->sections[s].n_traffic > max_t ? inv->sections[s].n_traffic : max_t;
    }
    ri_inv_record *recs = malloc(max_t * sizeof *recs);
    if (!recs) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    for (size_t k = 0; k < inv->n_joints; k++) {
        const ri_inv_joint *j = &inv->joints[k];
        const size_t n = inv->sections[j->section].n_traffic;
        if (k % STOP_EVERY == 0 && stopped(r, pb)) {
            free(recs);
            return -1;
        }
        for (size_t t = 0; t < n; t++) {
            if (ri_inv_read_record(r, j->case0 + t, &recs[t]) < 0) {
                free(recs);
                return ri_api_fail(pb, 500, "", "reading the case records: I/O error");
            }
            double *row = &imp[(r->traffic0[j->section] + t) * RI_BANDS_N];
            for (size_t i = 0; i < RI_BANDS_N; i++) {
                energy_add(&row[i], ri_inv_spread_db(inv, &recs[t], i));
            }
        }
        joint_metrics(r, k, recs, n);
    }
    free(recs);
    return 0;
}

/* ---------------------------------------------------------------- section spectra */

static int section_spectra(ri_inventory_result *r, size_t si, const double *imp,
                           ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    const ri_inv_section *s = &inv->sections[si];
    const double *g4 = ri_cnossos_column(RI_CNOSSOS_G4, 0, NULL); /* n_l = 0.01 1/m */
    double e[RI_INV_VARIANTS][RI_INV_PERIODS][RI_BANDS_N];
    memset(e, 0, sizeof e);
    for (size_t t = 0; t < s->n_traffic; t++) {
        const ri_inv_traffic *tf = &s->traffic[t];
        const ri_inv_class *u = &inv->ucls[tf->ucls];
        const double *row = &imp[(r->traffic0[si] + t) * RI_BANDS_N];
        double add[RI_BANDS_N];
        for (size_t i = 0; i < RI_BANDS_N; i++) {
            add[i] = row[i] > 0.0 ? 10.0 * log10(row[i]) : -INFINITY;
        }
        ri_rolling_config rc;
        ri_radiation_result res[RI_INV_VARIANTS];
        ri_error err = {0};
        rolling_config(u, &rc);
        if (ri_rolling_noise_with(u->rq->rad[0], &rc, NULL, add, &res[0], &err) < 0 ||
            ri_rolling_noise_with(u->rq->rad[0], &rc, NULL, NULL, &res[1], &err) < 0 ||
            ri_rolling_noise_with(u->rq->rad[0], &rc, g4, NULL, &res[2], &err) < 0) {
            return ri_api_fail(pb, 500, "", "section \"%s\": emission: %s", s->id, err.msg);
        }
        for (size_t p = 0; p < RI_INV_PERIODS; p++) {
            const double off = ri_inv_line_offset_db(inv, s, tf, p);
            for (size_t v = 0; v < RI_INV_VARIANTS; v++) {
                for (size_t i = res[v].bands.lo; isfinite(off) && i <= res[v].bands.hi; i++) {
                    energy_add(&e[v][p][i], res[v].L_total[i] + off);
                }
            }
        }
    }
    for (size_t v = 0; v < RI_INV_VARIANTS; v++) {
        for (size_t p = 0; p < RI_INV_PERIODS; p++) {
            for (size_t i = 0; i < RI_BANDS_N; i++) {
                r->lw[si][v][p][i] = e[v][p][i] > 0.0 ? 10.0 * log10(e[v][p][i]) : -INFINITY;
            }
            r->lwa[si][v][p] = ri_level_a_weighted(r->lw[si][v][p], ri_band_range_all());
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- ranking */

static const ri_inventory_result *sort_ctx; /* qsort has no context argument */
static pthread_mutex_t sort_mu = PTHREAD_MUTEX_INITIALIZER;

static int by_metric(const void *a, const void *b)
{
    const size_t x = *(const size_t *)a, y = *(const size_t *)b;
    const size_t m = sort_ctx->inv->ranking.metric;
    const double u = sort_ctx->metric[x * RI_RANK_METRIC_COUNT + m];
    const double v = sort_ctx->metric[y * RI_RANK_METRIC_COUNT + m];
    if (isnan(u) != isnan(v)) {
        return isnan(u) ? 1 : -1; /* no value: last */
    }
    if (!isnan(u) && u != v) {
        return u > v ? -1 : 1;
    }
    return (x > y) - (x < y); /* ties in input order */
}

static void rank_joints(ri_inventory_result *r)
{
    const size_t n = r->inv->n_joints;
    for (size_t k = 0; k < n; k++) {
        r->order[k] = k;
    }
    pthread_mutex_lock(&sort_mu);
    sort_ctx = r;
    qsort(r->order, n, sizeof *r->order, by_metric);
    sort_ctx = NULL;
    pthread_mutex_unlock(&sort_mu);
    for (size_t a = 0; a < n; a++) {
        r->rank[r->order[a]] = a + 1;
    }
}

/* ---------------------------------------------------------------- entry points */

static int open_records(const char *dir, int *fd, ri_api_problem *pb)
{
    if (!dir) {
        dir = getenv("TMPDIR"); /* NOLINT(concurrency-mt-unsafe): read, never set, here */
    }
    char path[512];
    snprintf(path, sizeof path, "%s/railimpact-inventory-XXXXXX", dir && *dir ? dir : "/tmp");
    *fd = mkstemp(path);
    if (*fd < 0) {
        return ri_api_fail(pb, 500, "", "cannot create the record file in %s",
                           dir && *dir ? dir : "/tmp");
    }
    unlink(path); /* removed with its last descriptor, whatever happens */
    return 0;
}

static int alloc_result(const ri_inventory *inv, ri_inventory_result *r)
{
    for (size_t i = 0; i < RI_BANDS_N; i++) {
        r->a_weight_db[i] = ri_band_a_weight(i);
    }
    size_t nt = 0;
    r->traffic0 = calloc(inv->n_sections, sizeof *r->traffic0);
    for (size_t s = 0; r->traffic0 && s < inv->n_sections; s++) {
        r->traffic0[s] = nt;
        nt += inv->sections[s].n_traffic;
    }
    r->metric = calloc(inv->n_joints * RI_RANK_METRIC_COUNT, sizeof *r->metric);
    r->order = calloc(inv->n_joints, sizeof *r->order);
    r->rank = calloc(inv->n_joints, sizeof *r->rank);
    r->em = calloc(inv->n_ucls ? inv->n_ucls : 1, sizeof *r->em);
    r->lw = calloc(inv->n_sections, sizeof *r->lw);
    r->lwa = calloc(inv->n_sections, sizeof *r->lwa);
    return r->traffic0 && r->metric && r->order && r->rank && r->em && r->lw && r->lwa ? 0 : -1;
}

static int emission(ri_inventory_result *r, ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    for (size_t u = 0; u < inv->n_ucls; u++) {
        if (class_transfer(inv, u, &r->em[u], pb)) {
            return -1;
        }
    }
    size_t nt = 0;
    for (size_t s = 0; s < inv->n_sections; s++) {
        nt += inv->sections[s].n_traffic;
    }
    double *imp = calloc((nt ? nt : 1) * RI_BANDS_N, sizeof *imp);
    if (!imp) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    int rc = records_pass(r, imp, pb);
    for (size_t s = 0; rc == 0 && s < inv->n_sections; s++) {
        rc = stopped(r, pb) ? -1 : section_spectra(r, s, imp, pb);
    }
    free(imp);
    return rc;
}

/* The pool, then the emission and the ranking; r is fully allocated. */
static int run_all(ri_inventory_result *r, run_ctx *ctx, ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    const long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    unsigned n = ctx->o->threads ? ctx->o->threads : (unsigned)(ncpu > 0 ? ncpu : 1);
    n = inv->n_cases && n > inv->n_cases ? (unsigned)inv->n_cases : n;
    r->threads = n ? n : 1;
    if (open_records(ctx->o->tmp_dir, &r->fd, pb)) {
        return -1;
    }
    ctx->fd = r->fd;
    const int rc = inv->n_cases ? run_pool(ctx, r->threads, pb) : 0;
    ri_inv_cache_stats(ctx->cache, &r->hits, &r->computed);
    if (rc || emission(r, pb)) {
        return -1;
    }
    rank_joints(r);
    return 0;
}

int ri_inventory_run(const ri_inventory *inv, const ri_inventory_run_opts *o,
                     ri_inventory_result **out, ri_api_problem *pb)
{
    ri_inventory_run_opts def;
    if (!o) {
        ri_inventory_run_opts_default(&def);
        o = &def;
    }
    if (!inv || !out) {
        return ri_api_fail(pb, 500, "", "ri_inventory_run: bad arguments");
    }
    *out = NULL;
    const double t0 = now_s();
    ri_inventory_result *r = calloc(1, sizeof *r);
    if (!r) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    r->inv = inv;
    r->fd = -1;
    r->stop = o->stop;
    r->stop_ctx = o->stop_ctx;
    run_ctx ctx = {.inv = inv, .o = o, .fd = -1};
    ctx.cache = ri_inv_cache_new(o->cache_capacity ? o->cache_capacity : 65536);
    if (!ctx.cache || alloc_result(inv, r) != 0) {
        ri_inv_cache_free(&ctx.cache);
        ri_inventory_result_free(&r);
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    pthread_mutex_init(&ctx.mu, NULL);
    const int rc = run_all(r, &ctx, pb);
    ri_inv_cache_free(&ctx.cache);
    pthread_mutex_destroy(&ctx.mu);
    if (rc) {
        ri_inventory_result_free(&r);
        return -1;
    }
    r->elapsed_s = now_s() - t0;
    r->stop = NULL; /* built: its stop_ctx may go */
    r->stop_ctx = NULL;
    *out = r;
    return 0;
}

/* ---------------------------------------------------------------- distributed runs */

struct ri_inventory_cases {
    const ri_inventory *inv;
    ri_inv_cache *cache;
};

size_t ri_inventory_record_size(void)
{
    return sizeof(ri_inv_caseval);
}

ri_inventory_cases *ri_inventory_cases_new(const ri_inventory *inv, size_t cache_capacity)
{
    ri_inventory_cases *w = calloc(1, sizeof *w);
    if (w) {
        w->inv = inv;
        w->cache = ri_inv_cache_new(cache_capacity ? cache_capacity : 65536);
    }
    if (w && !w->cache) {
        free(w);
        w = NULL;
    }
    return w;
}

void ri_inventory_cases_free(ri_inventory_cases **p)
{
    if (p && *p) {
        ri_inv_cache_free(&(*p)->cache);
        free(*p);
        *p = NULL;
    }
}

int ri_inventory_cases_run(ri_inventory_cases *w, size_t c0, size_t n, ri_api_worker *wk,
                           ri_api_stop_fn stop, void *stop_ctx, void *recs, size_t *hits,
                           size_t *computed, ri_api_problem *pb)
{
    const ri_inventory *inv = w->inv;
    if (c0 > inv->n_cases || n > inv->n_cases - c0) {
        return ri_api_fail(pb, 500, "", "cases %zu..%zu: the inventory has %zu", c0, c0 + n,
                           inv->n_cases);
    }
    size_t h0 = 0, m0 = 0, h1 = 0, m1 = 0;
    ri_inv_cache_stats(w->cache, &h0, &m0);
    ri_inv_caseval *out = recs;
    for (size_t a = 0; a < n; a++) {
        ri_inv_record rec;
        if (stop && stop(stop_ctx)) {
            return ri_api_fail(pb, 503, "", "stopped after %zu of %zu cases", a, n);
        }
        if (case_value(inv, w->cache, c0 + a, wk, stop, stop_ctx, &rec, pb)) {
            return -1;
        }
        memcpy(&out[a], &rec.v, sizeof rec.v);
    }
    ri_inv_cache_stats(w->cache, &h1, &m1);
    *hits = h1 - h0;
    *computed = m1 - m0;
    return 0;
}

/* Writes the records next() gives, in case order, to r's record file. */
static int store_records(ri_inventory_result *r, ri_inventory_records_fn next, void *ctx,
                         ri_api_problem *pb)
{
    const ri_inventory *inv = r->inv;
    size_t c = 0, k = 0;
    for (;;) {
        const void *recs = NULL;
        size_t n = 0;
        if (next(ctx, &recs, &n) != 0) {
            return ri_api_fail(pb, 503, "", "the case records could not be read");
        }
        if (n == 0) {
            break;
        }
        if (n > inv->n_cases - c) {
            return ri_api_fail(pb, 500, "", "more case records than cases (%zu)", inv->n_cases);
        }
        const ri_inv_caseval *v = recs;
        for (size_t a = 0; a < n; a++, c++) {
            while (k + 1 < inv->n_joints && inv->joints[k + 1].case0 <= c) {
                k++;
            }
            ri_inv_record rec;
            memset(&rec, 0, sizeof rec);
            rec.joint = k;
            rec.traffic = c - inv->joints[k].case0;
            memcpy(&rec.v, &v[a], sizeof rec.v);
            if (pwrite(r->fd, &rec, sizeof rec, (off_t)(c * sizeof rec)) !=
                (ssize_t)sizeof rec) {
                return ri_api_fail(pb, 500, "", "writing the case records: I/O error");
            }
        }
    }
    return c == inv->n_cases
               ? 0
               : ri_api_fail(pb, 500, "", "%zu case records for %zu cases", c, inv->n_cases);
}

int ri_inventory_result_from_records(const ri_inventory *inv, const char *tmp_dir,
                                     ri_inventory_records_fn next, void *ctx, size_t hits,
                                     size_t computed, double elapsed_s,
                                     ri_inventory_result **out, ri_api_problem *pb)
{
    *out = NULL;
    ri_inventory_result *r = calloc(1, sizeof *r);
    if (!r) {
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    r->inv = inv;
    r->fd = -1;
    r->threads = 1;
    if (alloc_result(inv, r) != 0) {
        ri_inventory_result_free(&r);
        return ri_api_fail(pb, 500, "", "out of memory");
    }
    if (open_records(tmp_dir, &r->fd, pb) || store_records(r, next, ctx, pb) ||
        emission(r, pb)) {
        ri_inventory_result_free(&r);
        return -1;
    }
    rank_joints(r);
    r->hits = hits;
    r->computed = computed;
    r->elapsed_s = elapsed_s;
    *out = r;
    return 0;
}

void ri_inventory_result_free(ri_inventory_result **p)
{
    if (!p || !*p) {
        return;
    }
    ri_inventory_result *r = *p;
    if (r->fd >= 0) {
        close(r->fd);
    }
    free(r->traffic0);
    free(r->metric);
    free(r->order);
    free(r->rank);
    free(r->em);
    free(r->lw);
    free(r->lwa);
    free(r);
    *p = NULL;
}
