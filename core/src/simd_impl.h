/* simd_impl.h — the vector types and AVX2 variants shared by the hot loops (forces.c,
 * spectrum.c). Internal to core.
 *
 * GNU C vectors of two and four doubles. On x86-64 with GCC or clang a hot function may
 * also be compiled for AVX2 and chosen at load time (RI_SIMD_CLONES, GNU ifunc), or a loop
 * chosen at run time (RI_AVX2 and ri_have_avx2()). Without FMA contraction (ISO C mode)
 * every lane computes the same operations in the same order, so the results are bitwise
 * those of the baseline x86-64 code. -DRI_NO_SIMD_CLONES turns all of it off (to compare). */
#ifndef RI_SIMD_IMPL_H
#define RI_SIMD_IMPL_H

typedef double pair __attribute__((vector_size(16))); /* two lanes */
typedef double quad __attribute__((vector_size(32))); /* four lanes (two pairs on SSE2) */
/* the same at any double's alignment, and allowed to alias double arrays */
typedef double quad_u __attribute__((vector_size(32), aligned(8), may_alias));

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang_analyzer__) &&                \
    !defined(RI_NO_SIMD_CLONES)
#define RI_AVX2 1
#define RI_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
/* the same with everything the function calls inlined into each version (GCC; clang
 * refuses flatten on a multiversioned function and inlines by its own rules) */
#if defined(__clang__)
#define RI_SIMD_CLONES_FLAT RI_SIMD_CLONES
#else
#define RI_SIMD_CLONES_FLAT __attribute__((flatten)) RI_SIMD_CLONES
#endif
#define ri_have_avx2() __builtin_cpu_supports("avx2")
#else
#define RI_AVX2 0
#define RI_SIMD_CLONES
#define RI_SIMD_CLONES_FLAT
#define ri_have_avx2() 0
#endif

#endif
