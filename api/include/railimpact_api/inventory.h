/* railimpact_api/inventory.h — network inventories (issue 8): every joint of a line with
 * its traffic, ranked for maintenance and exported as a noise-map source table.
 *
 * Flow (one way): input (JSON inventory, or CSV / GeoJSON files) -> ri_inventory_parse*()
 * validates everything and resolves the cases (joints x the train types of their section)
 * into predict requests -> ri_inventory_run() computes each distinct case once (a bounded
 * cache keyed by the resolved case), on a small thread pool, streaming every case result to
 * a temporary record file -> the writers stream the outputs (ranked joints, sections, the
 * NoiseModelling LW_RAILWAY table) from that file. Only per-joint ranking keys and
 * per-section spectra are held in memory, never the network's case results.
 * Columns, units and formulas: docs/inventory.md.
 *
 * Ownership: ri_inventory and ri_inventory_result are released with their _free(&p); a
 * result borrows its inventory (free the result first). json_t * returns are NEW
 * references. Failures fill an ri_api_problem (status 422 for bad input, naming the file,
 * row and field; 500 otherwise). */
#ifndef RAILIMPACT_INVENTORY_H
#define RAILIMPACT_INVENTORY_H

#include <jansson.h>
#include <stddef.h>
#include <stdio.h>

#include "railimpact_api/api.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ri_inventory ri_inventory; /* validated, immutable; shareable */

/* A JSON inventory {"trains", "sections", "joints", "periods"?, "ranking"?, "analysis"?}.
 * name (e.g. the file name) prefixes every error message. 0, or -1 with *pb. */
int ri_inventory_parse(const char *body, size_t len, const char *name, ri_inventory **out,
                       ri_api_problem *pb);
/* The same from a parsed object (borrowed). */
int ri_inventory_parse_json(json_t *root, const char *name, ri_inventory **out,
                            ri_api_problem *pb);

/* One input file in memory: its name (for messages) and its bytes. CSV or GeoJSON (a
 * FeatureCollection), told apart by the first non-blank byte ('{' is GeoJSON). */
typedef struct ri_inventory_file {
    const char *name;
    const char *data;
    size_t len;
} ri_inventory_file;

/* joints and sections are required; traffic may be {NULL, NULL, 0} when the sections are a
 * GeoJSON file whose features carry a "traffic" property. options (borrowed, may be NULL):
 * the JSON inventory's "trains"?, "periods", "ranking" and "analysis" members. */
int ri_inventory_parse_files(const ri_inventory_file *joints, const ri_inventory_file *sections,
                             const ri_inventory_file *traffic, json_t *options,
                             ri_inventory **out, ri_api_problem *pb);

void ri_inventory_free(ri_inventory **p);

size_t ri_inventory_joint_count(const ri_inventory *inv);
size_t ri_inventory_case_count(const ri_inventory *inv); /* joints x their section's trains */
size_t ri_inventory_section_count(const ri_inventory *inv);
/* 1 if a section has a geometry (the GeoJSON LW_RAILWAY table exists), else 0. */
int ri_inventory_has_geometry(const ri_inventory *inv);

/* ---- ranking */

typedef enum ri_rank_metric {
    RI_RANK_PEAK_FORCE_RATIO = 0, /* max over train types of peak force / static load */
    RI_RANK_EXCESS_DBA,           /* max over train types of L_WA(joint) - L_WA(rolling) */
    RI_RANK_LDEN_DBA,             /* the joint's L_den-weighted line emission, dB(A)/m */
    RI_RANK_METRIC_COUNT
} ri_rank_metric;

/* "peak_force_ratio", "excess_over_rolling_dba", "lden_contribution_dba_per_m" */
extern const char *const ri_rank_metric_names[RI_RANK_METRIC_COUNT];

typedef struct ri_inventory_ranking {
    ri_rank_metric metric;
    size_t top_n;                           /* joints flagged "top" (0: none) */
    double threshold[RI_RANK_METRIC_COUNT]; /* flag when the metric >= it; NaN: no flag */
} ri_inventory_ranking;

/* The ranking the inventory asked for ("ranking" member), or the default (peak force
 * ratio, top 10, no thresholds). */
ri_inventory_ranking ri_inventory_get_ranking(const ri_inventory *inv);
void ri_inventory_set_ranking(ri_inventory *inv, const ri_inventory_ranking *r);

/* ---- computation */

typedef struct ri_inventory_progress {
    size_t cases_done, cases_total;
    size_t cache_hits;     /* cases answered from the cache (or from a case being computed) */
    size_t cases_computed; /* distinct cases simulated */
} ri_inventory_progress;

typedef void (*ri_inventory_progress_fn)(void *ctx, const ri_inventory_progress *p);

typedef struct ri_inventory_run_opts {
    unsigned threads;      /* workers (0: the number of online processors) */
    size_t cache_capacity; /* distinct cases kept (0: 65536) */
    const char *tmp_dir;   /* for the record file (NULL: $TMPDIR or /tmp) */
    ri_api_stop_fn stop;   /* polled between, during and after the cases; may be NULL */
    void *stop_ctx;
    ri_inventory_progress_fn progress; /* about 5 times a second and at the end; may be NULL */
    void *progress_ctx;
} ri_inventory_run_opts;

void ri_inventory_run_opts_default(ri_inventory_run_opts *o);

