// copied verbatim by ahcgen from ahcgen/package_runtime/c/ahc_products.h into every generated package; do not edit
/* The regressor products of a controller's step, included by the controllers' .c files with
 * product blocks after they define AHC_PRODUCT_ROWS, the most rows of a block.  A static
 * function in a header for the reasons of ahc_sincos.h: the same object code as when it was
 * emitted into every .c, and no symbol of its own. */
#ifndef AHC_PRODUCTS_H
#define AHC_PRODUCTS_H

#include <stddef.h>

#ifndef AHC_PRODUCT_ROWS  /* defined by the including .c; this default only makes the header alone compile */
#define AHC_PRODUCT_ROWS 1
#endif
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define AHC_PRODUCTS_SIMD 1
#else
#define AHC_PRODUCTS_SIMD 0
#endif

/* The regressor products of one block W (R x P, row-major, R <= AHC_PRODUCT_ROWS):
 * dot[r] = W[r, :] th and, when t is not NULL, y = W' t (docs/performance.md, "Regressor
 * products with SIMD").  Where the compiler targets AVX2 with FMA (-march=native on most
 * x86-64 machines) four columns at a time in fused multiply-adds, each entry of W loaded once
 * for both products; elsewhere plain loops in the same order of columns. */
static void ahc_products(const double *W, int R, int P, const double *th, const double *t,
                               double *dot, double *y)
{
    int r, j = 0;
#if AHC_PRODUCTS_SIMD
    __m256d acc[AHC_PRODUCT_ROWS];
    for (r = 0; r < R; ++r) acc[r] = _mm256_setzero_pd();
    for (; j + 4 <= P; j += 4) {
        const __m256d th4 = _mm256_loadu_pd(th + j);
        __m256d y4 = _mm256_setzero_pd();
        for (r = 0; r < R; ++r) {
            const __m256d w4 = _mm256_loadu_pd(W + r * P + j);
            acc[r] = _mm256_fmadd_pd(w4, th4, acc[r]);
            if (t != NULL) y4 = _mm256_fmadd_pd(w4, _mm256_set1_pd(t[r]), y4);
        }
        if (t != NULL) _mm256_storeu_pd(y + j, y4);
    }
    for (r = 0; r < R; ++r) {
        double lane[4];
        _mm256_storeu_pd(lane, acc[r]);
        dot[r] = (lane[0] + lane[1]) + (lane[2] + lane[3]);
    }
#else
    for (r = 0; r < R; ++r) dot[r] = W[r * P] * th[0];
    if (t != NULL) {
        y[0] = W[0] * t[0];
        for (r = 1; r < R; ++r) y[0] += W[r * P] * t[r];
    }
    j = 1;
#endif
    for (; j < P; ++j) {
        for (r = 0; r < R; ++r) dot[r] += W[r * P + j] * th[j];
        if (t != NULL) {
            double yj = W[j] * t[0];
            for (r = 1; r < R; ++r) yj += W[r * P + j] * t[r];
            y[j] = yj;
        }
    }
}

#endif /* AHC_PRODUCTS_H */
