// copied verbatim by ahcgen from ahcgen/package_runtime/c/ahc_sincos.h into every generated package; do not edit
/* The sines and cosines of a controller's kernel, four at a time: included by the
 * controllers' .c files that call it (and only by them: unused, the function would be a
 * warning).  A static function in a header, not an extern one in a .c of its own: each
 * kernel's calls compile exactly as when the function was emitted into every .c (no link-time
 * optimisation is assumed), and, having internal linkage, it defines no symbol, so several
 * generated packages link into one program without a clash (every extern symbol of a package
 * is prefixed by its robot's name).  Not "inline": the keyword changes gcc's inlining
 * decisions (for ahc_products.h it inlined both calls and changed the table step's code). */
#ifndef AHC_SINCOS_H
#define AHC_SINCOS_H

#include <float.h>
#include <math.h>
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#define AHC_SINCOS_SIMD 1
#else
#define AHC_SINCOS_SIMD 0
#endif
/* Without AVX2 and FMA, one lane at a time by the same reduction and polynomials in plain
 * double arithmetic, where doubles are evaluated as doubles (FLT_EVAL_METHOD 0: x86-64's
 * SSE2, aarch64) and not under -ffast-math (the rounding of k below needs IEEE sums). */
#if !AHC_SINCOS_SIMD && defined(FLT_EVAL_METHOD) && FLT_EVAL_METHOD == 0 && !defined(__FAST_MATH__)
#define AHC_SINCOS_SCALAR 1
#else
#define AHC_SINCOS_SCALAR 0
#endif

#if AHC_SINCOS_SCALAR
/* *s = sin x, *c = cos x for |x| <= 1e5 (libm elsewhere, NaN and infinities too):
 * x = k pi/2 + r, k the nearest integer to x 2/pi (adding and subtracting 1.5 2^52 rounds to
 * it), pi/2 in three parts of which the first two have 33 bits, so that k times each is exact
 * for |k| < 2^20 and the first two subtractions are exact near a multiple of pi/2 (fdlibm's
 * medium reduction); then the polynomials of the AVX2 path, unfused (docs/performance.md,
 * "Sines and cosines, four at a time"). */
static void ahc_sincos_one(double x, double *s, double *c)
{
    double k, r, z, ps, pc, sr, cr;
    long q;
    if (!(fabs(x) <= 1e5)) {
        *s = sin(x);
        *c = cos(x);
        return;
    }
    k = (x * 0.63661977236758134308 + 6755399441055744.0) - 6755399441055744.0;
    q = (long)k;
    r = x - k * 1.57079632673412561417e+00;
    r = r - k * 6.07710050630396597660e-11;
    r = r - k * 2.02226624879595063154e-21;
    z = r * r;
    ps = 1.58962301576546568060e-10 * z - 2.50507477628578072866e-8;
    ps = ps * z + 2.75573136213857245213e-6;
    ps = ps * z - 1.98412698295895385996e-4;
    ps = ps * z + 8.33333333332211858878e-3;
    ps = ps * z - 1.66666666666666307295e-1;
    sr = (r * z) * ps + r;  /* sin r = r + r z S(z) */
    pc = -1.13585365213876817300e-11 * z + 2.08757008419747316778e-9;
    pc = pc * z - 2.75573141792967388112e-7;
    pc = pc * z + 2.48015872888517045348e-5;
    pc = pc * z - 1.38888888888730564116e-3;
    pc = pc * z + 4.16666666666665929218e-2;
    cr = (z * z) * pc + (1.0 - 0.5 * z);  /* cos r = 1 - z/2 + z^2 C(z) */
    switch (q & 3) {  /* (sin, cos) x = (s, c), (c, -s), (-s, -c), (-c, s) of r */
    case 0: *s = sr; *c = cr; break;
    case 1: *s = cr; *c = -sr; break;
    case 2: *s = -sr; *c = -cr; break;
    default: *s = -cr; *c = sr; break;
    }
}
#endif

/* s[i] = sin(x[i]), c[i] = cos(x[i]) for i < count; x, s, c hold count rounded up to a
 * multiple of four (docs/performance.md, "Sines and cosines, four at a time").  Where the
 * compiler targets AVX2 with FMA, four lanes at a time: x = k pi/2 + r with |r| <= pi/4 (pi/2
 * in three parts, each step one fused multiply-add), Cephes' minimax polynomials of sin and
 * cos on r, and the quadrant k mod 4 choosing and negating them; within 2 ulp of libm for
 * |x| <= 1e5 (tests/test_c_sincos.py).  Four lanes of which any is not within that range
 * (also NaN and infinities) are computed by libm.  Elsewhere one lane at a time by
 * ahc_sincos_one (within 2 ulp of libm too), or by libm where it cannot be used. */
