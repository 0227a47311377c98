/* fft_cache.h — private: FFTW plans made once per size and shared by all threads.
 *
 * FFTW's only thread-safe routines are the execute functions. Everything else used here
 * (planning, fftw_malloc, fftw_free) runs under one static pthread mutex inside
 * fft_cache.c: the one piece of global mutable state of librailimpact besides the plan
 * cache it guards. Plans are FFTW_ESTIMATE (planning does not touch the arrays) and are
 * kept for the process lifetime; callers execute them with the new-array functions
 * (fftw_execute_dft_r2c / _c2r) on their own arrays from ri_fft_malloc, which all have
 * the alignment FFTW's SIMD code expects. */
#ifndef RI_FFT_CACHE_H
#define RI_FFT_CACHE_H

#include <complex.h>
#include <stddef.h>

#include <fftw3.h>

typedef enum ri_fft_kind { RI_FFT_R2C = 0, RI_FFT_C2R = 1 } ri_fft_kind;

/* The cached plan of a real transform of length n (n real samples, n/2 + 1 complex
 * lines), created on first use. Borrowed: never destroy it. NULL if FFTW cannot plan or
 * the cache is full. */
fftw_plan ri_fft_plan(ri_fft_kind kind, size_t n);

/* fftw_malloc / fftw_free under the lock. ri_fft_free(NULL) is a no-op. */
void *ri_fft_malloc(size_t bytes);
void ri_fft_free(void *p);

/* Smallest length >= n of the form 2^a, 3 * 2^a or 5 * 2^a (fast for FFTW, and a small
 * set of sizes so the cache stays small). 0 if n is too large. */
size_t ri_fft_good_size(size_t n);

#endif