typedef struct ri_inventory_result ri_inventory_result;

/* Computes every case. 0, or -1 with *pb (503 when stopped). */
int ri_inventory_run(const ri_inventory *inv, const ri_inventory_run_opts *o,
                     ri_inventory_result **out, ri_api_problem *pb);
void ri_inventory_result_free(ri_inventory_result **p);

/* ---- outputs (streamed) */

typedef enum ri_inventory_table {
    RI_INV_JOINTS = 0, /* ranked: one row per joint x train type (CSV), a feature per joint */
    RI_INV_SECTIONS,   /* per section x period x variant, 1/3-octave L_W',eq,line */
    RI_INV_LW_RAILWAY  /* NoiseModelling LW_RAILWAY: per section, DIR_ID 1 */
} ri_inventory_table;

typedef enum ri_inventory_format {
    RI_INV_CSV = 0,
    RI_INV_GEOJSON, /* FeatureCollection */
    RI_INV_JSON     /* array of row objects */
} ri_inventory_format;

/* Writes rows [offset, offset + limit) of table t (limit 0: all) to f. 0, or -1 (*pb). */
int ri_inventory_write(const ri_inventory_result *r, ri_inventory_table t,
                       ri_inventory_format fmt, size_t offset, size_t limit, FILE *f,
                       ri_api_problem *pb);
/* Rows of table t (joints: joints, not joint x train rows). */
size_t ri_inventory_row_count(const ri_inventory_result *r, ri_inventory_table t);

/* Joint joint_id: its object of the JSON joints table (columns and "trains": [...]) plus
 * "cases": [{"train": {"id", "vehicles", "axles_per_vehicle"}, "request": {...}}], one per
 * traffic entry of its section, in order: "request" is the exact predict request of the
 * case (joint, vehicle at the entry's speed, the section's track, radiation, analysis), so
 * POST /v1/predict with it gives the joint's numbers. *out is a new reference. 0, or -1
 * with *pb (404: no such joint). */
int ri_inventory_joint_cases(const ri_inventory_result *r, const char *joint_id, json_t **out,
                             ri_api_problem *pb);

/* {"joints", "sections", "cases", "cache": {"hits", "computed", "hit_rate"}, "periods",
 * "ranking", "top": [...], "sections_dba": [...], "elapsed_s"}. New reference. */
json_t *ri_inventory_summary(const ri_inventory_result *r);

/* joints.csv, sections.csv, lw_railway.csv, joints.geojson, summary.json and, when a
 * section has a geometry, lw_railway.geojson into dir (created if missing): each written to
 * a temporary file in dir, all renamed into place only when every one is complete. */
int ri_inventory_write_dir(const ri_inventory_result *r, const char *dir, ri_api_problem *pb);

/* ---- distributed runs: a job engine spreading one inventory's cases over processes
 * (railimpactd's Redis engine). Each process computes ranges of cases into records with
 * ri_inventory_cases_run, the records travel as bytes, and one process assembles the
 * result from all of them, in case order, with ri_inventory_result_from_records: the same
 * tables as ri_inventory_run (a case's values do not depend on where or whether it came
 * from a cache). A record is ri_inventory_record_size() bytes in the machine's own layout:
 * every process of a run must be the same build on the same architecture. */

typedef struct ri_inventory_cases ri_inventory_cases; /* one thread's cache of case values */

/* For inv (borrowed; it must outlive the object); cache_capacity 0: 65536 distinct cases. */
ri_inventory_cases *ri_inventory_cases_new(const ri_inventory *inv, size_t cache_capacity);
void ri_inventory_cases_free(ri_inventory_cases **p);
size_t ri_inventory_record_size(void);
/* Computes cases [c0, c0 + n) into recs (n records), from the object's cache where it can;
 * *hits and *computed count this call's cases answered from the cache and simulated. Not
 * for two threads at once on one object. 0, or -1 with *pb (503 when stopped). */
int ri_inventory_cases_run(ri_inventory_cases *w, size_t c0, size_t n, ri_api_worker *wk,
                           ri_api_stop_fn stop, void *stop_ctx, void *recs, size_t *hits,
                           size_t *computed, ri_api_problem *pb);
/* Gives the next records in case order: *recs (valid until the next call) and their count
 * *n, 0 at the end. Returns 0, or -1 when they cannot be had. */
typedef int (*ri_inventory_records_fn)(void *ctx, const void **recs, size_t *n);
/* The result of inv from all of its case records (exactly ri_inventory_case_count of them),
 * its record file in tmp_dir (NULL: $TMPDIR or /tmp); hits, computed and elapsed_s are what
 * its summary reports. 0, or -1 with *pb. */
int ri_inventory_result_from_records(const ri_inventory *inv, const char *tmp_dir,
                                     ri_inventory_records_fn next, void *ctx, size_t hits,
                                     size_t computed, double elapsed_s,
                                     ri_inventory_result **out, ri_api_problem *pb);
/* The validated inventory as its JSON form (CSV and GeoJSON inputs converted): the text
 * ri_inventory_parse reads back as the same network. malloc'd, *len bytes; NULL when out
 * of memory. */
char *ri_inventory_dump(const ri_inventory *inv, size_t *len);
/* The name its parse was given (the main file's: its summary's "inventory"). */
const char *ri_inventory_name(const ri_inventory *inv);

#ifdef __cplusplus
}
#endif
#endif
