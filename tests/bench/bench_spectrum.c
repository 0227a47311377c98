/* bench_spectrum: CPU time of one force spectrum + eq. (9) equivalent roughness (one case),
 * for an impact-like record of 0.125 s at several sample rates, each without and with the
 * half-band decimation (opts.decimate, what the API uses since issue 10: "dec" rows),
 * side by side in one run. Prints, never asserts. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "railimpact/spectrum.h"

static const double pi = 3.14159265358979323846;

static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static double impact_like(double t)
{
    if (t < 0.0) {
        return 0.0;
    }
    double pulse = t <= 2e-3 ? 2e5 * sin(pi * t / 2e-3) : 0.0;
    return pulse - 4e4 * exp(-t / 0.012) * sin(2 * pi * 240 * t);
}

/* with_model: 0 force only, 1 eq. (9) with the receptances recomputed every case (a new
 * W each time), 2 eq. (9) with the workspace's cached receptances (same models).
 * keep_lines: 1 the per-line spectra F, R in the result (the library default), 0 the band
 * levels only (what the API asks for). */
static void bench(double fs, size_t min_lines, int with_model, int decimate, int keep_lines)
{
    const double W = 1e5;
    const size_t n = (size_t)(0.125 * fs);
    double *f = malloc(n * sizeof *f);
    for (size_t k = 0; k < n; k++) {
        f[k] = W + impact_like((double)k / fs - 0.01);
    }
    ri_wheel w;
    ri_wheel_table1(&w);
    ri_rational h;
    ri_rational_wu_thompson_2003(&h);
    ri_eq9_model m = {&w, &h, W};
    ri_force_record rec = {f, n, 1.0 / fs, 0.0, W};
    ri_spectrum_opts o;
    ri_spectrum_opts_default(&o);
    o.min_lines = min_lines;
    o.decimate = decimate;
    o.keep_lines = keep_lines;
    ri_spectrum *ws = NULL;
    ri_spectrum_result r;
    if (ri_spectrum_new(&ws, NULL) < 0 ||
        ri_spectrum_compute(ws, &rec, &o, with_model ? &m : NULL, &r, NULL) < 0) {
        fprintf(stderr, "bench_spectrum: compute failed\n");
        exit(1); /* NOLINT(concurrency-mt-unsafe): single-threaded benchmark */
    }
    const int reps = 200;
    double t0 = cpu_seconds();
    for (int k = 0; k < reps; k++) {
        if (with_model == 1) {
            m.W = W * (1.0 + 1e-9 * (k + 1));
        }
        ri_spectrum_compute(ws, &rec, &o, with_model ? &m : NULL, &r, NULL);
    }
    double per = (cpu_seconds() - t0) / reps;
    printf("fs %6.0f Hz  lines/50Hz-band %3zu  %-4s %-5s n_fft %7zu (low %5zu)  df %.3f Hz  "
           "%-17s %8.3f ms/case\n",
           fs, min_lines, decimate ? "dec" : "full", keep_lines ? "lines" : "bands", r.n_fft,
           r.n_fft_low, r.df,
           with_model == 0   ? "force only"
           : with_model == 1 ? "force+R_eq cold"
                             : "force+R_eq cached",
           1e3 * per);
    ri_spectrum_free(&ws);
    free(f);
}

int main(void)
{
    const double rates[] = {25000.0, 50000.0, 100000.0};
    for (size_t i = 0; i < 3; i++) {
        for (int m = 0; m < 3; m++) {
            for (int d = 0; d < 2; d++) {
                bench(rates[i], RI_SPECTRUM_MIN_LINES_DEFAULT, m, d, 1);
            }
            bench(rates[i], RI_SPECTRUM_MIN_LINES_DEFAULT, m, 1, 0); /* the API's */
        }
    }
    bench(50000.0, 8, 1, 0, 1);
    bench(50000.0, 32, 1, 0, 1);
    return 0;
}
