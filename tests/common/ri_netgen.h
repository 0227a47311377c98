/* ri_netgen.h — a seeded generator of synthetic jointed-track networks (issue 8), header
 * only, for the inventory benchmark and tests. Writes joints.csv, sections.csv and
 * traffic.csv in the documented inventory columns (docs/inventory.md).
 *
 * The spreads are assumptions meant to look like a measured jointed network, stated here
 * so that a figure obtained with them can be judged:
 *   sections   length uniform 1-4 km (1 m), line speed one of 80, 100, 120, 140, 160 km/h;
 *   joints     one per 25 m rail length (chainage 12.5 + 25 k m); 80 % dipped, 20 % flat;
 *              gap N(8, 2) mm in [3, 16]; height difference N(0, 0.6) mm in [-2.5, 2.5];
 *              dip depth lognormal, median 3 mm, sigma_ln 0.45, in [0.5, 12] mm; dip length
 *              0.4, 0.5 or 0.6 m; every length in mm rounded to 0.1 mm as measured;
 *   traffic    up to 3 train types per section: "ic" (8 vehicles x 4 axles, 75 kN, 600 kg
 *              unsprung) 4 / 2 / 0.5 trains per hour day / evening / night, "reg" (3 x 4,
 *              60 kN, 500 kg) 6 / 3 / 1, "freight" (20 x 4, 110 kN, 900 kg, at most
 *              100 km/h) 1 / 1 / 2.
 * With opts.catalogue = K the joints are drawn uniformly from K joints generated first with
 * the same spreads ("catalogue-like" networks, where the case cache pays most).
 * The stream of numbers depends on the seed only (splitmix64, Box-Muller). */
#ifndef RI_NETGEN_H
#define RI_NETGEN_H

#include <math.h>
#include <stdint.h>
#include <stdio.h>

typedef struct ri_netgen {
    uint64_t state;
    int has_spare;
    double spare;
} ri_netgen;

static inline uint64_t ri_netgen_next(ri_netgen *g)
{
    uint64_t z = (g->state += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Uniform in (0, 1). */
static inline double ri_netgen_uniform(ri_netgen *g)
{
    return ((double)(ri_netgen_next(g) >> 11) + 0.5) / 9007199254740992.0;
}

static inline double ri_netgen_normal(ri_netgen *g)
{
    if (g->has_spare) {
        g->has_spare = 0;
        return g->spare;
    }
    const double u = ri_netgen_uniform(g), v = ri_netgen_uniform(g);
    const double r = sqrt(-2.0 * log(u)), a = 6.283185307179586 * v;
    g->spare = r * sin(a);
    g->has_spare = 1;
    return r * cos(a);
}

/* x clipped to [lo, hi] and rounded to 0.1 (mm). */
static inline double ri_netgen_mm(double x, double lo, double hi)
{
    x = x < lo ? lo : x > hi ? hi : x;
    return round(x * 10.0) / 10.0;
}

typedef struct ri_netgen_opts {
    uint64_t seed;
    size_t n_joints;
    int n_trains;     /* 1 to 3 train types per section */
    size_t catalogue; /* 0: measured spreads; K > 0: every joint one of K catalogue joints */
} ri_netgen_opts;

/* One joint's CSV columns type..dip_length_m with the spreads above. */
static inline void ri_netgen_joint(ri_netgen *g, char *out, size_t n)
{
    const double gap = ri_netgen_mm(8.0 + 2.0 * ri_netgen_normal(g), 3.0, 16.0);
    const double h = ri_netgen_mm(0.6 * ri_netgen_normal(g), -2.5, 2.5);
    if (ri_netgen_uniform(g) < 0.8) {
        const double d = ri_netgen_mm(3.0 * exp(0.45 * ri_netgen_normal(g)), 0.5, 12.0);
        const double L = 0.4 + 0.1 * (double)(ri_netgen_next(g) % 3);
        snprintf(out, n, "dipped,%.1f,%.1f,%.1f,%.1f", gap, h, d, L);
    } else {
        snprintf(out, n, "flat,%.1f,%.1f,,", gap, h);
    }
}

typedef struct ri_netgen_stats {
    size_t joints, sections, traffic_rows;
} ri_netgen_stats;

/* Writes the three files into dir (which must exist). 0, or -1 if a file cannot be
 * written. */
static inline int ri_netgen_write(const char *dir, const ri_netgen_opts *o, ri_netgen_stats *st)
{
    static const double speeds[] = {80, 100, 120, 140, 160};
    static const char *const trains[] = {"ic", "reg", "freight"};
    static const char *const defs[] = {"8,4,75,600,0.46", "3,4,60,500,0.46",
                                       "20,4,110,900,0.46"};
    static const double per_h[3][3] = {{4, 2, 0.5}, {6, 3, 1}, {1, 1, 2}};
    char path[3][1024];
    snprintf(path[0], sizeof path[0], "%s/joints.csv", dir);
    snprintf(path[1], sizeof path[1], "%s/sections.csv", dir);
    snprintf(path[2], sizeof path[2], "%s/traffic.csv", dir);
    FILE *fj = fopen(path[0], "w"), *fs = fopen(path[1], "w"), *ft = fopen(path[2], "w");
    ri_netgen g = {o->seed, 0, 0.0};
    int rc = fj && fs && ft ? 0 : -1;
    st->joints = st->sections = st->traffic_rows = 0;
    if (rc == 0) {
        fputs("id,section,chainage_m,type,gap_mm,height_difference_mm,dip_depth_mm,"
              "dip_length_m\n",
              fj);
        fputs("id,length_m,speed_kmh\n", fs);
        fputs("section,train,day,evening,night,speed_kmh,vehicles,axles_per_vehicle,"
              "static_load_kn,unsprung_mass_kg,wheel_radius_m\n",
              ft);
    }
    while (rc == 0 && st->joints < o->n_joints) {
        const size_t s = st->sections++;
        const double len = round(1000.0 + 3000.0 * ri_netgen_uniform(&g));
        const double v = speeds[ri_netgen_next(&g) % 5];
        fprintf(fs, "S%zu,%.0f,%.0f\n", s, len, v);
        for (int t = 0; t < o->n_trains && t < 3; t++) {
            const double vt = t == 2 && v > 100.0 ? 100.0 : v;
            fprintf(ft, "S%zu,%s,%g,%g,%g,%.0f,%s\n", s, trains[t], per_h[t][0], per_h[t][1],
                    per_h[t][2], vt, st->traffic_rows < (size_t)o->n_trains ? defs[t] : ",,,,");
            st->traffic_rows++;
        }
        for (double ch = 12.5; ch < len && st->joints < o->n_joints; ch += 25.0) {
            char joint[96];
            if (o->catalogue) { /* the k-th catalogue joint: its own generator, seeded by k */
                ri_netgen cg = {o->seed * 1000003ULL + ri_netgen_next(&g) % o->catalogue, 0,
                                0.0};
                ri_netgen_joint(&cg, joint, sizeof joint);
            } else {
                ri_netgen_joint(&g, joint, sizeof joint);
            }
            fprintf(fj, "J%zu,S%zu,%.1f,%s\n", st->joints, s, ch, joint);
            st->joints++;
        }
    }
    if (fj && fclose(fj) != 0) {
        rc = -1;
    }
    if (fs && fclose(fs) != 0) {
        rc = -1;
    }
    if (ft && fclose(ft) != 0) {
        rc = -1;
    }
    return rc;
}

#endif
