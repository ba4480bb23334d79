"""The generated C's ``ahc_sincos`` (c/ahc_sincos.h; docs/performance.md, "Sines and
cosines, four at a time"): the controllers' kernels compute the sines and cosines whose arguments are ready
together in one call of it.  The oracle is libm through Python's ``math`` module:

* the portable build (the C backend's default flags) reduces and evaluates the same
  polynomials one lane at a time in plain double arithmetic: within 2 ulp of libm on
  |x| <= 1e5, and libm's exactly for an argument outside that range, NaN or infinite;
* the AVX2/FMA build (-march=native, where the machine has it) reduces by pi/2 and evaluates
  Cephes' polynomials: within 2 ulp of libm on |x| <= 1e5, and four lanes of which one is
  outside that range, or NaN, or infinite, are libm's exactly.

The helper is taken from the shipped golden ``generated/ur6/c/ahc_sincos.h`` (the
generator's own output, kept up to date by tests/test_build.py), included into a small
driver that reads doubles from one file and writes sin and cos to another."""
from __future__ import annotations

import math
import subprocess

import numpy as np
import pytest

from helpers import ROOT, native_has_avx2_fma

GOLDEN = ROOT / "generated" / "ur6" / "c"
DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "ahc_sincos.h"
/* argv: in out lanes -- sin and cos of the doubles of `in`, `lanes` (<= 8) per call */
int main(int argc, char **argv)
{
    FILE *f = fopen(argv[1], "rb"), *g;
    int lanes = atoi(argv[3]);
    long n, i;
    double *x, *out;
    fseek(f, 0, SEEK_END); n = ftell(f) / 8; rewind(f);
    x = calloc(n + 8, 8); out = calloc(2 * (n + 8), 8);
    if (fread(x, 8, n, f) != (size_t)n) return 1;
    for (i = 0; i < n; i += lanes) {
        double xs[8] = {0.0}, s[8], c[8];
        int k, count = n - i < lanes ? (int)(n - i) : lanes;
        for (k = 0; k < count; ++k) xs[k] = x[i + k];
        ahc_sincos(xs, s, c, count);
        for (k = 0; k < count; ++k) { out[2 * (i + k)] = s[k]; out[2 * (i + k) + 1] = c[k]; }
    }
    g = fopen(argv[2], "wb");
    fwrite(out, 8, 2 * n, g);
    fclose(g);
    return 0;
}
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """run(x, flags, lanes) -> (sin, cos) of the helper built with ``flags``."""
    work = tmp_path_factory.mktemp("sincos")
    (work / "driver.c").write_text(DRIVER)
    built = {}

    def go(x, flags, lanes=4):
        if flags not in built:
            exe = work / f"driver{len(built)}"
            subprocess.run(["gcc", "-std=c99", "-O2", *flags, f"-I{GOLDEN}", str(work / "driver.c"),
                            "-o", str(exe), "-lm"], check=True, capture_output=True)
            built[flags] = exe
        np.asarray(x, dtype=np.float64).tofile(work / "in.bin")
        subprocess.run([str(built[flags]), str(work / "in.bin"), str(work / "out.bin"), str(lanes)], check=True)
        out = np.fromfile(work / "out.bin", dtype=np.float64).reshape(-1, 2)
        return out[:, 0], out[:, 1]

    return go


def _libm(x):
    x = np.asarray(x, dtype=np.float64)
    return np.array([math.sin(v) if math.isfinite(v) else math.nan for v in x]), \
        np.array([math.cos(v) if math.isfinite(v) else math.nan for v in x])


def _points(seed=4):
    """Uniform on [-7, 7] and on [-1e5, 1e5], multiples of pi/4 as doubles (the quadrant
    boundaries and the zeros of sin and cos), tiny and subnormal arguments, and the range
    limit itself."""
    rng = np.random.default_rng(seed)
    k = np.arange(-4000, 4001)
    return np.concatenate([rng.uniform(-7, 7, 200_000), rng.uniform(-1e5, 1e5, 200_000),
                           k * (math.pi / 4), k * (math.pi / 4) + 1e-9, [0.0, -0.0, 1e-300, -5e-324, 1e-8],
                           [1e5, -1e5, np.nextafter(1e5, 0)]])


def _ulps(got, want):
    return np.abs(got - want) / np.spacing(np.abs(want))


@pytest.mark.parametrize("lanes", [1, 4])
def test_portable_build_within_two_ulp_of_libm(run, lanes):
    x = _points()
    s, c = run(x, (), lanes)
    ls, lc = _libm(x)
    worst = max(_ulps(s, ls).max(), _ulps(c, lc).max())
    assert worst <= 2.0, f"sin/cos differ from libm by {worst:.2f} ulp"
    # and it is the polynomial, not libm: somewhere it rounds differently
    assert not (np.array_equal(s, ls) and np.array_equal(c, lc))


def test_portable_build_leaves_out_of_range_arguments_to_libm(run):
    x = np.array([math.nan, math.inf, -math.inf, 1e5 * (1 + 1e-12), -3e7, 1e300, 1e5 + 1])
    s, c = run(x, ())
    ls, lc = _libm(x)
    assert np.array_equal(s, ls, equal_nan=True) and np.array_equal(c, lc, equal_nan=True)


def test_without_ieee_doubles_the_portable_build_is_libm(run):
    """Under -ffast-math (the rounding of k needs IEEE sums) every lane is libm's."""
    x = _points()[:20000]
    s, c = run(x, ("-ffast-math",))
    ls, lc = _libm(x)
    assert np.array_equal(s, ls) and np.array_equal(c, lc)


@pytest.mark.skipif(not native_has_avx2_fma(), reason="the compiler does not target AVX2 with FMA here")
@pytest.mark.parametrize("lanes", [4, 5])
def test_simd_build_within_two_ulp_of_libm(run, lanes):
    x = _points()
    s, c = run(x, ("-march=native",), lanes)
    ls, lc = _libm(x)
    worst = max(_ulps(s, ls).max(), _ulps(c, lc).max())
    assert worst <= 2.0, f"sin/cos differ from libm by {worst:.2f} ulp"
    # and it is the polynomial, not libm: somewhere it rounds differently
    assert not (np.array_equal(s, ls) and np.array_equal(c, lc))


@pytest.mark.skipif(not native_has_avx2_fma(), reason="the compiler does not target AVX2 with FMA here")
def test_simd_build_leaves_out_of_range_lanes_to_libm(run):
    """Four lanes with one NaN, infinity or |x| > 1e5 are computed by libm, all four."""
    rng = np.random.default_rng(7)
    groups = []
    for bad in (math.nan, math.inf, -math.inf, 1e5 * (1 + 1e-12), -3e7, 1e300):
        g = rng.uniform(-3, 3, 4)
        g[int(rng.integers(0, 4))] = bad
        groups.append(g)
    x = np.concatenate(groups)
    s, c = run(x, ("-march=native",), 4)
    ls, lc = _libm(x)
    assert np.array_equal(s, ls, equal_nan=True) and np.array_equal(c, lc, equal_nan=True)
