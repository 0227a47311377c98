/* cnossos_tables.h — the CNOSSOS-EU Appendix G tables generated into cnossos_tables.c by
 * scripts/gen_cnossos_tables.py (columns in the order of the enums of radiation.h).
 * Private to core: use the accessors of railimpact/radiation.h. */
#ifndef RAILIMPACT_CNOSSOS_TABLES_H
#define RAILIMPACT_CNOSSOS_TABLES_H

#include "railimpact/radiation.h"

#define RI_CN_NF RI_BANDS_N     /* 24 frequency bands 50 Hz ... 10 kHz */
#define RI_CN_NL RI_WAVEBANDS_N /* 35 wavelength bands 2000 ... 0.8 mm */

/* Nominal labels of the tables' grids, Hz and mm (for the generator's checks and tests). */
extern const double ri_cn_f_nominal[RI_CN_NF];
extern const double ri_cn_lambda_nominal_mm[RI_CN_NL];

extern const double ri_cn_G3a[RI_CNOSSOS_TRACK_COUNT][RI_CN_NF];
extern const char *const ri_cn_G3a_names[RI_CNOSSOS_TRACK_COUNT];
extern const double ri_cn_G3b[RI_CNOSSOS_WHEEL_DIAM_COUNT][RI_CN_NF];
extern const char *const ri_cn_G3b_names[RI_CNOSSOS_WHEEL_DIAM_COUNT];
extern const double ri_cn_G1a[RI_CNOSSOS_WHEEL_ROUGH_COUNT][RI_CN_NL];
extern const char *const ri_cn_G1a_names[RI_CNOSSOS_WHEEL_ROUGH_COUNT];
extern const double ri_cn_G1b[RI_CNOSSOS_RAIL_ROUGH_COUNT][RI_CN_NL];
extern const char *const ri_cn_G1b_names[RI_CNOSSOS_RAIL_ROUGH_COUNT];
extern const double ri_cn_G2[RI_CNOSSOS_CONTACT_COUNT][RI_CN_NL];
extern const char *const ri_cn_G2_names[RI_CNOSSOS_CONTACT_COUNT];
extern const double ri_cn_G4[RI_CN_NL];

#endif
