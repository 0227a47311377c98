/* cnossos.c — accessors of the CNOSSOS-EU Appendix G tables (cnossos_tables.c) and the
 * choice of their columns from the physical parameters.
 *
 * Design: one descriptor per table (data pointer, column count, band count, names) so that
 * every accessor is a single generic lookup; the selectors are pure functions of their
 * arguments (docs/radiation.md §1 gives the rules and their sources). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cnossos_tables.h"
#include "railimpact/radiation.h"

struct table_desc {
    const char *name;
    const double *data; /* ncol x nband, row-major */
    const char *const *cols;
    int ncol;
    size_t nband;
};

static const char *const g4_names[1] = {"single_switch_joint_crossing_per_100m"};

static const struct table_desc tables[RI_CNOSSOS_TABLE_COUNT] = {
    [RI_CNOSSOS_G1A] = {"G-1a", &ri_cn_G1a[0][0], ri_cn_G1a_names, RI_CNOSSOS_WHEEL_ROUGH_COUNT,
                        RI_CN_NL},
    [RI_CNOSSOS_G1B] = {"G-1b", &ri_cn_G1b[0][0], ri_cn_G1b_names, RI_CNOSSOS_RAIL_ROUGH_COUNT,
                        RI_CN_NL},
    [RI_CNOSSOS_G2] = {"G-2", &ri_cn_G2[0][0], ri_cn_G2_names, RI_CNOSSOS_CONTACT_COUNT,
                       RI_CN_NL},
    [RI_CNOSSOS_G3A] = {"G-3a", &ri_cn_G3a[0][0], ri_cn_G3a_names, RI_CNOSSOS_TRACK_COUNT,
                        RI_CN_NF},
    [RI_CNOSSOS_G3B] = {"G-3b", &ri_cn_G3b[0][0], ri_cn_G3b_names, RI_CNOSSOS_WHEEL_DIAM_COUNT,
                        RI_CN_NF},
    [RI_CNOSSOS_G4] = {"G-4", ri_cn_G4, g4_names, 1, RI_CN_NL},
};

static const struct table_desc *table(ri_cnossos_table t)
{
    return ((int)t >= 0 && (int)t < RI_CNOSSOS_TABLE_COUNT) ? &tables[t] : NULL;
}

const char *ri_cnossos_table_name(ri_cnossos_table t)
{
    const struct table_desc *d = table(t);
    return d ? d->name : NULL;
}

int ri_cnossos_column_count(ri_cnossos_table t)
{
    const struct table_desc *d = table(t);
    return d ? d->ncol : 0;
}

const char *ri_cnossos_column_name(ri_cnossos_table t, int col)
{
    const struct table_desc *d = table(t);
    return (d && col >= 0 && col < d->ncol) ? d->cols[col] : NULL;
}

const double *ri_cnossos_column(ri_cnossos_table t, int col, size_t *n)
{
    const struct table_desc *d = table(t);
    if (!d || col < 0 || col >= d->ncol) {
        return NULL;
    }
    if (n) {
        *n = d->nband;
    }
    return d->data + (size_t)col * d->nband;
}

int ri_cnossos_column_find(ri_cnossos_table t, const char *name, int *col, ri_error *err)
{
    const struct table_desc *d = table(t);
    if (!name || !col) {
        return ri_error_set(err, RI_ERR_NULL, "column name or output is NULL");
    }
    if (!d) {
        return ri_error_set(err, RI_ERR_INPUT, "CNOSSOS table %d is unknown", (int)t);
    }
    for (int k = 0; k < d->ncol; k++) {
        if (strcmp(d->cols[k], name) == 0) {
            *col = k;
            return RI_OK;
        }
    }
    char list[RI_ERROR_MSG_LEN / 2] = "";
    size_t used = 0;
    for (int k = 0; k < d->ncol; k++) {
        const int w =
            snprintf(list + used, sizeof list - used, "%s%s", k ? ", " : "", d->cols[k]);
        if (w < 0 || (size_t)w >= sizeof list - used) {
            break;
        }
        used += (size_t)w;
    }
    return ri_error_set(err, RI_ERR_INPUT, "table %s has no column \"%s\" (%s)", d->name, name,
                        list);
}

