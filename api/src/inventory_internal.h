/* inventory_internal.h — private to the inventory modules: the validated network (parse),
 * the input conversion (CSV / GeoJSON -> the JSON form), the case cache, the run and the
 * writers.
 *
 * Every element of the network remembers where it came from (ri_inv_origin) so that a
 * message names the file, row (or feature) and column (or property) of the bad value. */
#ifndef RI_INVENTORY_INTERNAL_H
#define RI_INVENTORY_INTERNAL_H

#include <jansson.h>
#include <stddef.h>

#include "api_internal.h"
#include "railimpact_api/inventory.h"

#define RI_INV_PERIODS 3 /* day, evening, night */
#define RI_INV_VARIANTS 3
#define RI_INV_NO_SOURCE_DB (-99.0) /* LW_RAILWAY value of a band without energy */
#define RI_INV_MAX_JOINTS 2000000
#define RI_INV_MAX_ID 128

extern const char *const ri_inv_period_names[RI_INV_PERIODS];
/* "computed_joints", "cnossos_no_joints", "cnossos_g4" */
extern const char *const ri_inv_variant_names[RI_INV_VARIANTS];

typedef enum ri_inv_src { RI_INV_SRC_JSON = 0, RI_INV_SRC_CSV, RI_INV_SRC_GEOJSON } ri_inv_src;

/* Where an element came from: a JSON pointer in a JSON file, or a row (features: the
 * 1-based feature number) of a CSV / GeoJSON file with its header (column names). */
typedef struct ri_inv_origin {
    ri_inv_src src;
    const char *file;          /* borrowed from the inventory's names */
    size_t row;                /* CSV: 1-based line number of the row (header = 1) */
    const char *const *header; /* CSV column names (borrowed), NULL otherwise */
    size_t n_header;
} ri_inv_origin;

typedef struct ri_inv_train {
    const char *id;          /* key in "trains" (borrowed from root) */
    json_t *vehicle;         /* predict "vehicle" without wheel_roughness (owned) */
    const char *wheel_rough; /* NULL: predict's default */
    double vehicles, axles;  /* per train, per vehicle */
    ri_inv_origin org;
    char ptr[96]; /* "/trains/<id>" */
} ri_inv_train;

/* One section x traffic entry: the resolved vehicle, speed and track of its cases. */
typedef struct ri_inv_traffic {
    size_t train;
    double per_h[RI_INV_PERIODS]; /* trains per hour */
    double speed_kmh;
    int speed_given; /* 1: the entry's own speed_kmh */
    size_t ucls;     /* index into ri_inventory.ucls */
    ri_inv_origin org;
    char ptr[96];
} ri_inv_traffic;

typedef struct ri_inv_section {
    const char *id;
    double length_m, speed_kmh;
    json_t *track;                       /* predict "track" (owned) or NULL */
    const char *track_type, *rail_rough; /* NULL: predict's defaults */
    json_t *geometry;                    /* GeoJSON LineString (owned) or NULL */
    ri_inv_traffic *traffic;
    size_t n_traffic;
    size_t n_joints;
    ri_inv_origin org;
    char ptr[64];
} ri_inv_section;

typedef struct ri_inv_joint {
    const char *id;
    size_t section;
    double chainage_m;
    int has_xy;
    double xy[2];
    json_t *joint; /* predict "joint" (borrowed from root) */
    char *key;     /* canonical text of the joint (owned) */
    size_t case0;  /* its first case */
    ri_inv_origin org;
} ri_inv_joint;

/* A distinct (vehicle, speed, track, radiation, analysis): the predict request without its
 * joint, parsed once with a null joint for validation and its radiation model. */
typedef struct ri_inv_class {
    json_t *tmpl;   /* owned */
    char *key;      /* canonical text of tmpl (owned) */
    ri_request *rq; /* owned */
    double speed_kmh;
} ri_inv_class;

struct ri_inventory {
    json_t *root; /* the JSON form (owned) */
    char **names; /* file names (owned) */
    size_t n_names;
    char ***headers; /* CSV headers (owned), per file */
    size_t *n_headers;
    ri_inv_train *trains;
    size_t n_trains;
    ri_inv_section *sections;
    size_t n_sections;
    ri_inv_joint *joints;
    size_t n_joints;
    ri_inv_class *ucls;
    size_t n_ucls;
    size_t n_cases;
    double period_h[RI_INV_PERIODS]; /* hours of day, evening, night */
    double period_start_h[RI_INV_PERIODS];
    json_t *analysis; /* borrowed from root, or NULL */
    json_t *solver;   /* borrowed from root, or NULL: predict's "solver" of every case */
    ri_inventory_ranking ranking;
    const char *name; /* main file name (borrowed from names) */
};

/* ---- inventory_parse.c */

/* Validates root (the JSON form, stolen) whose elements came from the origins given by
 * org_of (NULL: all from the JSON file `name`). */
typedef struct ri_inv_origins {
    ri_inv_origin *trains, *sections, *traffic, *joints; /* in JSON order; traffic flat */
} ri_inv_origins;
int ri_inv_build(json_t *root, char **names, size_t n_names, char ***headers, size_t *n_headers,
                 const ri_inv_origins *orgs, ri_inventory **out, ri_api_problem *pb);

