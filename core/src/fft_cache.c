/* fft_cache.c — the FFTW plan cache and locked allocation of fft_cache.h.
 *
 * Global state (documented exception to the no-mutable-globals rule): one static mutex
 * and a fixed table of (kind, n, plan). Plans are never destroyed while the process runs,
 * so a plan handed out can be executed by any thread without holding the lock. The table
 * holds RI_FFT_CACHE_MAX plans; sizes come from ri_fft_good_size, so a run uses a handful. */
#include "fft_cache.h"

#include <pthread.h>
#include <stdint.h>

#define RI_FFT_CACHE_MAX 128

typedef struct plan_entry {
    ri_fft_kind kind;
    size_t n;
    fftw_plan plan;
} plan_entry;

static pthread_mutex_t fft_lock = PTHREAD_MUTEX_INITIALIZER;
static plan_entry cache[RI_FFT_CACHE_MAX];
static size_t n_cached;

/* Called with the lock held. Template arrays are only needed for planning. */
static fftw_plan make_plan(ri_fft_kind kind, size_t n)
{
    double *r = fftw_malloc(sizeof(double) * n);
    fftw_complex *c = fftw_malloc(sizeof(fftw_complex) * (n / 2 + 1));
    fftw_plan p = NULL;
    if (r != NULL && c != NULL) {
        if (kind == RI_FFT_R2C) {
            p = fftw_plan_dft_r2c_1d((int)n, r, c, FFTW_ESTIMATE);
        } else {
            p = fftw_plan_dft_c2r_1d((int)n, c, r, FFTW_ESTIMATE);
        }
    }
    fftw_free(r);
    fftw_free(c);
    return p;
}

fftw_plan ri_fft_plan(ri_fft_kind kind, size_t n)
{
    if (n < 2 || n > (size_t)INT32_MAX) {
        return NULL;
    }
    fftw_plan p = NULL;
    pthread_mutex_lock(&fft_lock);
    for (size_t k = 0; k < n_cached && p == NULL; k++) {
        if (cache[k].kind == kind && cache[k].n == n) {
            p = cache[k].plan;
        }
    }
    if (p == NULL && n_cached < RI_FFT_CACHE_MAX) {
        p = make_plan(kind, n);
        if (p != NULL) {
            cache[n_cached++] = (plan_entry){kind, n, p};
        }
    }
    pthread_mutex_unlock(&fft_lock);
    return p;
}

void *ri_fft_malloc(size_t bytes)
{
    pthread_mutex_lock(&fft_lock);
    void *p = fftw_malloc(bytes);
    pthread_mutex_unlock(&fft_lock);
    return p;
}

void ri_fft_free(void *p)
{
    if (p == NULL) {
        return;
    }
    pthread_mutex_lock(&fft_lock);
    fftw_free(p);
    pthread_mutex_unlock(&fft_lock);
}

size_t ri_fft_good_size(size_t n)
{
    const size_t limit = (size_t)1 << 30;
    for (size_t p2 = 1; p2 <= limit; p2 *= 2) {
        if (p2 >= n) {
            return p2;
        }
        if (5 * (p2 / 4) >= n && p2 >= 4) {
            return 5 * (p2 / 4);
        }
        if (3 * (p2 / 2) >= n && p2 >= 2) {
            return 3 * (p2 / 2);
        }
    }
    return 0;
}
