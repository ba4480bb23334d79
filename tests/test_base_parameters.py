"""Base parameters of long chains (docs/performance.md, "Base parameters of long chains"):
w1 has n-m rows per sampled state, so 40 states give the 1-row w1 of a 10-joint chain 40
rows for a rank of 63; the reduction must draw states until the rows exceed the rank, and
what it finds must reproduce the full regressor at fresh random states."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from ahcgen.symbolic.base_parameters import (FRESH_STATES, SPARE_ROWS, TooFewSamples, reduce_columns,
                                             reduce_sampled)


def _fresh_states(cm, count, seed):
    """States on the constraint from another seed than the reduction's."""
    from ahcgen.controllers.model import sample_states

    return sample_states(cm, count, seed=seed)


@pytest.mark.parametrize("n", [10, 12])
def test_long_spatial_chain_reduction_reproduces_the_full_regressor(n):
    from ahcgen.controllers.model import N_SAMPLES, base_regressors
    from ahcgen.flops.families import chain_spec
    from ahcgen.symbolic.reduced import derive

    cm = derive(chain_spec("spatial", n))
    reg = base_regressors(cm)  # raised "not exact" at n = 10 with 40 states
    f = ca.Function("w", [cm.config, cm.dq2, cm.v, cm.u], [cm.w1_std, cm.w2_std])
    states = _fresh_states(cm, 3 * n * 10, seed=12345)
    for block, base in ((0, reg.base1), (1, reg.base2)):
        full = np.vstack([np.array(f(*s)[block]) for s in states])  # rows >> 10 n columns
        # the rank of the full regressor at fresh states (SVD, not the reduction's Gram-Schmidt)
        sv = np.linalg.svd(full, compute_uv=False)
        rank = int((sv > 1e-9 * sv[0]).sum())
        assert len(base.columns) == rank, (block, len(base.columns), rank)
        # w pi = w_B (T pi) for every pi: w = w_B T at states the reduction never saw
        err = np.abs(full[:, list(base.columns)] @ base.T - full).max()
        assert err <= 1e-9 * max(np.abs(full).max(), 1.0), (block, err)
    # the 1-row w1 needed more than the default states; the check that it did
    assert len(reg.base1.columns) > N_SAMPLES * (cm.spec.n - cm.spec.m)


def test_a_rank_that_reaches_the_rows_asks_for_more_samples():
    """Samples of a rank-r block with r rows (or fewer than r + SPARE_ROWS) are refused:
    every other column would be a 'combination' of the kept ones at those states only."""
    rng = np.random.default_rng(0)
    basis = rng.normal(size=(400, 30))  # the block's 30 independent columns at 400 states
    mix = rng.normal(size=(30, 20))
    block = np.hstack([basis, basis @ mix])  # 50 columns, rank 30
    with pytest.raises(TooFewSamples):
        reduce_columns(block[:30])  # rank found 30 = rows
    with pytest.raises(TooFewSamples):
        reduce_columns(block[:30 + SPARE_ROWS - 1])
    counts = []

    def rows_of(count):
        counts.append(count)
        return block[:count]

    b = reduce_sampled(rows_of, 10)  # each call: the states for the reduction + FRESH_STATES
    assert counts[0] == 10 + FRESH_STATES and counts[-1] >= 2 * 30 + FRESH_STATES and len(counts) > 1
    assert b.columns == tuple(range(30))
    np.testing.assert_allclose(b.T[:, 30:], mix, atol=1e-9)
    # enough rows from the start: one call, the reduction as before
    counts.clear()
    assert reduce_sampled(rows_of, 200).columns == b.columns and counts == [200 + FRESH_STATES]


def test_a_dependence_the_samples_made_up_is_caught_at_fresh_states():
    """A column that equals a combination of others at the sampled states only (here: zero
    there, not elsewhere) passes the in-sample residual but not the fresh states'."""
    rng = np.random.default_rng(1)
    block = rng.normal(size=(100, 6))
    block[:50, 5] = block[:50, 0] - 2 * block[:50, 1]  # dependent at the first 50 states only
    b = reduce_columns(block[:50])
    assert b.columns == (0, 1, 2, 3, 4)
    with pytest.raises(ArithmeticError, match="fresh states"):
        reduce_columns(block[:50], fresh=block[50:])
