"""Table format 2 (ahcgen/table_layout.py, docs/performance.md "Skyline table rows"): each
row of W1, W2 is stored from its first column that is not the constant 0 of the symbolic
regressor, rounded down to a multiple of 4.

Checked from outside the layout's own reasoning:
- the regressor evaluated by casadi at random states anywhere on the constraint (not only
  on the trajectory) is exactly 0 in every column a row does not store, on the examples and
  on a URDF nobody here wrote (example-robot-data's Kinova Gen2 writing on a whiteboard,
  examples/kinova);
- ``ahc_products`` over the stored entries gives the same doubles, bit for bit, as over the
  whole rows with their zeros, through the portable loops and through the AVX2/FMA path,
  and the portable loops the same as plain sums over the whole matrix;
- pack and unpack are inverse, and the stored part of each row is contiguous."""
from __future__ import annotations

import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from helpers import ALL_EXAMPLES, ROOT, native_has_avx2_fma

from ahcgen.codegen.render import STATIC_DIR
from ahcgen.controllers.model import sample_states
from ahcgen.derivation import derive
from ahcgen.description.load import load_robot
from ahcgen.table_layout import ALIGN, BlockLayout, block_layout, layout_of


ROBOTS = {**ALL_EXAMPLES, "kinova": ROOT / "examples" / "kinova" / "kinova_whiteboard.yaml"}


@pytest.fixture(scope="module", params=["planar3", "ur6", "panda", "planar3_wall",
                                        pytest.param("kinova", marks=pytest.mark.slow)])
def derived(request):
    spec = load_robot(ROBOTS[request.param])
    return request.param, derive(spec)


def test_unstored_columns_are_zero_at_random_states(derived):
    name, d = derived
    cm, reg = d.model, d.regressors
    layout = layout_of(d.spec.n, d.spec.m, reg.w1, reg.w2)
    f = ca.Function("w", [cm.config, cm.dq2, cm.v, cm.u], [reg.w1, reg.w2])
    saved = 0
    for state in sample_states(cm, 12, seed=5):
        W1, W2 = (np.array(x) for x in f(*state))
        for W, blk in ((W1, layout.W1), (W2, layout.W2)):
            assert W.shape == (blk.rows, blk.cols)
            for r, s in enumerate(blk.starts):
                assert s % ALIGN == 0 or s == blk.cols
                assert np.all(W[r, :s] == 0.0), (name, r, s, W[r, :s])
    for blk in (layout.W1, layout.W2):
        saved += blk.rows * blk.cols - blk.size
    # the staircase of a serial chain: a 6- or 7-joint arm stores fewer entries than whole rows
    assert (saved > 0) == (name in ("ur6", "panda", "kinova")), (name, saved)


def test_pack_unpack_round_trip():
    rng = np.random.default_rng(1)
    blk = BlockLayout(4, 11, (0, 4, 8, 11))
    dense = rng.standard_normal((5, 4, 11))
    for r, s in enumerate(blk.starts):
        dense[:, r, :s] = 0.0
    flat = blk.pack(dense)
    assert flat.shape == (5, 11 + 7 + 3 + 0) == (5, blk.size)
    assert np.array_equal(blk.unpack(flat), dense)
    assert blk.offsets == (0, 11, 18, 21)
    assert blk.flat_index(1, 3) is None and blk.flat_index(1, 4) == 11 and blk.flat_index(2, 10) == 20


def test_block_layout_rounds_down_to_the_register():
    x = ca.SX.sym("x", 3)
    W = ca.SX.zeros(3, 9)
    W[0, 0], W[1, 5], W[1, 8], W[2, 8] = x[0], x[1], x[2], x[0] * x[1]
    assert block_layout(W).starts == (0, 4, 8)
    assert block_layout(ca.SX.zeros(2, 5)).starts == (5, 5)  # rows of zeros store nothing


_PRODUCTS_MAIN = r"""
#include <stdio.h>
#include <string.h>
#define AHC_PRODUCT_ROWS 6
#include "ahc_products.h"

/* dense W (R x P, with its zeros) against the same W stored from starts: dot and y must be the
 * same doubles.  Prints 0 when every case agrees bit for bit. */
static unsigned long long lcg = 88172645463325252ULL;
static double rnd(void)
{
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    return ((double)(lcg >> 11) / 9007199254740992.0) * 2.0 - 1.0;
}

int main(void)
{
    int bad = 0, c, R, P, r, j;
    for (c = 0; c < 400; ++c) {
        double W[6 * 64], S[6 * 64], th[64], t[6], dot1[6], dot2[6], y1[64], y2[64];
        int start[6], n = 0;
        R = 1 + c % 6;
        P = 1 + (c * 7) % 61;
        for (r = 0; r < R; ++r) {
            int first = (int)((rnd() + 1.0) * 0.5 * (P + 1));
            if (first > P) first = P;
            start[r] = first - first % 4;
            for (j = 0; j < P; ++j) {
                double w = j < first ? 0.0 : rnd() * 10.0;
                if (j >= first && rnd() > 0.8) w = 0.0;  /* zeros inside a row too */
                W[r * P + j] = w;
                if (j >= start[r]) S[n++] = w;
            }
            t[r] = rnd();
        }
        for (j = 0; j < P; ++j) th[j] = rnd() * 3.0;
        ahc_products(W, R, P, NULL, th, t, dot1, y1);
        ahc_products(S, R, P, start, th, t, dot2, y2);
        for (r = 0; r < R; ++r) bad += memcmp(&dot1[r], &dot2[r], sizeof(double)) != 0 && dot1[r] != dot2[r];
        for (j = 0; j < P; ++j) bad += memcmp(&y1[j], &y2[j], sizeof(double)) != 0 && y1[j] != y2[j];
        ahc_products(S, R, P, start, th, NULL, dot2, NULL);
        for (r = 0; r < R; ++r) bad += dot1[r] != dot2[r];
#if !AHC_PRODUCTS_SIMD
        /* the portable loops against the plain sums over the whole matrix, in column order
         * and in row order: the same doubles (the zero terms add nothing) */
        for (r = 0; r < R; ++r) {
            double a = W[r * P] * th[0];
            for (j = 1; j < P; ++j) a += W[r * P + j] * th[j];
            bad += a != dot2[r];
        }
        for (j = 0; j < P; ++j) {
            double a = W[j] * t[0];
            for (r = 1; r < R; ++r) a += W[r * P + j] * t[r];
            bad += a != y2[j];
        }
#endif
    }
    printf("%d\n", bad);
    return 0;
}
"""


@pytest.mark.parametrize("flags", [["-O2"], ["-O3", "-mavx2", "-mfma"]], ids=["portable", "avx2"])
def test_stored_products_are_the_same_doubles(tmp_path: Path, flags):
    if "-mavx2" in flags and not native_has_avx2_fma():
        pytest.skip("this machine runs no AVX2/FMA code")
    src = tmp_path / "products.c"
    src.write_text(_PRODUCTS_MAIN)
    exe = tmp_path / "products"
    subprocess.run(["gcc", "-std=c99", "-Wall", "-Wextra", "-Werror", *flags, f"-I{STATIC_DIR / 'c'}",
                    str(src), "-o", str(exe), "-lm"], check=True)
    if "-mavx2" in flags:
        assert "AHC_PRODUCTS_SIMD 1" in (STATIC_DIR / "c" / "ahc_products.h").read_text()
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    assert out.strip() == "0"
