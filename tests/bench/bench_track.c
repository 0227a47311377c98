/* bench_track — wall time of one rational fit (ri_rational_fit, eq. (5)) and of one
 * receptance, Table 1 track, 50–5000 Hz, in process CPU time. Prints figures; asserts
 * nothing. */
#include <stdio.h>
#include <time.h>

#include "railimpact/track.h"

/* CPU time of this process: the team's machine is shared, wall time is not stable. */
static double now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return 1e3 * (double)t.tv_sec + 1e-6 * (double)t.tv_nsec;
}

int main(void)
{
    ri_track_params p;
    ri_track_params_table1(&p);
    ri_rational h;
    ri_fit_report r;
    const int n_fit = 50;
    double t0 = now_ms();
    for (int i = 0; i < n_fit; i++) {
        if (ri_rational_fit(&p, 50.0, 5000.0, &h, &r, NULL) != RI_OK) {
            return 1;
        }
    }
    const double t_fit = (now_ms() - t0) / n_fit;
    t0 = now_ms();
    for (int i = 0; i < n_fit; i++) {
        if (ri_rational_fit(&p, 50.0, 5000.0, &h, NULL, NULL) != RI_OK) {
            return 1;
        }
    }
    const double t_fit_norep = (now_ms() - t0) / n_fit;
    const int n_rec = 100000;
    double complex a, sum = 0.0;
    t0 = now_ms();
    for (int i = 0; i < n_rec; i++) {
        ri_track_receptance(&p, RI_TRACK_JOINTED, 50.0 + 0.05 * i, &a, NULL);
        sum += a;
    }
    const double t_rec = (now_ms() - t0) / n_rec;
    printf("fit (with report): %.2f ms; fit (no report): %.2f ms; receptance: %.3f us "
           "(checksum %.3e); max err %.2f dB at %.0f Hz\n",
           t_fit, t_fit_norep, 1e3 * t_rec, cabs(sum), r.max_err_db, r.f_max_err);
    return 0;
}