static void ahc_sincos(const double *x, double *s, double *c, int count)
{
    int i = 0;
#if AHC_SINCOS_SIMD
    for (; i < count; i += 4) {
        const __m256d xv = _mm256_loadu_pd(x + i);
        const __m256d ax = _mm256_andnot_pd(_mm256_set1_pd(-0.0), xv);
        __m256d k, r, z, ps, pc, sr, cr, swap;
        __m256i q, ssign, csign;
        if (_mm256_movemask_pd(_mm256_cmp_pd(ax, _mm256_set1_pd(1e5), _CMP_LE_OQ)) != 15) {
            int l;
            for (l = i; l < i + 4; ++l) { s[l] = sin(x[l]); c[l] = cos(x[l]); }
            continue;
        }
        k = _mm256_round_pd(_mm256_mul_pd(xv, _mm256_set1_pd(0.63661977236758134308)),
                            _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
        r = _mm256_fnmadd_pd(k, _mm256_set1_pd(1.5707963267948965580e+00), xv);
        r = _mm256_fnmadd_pd(k, _mm256_set1_pd(6.1232339957367658e-17), r);
        r = _mm256_fnmadd_pd(k, _mm256_set1_pd(-1.4973849048591698e-33), r);
        z = _mm256_mul_pd(r, r);
        ps = _mm256_fmadd_pd(_mm256_set1_pd(1.58962301576546568060e-10), z, _mm256_set1_pd(-2.50507477628578072866e-8));
        ps = _mm256_fmadd_pd(ps, z, _mm256_set1_pd(2.75573136213857245213e-6));
        ps = _mm256_fmadd_pd(ps, z, _mm256_set1_pd(-1.98412698295895385996e-4));
        ps = _mm256_fmadd_pd(ps, z, _mm256_set1_pd(8.33333333332211858878e-3));
        ps = _mm256_fmadd_pd(ps, z, _mm256_set1_pd(-1.66666666666666307295e-1));
        sr = _mm256_fmadd_pd(_mm256_mul_pd(r, z), ps, r);  /* sin r = r + r z S(z) */
        pc = _mm256_fmadd_pd(_mm256_set1_pd(-1.13585365213876817300e-11), z, _mm256_set1_pd(2.08757008419747316778e-9));
        pc = _mm256_fmadd_pd(pc, z, _mm256_set1_pd(-2.75573141792967388112e-7));
        pc = _mm256_fmadd_pd(pc, z, _mm256_set1_pd(2.48015872888517045348e-5));
        pc = _mm256_fmadd_pd(pc, z, _mm256_set1_pd(-1.38888888888730564116e-3));
        pc = _mm256_fmadd_pd(pc, z, _mm256_set1_pd(4.16666666666665929218e-2));
        cr = _mm256_fmadd_pd(_mm256_mul_pd(z, z), pc,  /* cos r = 1 - z/2 + z^2 C(z) */
                             _mm256_fnmadd_pd(_mm256_set1_pd(0.5), z, _mm256_set1_pd(1.0)));
        /* quadrant k mod 4: (sin, cos) x = (s, c), (c, -s), (-s, -c), (-c, s) of r */
        q = _mm256_cvtepi32_epi64(_mm256_cvtpd_epi32(k));
        swap = _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(q, _mm256_set1_epi64x(1)),
                                                      _mm256_set1_epi64x(1)));
        ssign = _mm256_slli_epi64(_mm256_and_si256(q, _mm256_set1_epi64x(2)), 62);
        csign = _mm256_slli_epi64(_mm256_and_si256(_mm256_add_epi64(q, _mm256_set1_epi64x(1)),
                                                   _mm256_set1_epi64x(2)), 62);
        _mm256_storeu_pd(s + i, _mm256_xor_pd(_mm256_blendv_pd(sr, cr, swap), _mm256_castsi256_pd(ssign)));
        _mm256_storeu_pd(c + i, _mm256_xor_pd(_mm256_blendv_pd(cr, sr, swap), _mm256_castsi256_pd(csign)));
    }
#endif
    for (; i < count; ++i) {
#if AHC_SINCOS_SCALAR
        ahc_sincos_one(x[i], s + i, c + i);
#else
        s[i] = sin(x[i]);
        c[i] = cos(x[i]);
#endif
    }
}

#endif /* AHC_SINCOS_H */
