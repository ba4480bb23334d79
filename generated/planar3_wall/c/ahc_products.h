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

/* The regressor products of one block W (R x P, R <= AHC_PRODUCT_ROWS):
 * dot[r] = W[r, :] th and, when t is not NULL, y = W' t (docs/performance.md, "Regressor
 * products with SIMD").  W is stored row by row, row r from its column start[r] to the last
 * (the entries before are zeros, neither stored nor read: a table row, docs/performance.md,
 * "Skyline table rows"); start NULL: every row whole, W row-major.  The starts are multiples
 * of 4, so the SIMD path adds each column in the lane it has over the whole matrix.  Where the
 * compiler targets AVX2 with FMA (-march=native on most x86-64 machines) four columns at a
 * time in fused multiply-adds, each stored entry loaded once for both products; elsewhere
 * plain loops in the same order of columns.  Either way the sums are those of the whole
 * matrix with its zero terms left out: the same doubles. */
static void ahc_products(const double *W, int R, int P, const int *start, const double *th, const double *t,
                               double *dot, double *y)
{
    int r, j = 0;
    int first[AHC_PRODUCT_ROWS], base[AHC_PRODUCT_ROWS];  /* row r: entry (r, j) is W[base[r] + j], j >= first[r] */
    for (r = 0, j = 0; r < R; ++r) {
        first[r] = start != NULL ? start[r] : 0;
        base[r] = j - first[r];
        j += P - first[r];
    }
    j = 0;
#if AHC_PRODUCTS_SIMD
    __m256d acc[AHC_PRODUCT_ROWS];
    for (r = 0; r < R; ++r) acc[r] = _mm256_setzero_pd();
    for (; j + 4 <= P; j += 4) {
        const __m256d th4 = _mm256_loadu_pd(th + j);
        __m256d y4 = _mm256_setzero_pd();
        for (r = 0; r < R; ++r) {
            if (j < first[r]) continue;
            const __m256d w4 = _mm256_loadu_pd(W + base[r] + j);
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
    for (; j < P; ++j) {  /* the columns after the last four */
        double yj = 0.0;
        int counted = 0;  /* rows that stored column j so far */
        for (r = 0; r < R; ++r) {
            double w;
            if (j < first[r]) continue;
            w = W[base[r] + j];
            dot[r] += w * th[j];
            if (t != NULL) yj = counted++ ? yj + w * t[r] : w * t[r];
        }
        if (t != NULL) y[j] = yj;
    }
#else
    /* Row by row, each loop over one row's stored columns: dot[r] summed in column order from
     * its first product, and y = W' t summed over the rows in their order, each column's sum
     * started at the first row that stores it (the columns >= lo hold a sum already: the
     * stored columns of the rows so far are one range).  The same sums as column by column. */
    {
        int lo = P;
        for (r = 0; r < R; ++r) {
            const int f = first[r], b = base[r];
            if (f >= P) {
                dot[r] = 0.0;
                continue;
            }
            dot[r] = W[b + f] * th[f];
            for (j = f + 1; j < P; ++j) dot[r] += W[b + j] * th[j];
            if (t != NULL) {
                const double tr = t[r];
                for (j = f; j < lo; ++j) y[j] = W[b + j] * tr;
                for (j = f > lo ? f : lo; j < P; ++j) y[j] += W[b + j] * tr;
            }
            if (f < lo) lo = f;
        }
        if (t != NULL)
            for (j = 0; j < lo; ++j) y[j] = 0.0;  /* columns no row stores */
    }
#endif
}

#endif /* AHC_PRODUCTS_H */