/* Fills *pb (422) with "<where>: <msg>" for the member `field` (a key, "" for the element)
 * of the element at JSON pointer ptr that came from org. Returns -1. */
int ri_inv_fail(ri_api_problem *pb, const ri_inv_origin *org, const char *ptr,
                const char *field, const char *fmt, ...) __attribute__((format(printf, 5, 6)));

/* The canonical text of v (keys sorted, integers as reals): equal for equal values. */
char *ri_inv_canonical(const json_t *v);

/* ---- inventory_csv.c: CSV / GeoJSON files -> the JSON form */

int ri_inv_from_files(const ri_inventory_file *joints, const ri_inventory_file *sections,
                      const ri_inventory_file *traffic, json_t *options, ri_inventory **out,
                      ri_api_problem *pb);

/* ---- inventory_cache.c: distinct case results, bounded, shared by the workers */

typedef struct ri_inv_caseval {
    double peak_force_kn, peak_force_ratio, contact_loss_s;
    double lwa_wheel_dba;        /* window-averaged sound power of one wheel, dB(A) re 1 pW */
    double window_s;             /* T of the analysis window */
    double rolling_dba;          /* CNOSSOS rolling noise of one wheel, dB(A) (NaN: null) */
    double L_req_db[RI_BANDS_N]; /* equivalent roughness, dB re 1 um (NaN outside the bands) */
    int not_settled;
} ri_inv_caseval;

typedef struct ri_inv_cache ri_inv_cache;
ri_inv_cache *ri_inv_cache_new(size_t capacity);
void ri_inv_cache_free(ri_inv_cache **p);
/* 1: found (*v filled; waits while another worker computes the same key); 0: not found,
 * the caller computes it and must then call ri_inv_cache_put or ri_inv_cache_abandon. */
int ri_inv_cache_get(ri_inv_cache *c, const char *key, ri_inv_caseval *v);
void ri_inv_cache_put(ri_inv_cache *c, const char *key, const ri_inv_caseval *v);
void ri_inv_cache_abandon(ri_inv_cache *c, const char *key);
void ri_inv_cache_stats(ri_inv_cache *c, size_t *hits, size_t *misses);

/* ---- inventory_run.c / inventory_out.c */

typedef struct ri_inv_record {
    size_t joint, traffic;
    ri_inv_caseval v;
} ri_inv_record;

/* Per distinct class: the CNOSSOS transfer of one vehicle (dB re 1 pW for 0 dB roughness)
 * over the bands covered at its speed, and its rolling / G-4 roughness results. */
typedef struct ri_inv_class_em {
    ri_band_range bands;
    double transfer_wheel_db[RI_BANDS_N]; /* L_total - L_R of the continuous track */
} ri_inv_class_em;

struct ri_inventory_result {
    const ri_inventory *inv; /* borrowed */
    int fd;                  /* the case records, in case order (owned, unlinked file) */
    double *metric;          /* [joint * RI_RANK_METRIC_COUNT] */
    size_t *order;           /* joints in rank order */
    size_t *rank;            /* rank of joint k (1-based) */
    ri_inv_class_em *em;     /* [ucls] */
    /* [section][variant][period][band], dB re 1 pW per metre (-inf: none) */
    double (*lw)[RI_INV_VARIANTS][RI_INV_PERIODS][RI_BANDS_N];
    double (*lwa)[RI_INV_VARIANTS][RI_INV_PERIODS]; /* A-weighted, dB(A) per metre */
    size_t *traffic0; /* [section]: index of its first traffic entry in the flat order */
    double a_weight_db[RI_BANDS_N]; /* ri_band_a_weight, computed once */
    size_t hits, computed;
    unsigned threads;
    double elapsed_s;
    /* while ri_inventory_run builds it: its stop callback, also polled in the pass after
     * the cases (every STOP_EVERY joints, every section); NULL: never stopped */
    ri_api_stop_fn stop;
    void *stop_ctx;
};

/* The impact roughness of one case spread along its section (L_req + 10 lg(T V / length)),
 * and the line-emission offset of a traffic entry in period p: 10 lg(2 N_a) +
 * 10 lg(Q / (1000 v)) with Q = vehicles per hour (-inf when no train runs). */
double ri_inv_spread_db(const ri_inventory *inv, const ri_inv_record *rec, size_t band);
double ri_inv_line_offset_db(const ri_inventory *inv, const ri_inv_section *s,
                             const ri_inv_traffic *t, size_t p);
/* A-weighted energy (relative to 1 pW/m, linear) of the case's impact in period p. */
double ri_inv_case_energy_a(const ri_inventory_result *r, const ri_inv_record *rec, size_t p);

int ri_inv_read_record(const ri_inventory_result *r, size_t c, ri_inv_record *rec);

/* x as printf's "%.10g" writes it (the CSV tables' reals), without printf for finite x;
 * returns the length. */
size_t ri_inv_format_g10(double x, char out[32]);

/* The predict request of the case (joint j, traffic entry t of its section): the class
 * template with the joint. A shallow copy (its members are shared with the inventory: do
 * not modify them); new reference, NULL when out of memory. */
json_t *ri_inv_case_request(const ri_inventory *inv, const ri_inv_joint *j, size_t t);

#endif