/* ---------------------------------------------------------------- selection */

double ri_cnossos_pad_stiffness(const ri_track_params *p, double d)
{
    if (!p || !isfinite(d) || !(d > 0.0) || !isfinite(p->k_p) || !(p->k_p > 0.0)) {
        return NAN;
    }
    return p->k_p * d;
}

/* Pad classes of the 2021/1226 track descriptor (digit 3, dynamic stiffness):
 * soft 150–250, medium 250–800, hard 800–1000 MN/m; values outside go to the end classes. */
ri_cnossos_pad_class ri_cnossos_pad_class_of(double pad_stiffness_N_per_m)
{
    if (pad_stiffness_N_per_m < 250e6) {
        return RI_CNOSSOS_PAD_SOFT;
    }
    return pad_stiffness_N_per_m <= 800e6 ? RI_CNOSSOS_PAD_MEDIUM : RI_CNOSSOS_PAD_HARD;
}

ri_cnossos_track ri_cnossos_track_select(ri_cnossos_sleeper s, double pad_stiffness)
{
    const int pc = (int)ri_cnossos_pad_class_of(pad_stiffness);
    switch (s) {
    case RI_CNOSSOS_SLEEPER_BI_BLOCK:
        return (ri_cnossos_track)(RI_CNOSSOS_TRACK_BI_SOFT + pc);
    case RI_CNOSSOS_SLEEPER_WOODEN:
        return RI_CNOSSOS_TRACK_WOODEN;
    case RI_CNOSSOS_SLEEPER_DIRECT_FASTENING:
        return RI_CNOSSOS_TRACK_DIRECT;
    case RI_CNOSSOS_SLEEPER_MONO_BLOCK:
    default:
        return (ri_cnossos_track)(RI_CNOSSOS_TRACK_MONO_SOFT + pc);
    }
}

static const double wheel_diam_m[RI_CNOSSOS_WHEEL_DIAM_COUNT] = {0.920, 0.840, 0.680, 1.200};

double ri_cnossos_wheel_diam_value(ri_cnossos_wheel_diam d)
{
    return ((int)d >= 0 && (int)d < RI_CNOSSOS_WHEEL_DIAM_COUNT) ? wheel_diam_m[d] : NAN;
}

ri_cnossos_wheel_diam ri_cnossos_wheel_diam_nearest(double D)
{
    int best = RI_CNOSSOS_WHEEL_D920;
    double dist = INFINITY;
    for (int k = 0; k < RI_CNOSSOS_WHEEL_DIAM_COUNT && D > 0.0; k++) {
        const double e = fabs(log(D / wheel_diam_m[k]));
        if (e < dist) {
            dist = e;
            best = k;
        }
    }
    return (ri_cnossos_wheel_diam)best;
}

static const double contact_Q[RI_CNOSSOS_CONTACT_COUNT] = {50e3, 50e3, 25e3, 50e3, 100e3};
static const double contact_D[RI_CNOSSOS_CONTACT_COUNT] = {0.360, 0.680, 0.920, 0.920, 0.920};

ri_cnossos_contact ri_cnossos_contact_nearest(double Q, double D)
{
    int best = RI_CNOSSOS_A3_50KN_920MM;
    double dist = INFINITY;
    for (int k = 0; k < RI_CNOSSOS_CONTACT_COUNT && Q > 0.0 && D > 0.0; k++) {
        const double a = log(Q / contact_Q[k]), b = log(D / contact_D[k]);
        const double e = a * a + b * b;
        if (e < dist) {
            dist = e;
            best = k;
        }
    }
    return (ri_cnossos_contact)best;
}
