"""step_batch: N steps in one call (C: <prefix>_step_batch; Python: step row by row) equal
N single steps, for every controller, on both backends; bad rows are named."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import rel_err
from test_controllers import Setup

CONTROLLERS = ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController")
N = 6


def batch(S, cls, rng):
    """N rows of random inputs for controller class cls (k first for the table)."""
    md = S.model
    p = md.N_THETA1 + md.N_THETA2
    rows = []
    for _ in range(N):
        q, dq, lam, q2d, dq2d, ddq2d, lam_d = S.state()
        if cls == "TableController":
            rows.append((int(rng.integers(0, 5000)), q, dq, lam, rng.normal(size=p)))
        elif cls == "NewtonEulerController":
            rows.append((q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(size=(S.n, 10))))
        else:
            rows.append((q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(size=p)))
    return rows, [np.array([r[i] for r in rows]) for i in range(len(rows[0]))]


@pytest.mark.parametrize("name", ["planar3", "scara4"])
@pytest.mark.parametrize("cls", CONTROLLERS)
def test_batch_equals_single_steps(built, name, cls):
    S = Setup(built, name, seed=11)
    rng = np.random.default_rng(12)
    rows, stacked = batch(S, cls, rng)
    py, c = getattr(S.pkg, cls)(backend="python"), getattr(S.pkg, cls)(backend="c")
    for ctrl in (py, c):
        outs = ctrl.step_batch(*stacked)
        assert len(outs) == 2
        for r, row in enumerate(rows):
            single = ctrl.step(*row)
            for x, y in zip(outs, single):
                assert x[r].shape == y.shape
                assert np.array_equal(x[r], y), (ctrl.backend, r)  # the same code, bit for bit
    for x, y in zip(c.step_batch(*stacked), py.step_batch(*stacked)):
        assert rel_err(x, y) <= 1e-12


@pytest.mark.parametrize("backend", ["python", "c"])
def test_batch_errors_name_the_row(built, backend):
    S = Setup(built, "planar3", seed=13)
    rng = np.random.default_rng(14)
    rows, stacked = batch(S, "LagrangeController", rng)
    ctrl = S.pkg.LagrangeController(backend=backend)
    bad = [a.copy() for a in stacked]
    bad[1][3] = np.nan  # dq of row 3
    with pytest.raises(ArithmeticError, match="step_batch row 3"):
        ctrl.step_batch(*bad)
    with pytest.raises(ValueError, match=r"step_batch: dq must have shape \(N,\) \+ \(3,\) with N = 6"):
        ctrl.step_batch(stacked[0], stacked[1][:4], *stacked[2:])
    table_rows, tstacked = batch(S, "TableController", rng)
    t = S.pkg.TableController(backend=backend)
    ticks = tstacked[0].copy()
    ticks[2] = 10 ** 9
    with pytest.raises(Exception, match="row 2.*tick 1000000000 outside the table"):
        t.step_batch(ticks, *tstacked[1:])
    with pytest.raises(ValueError, match="k must be 6 integer ticks"):
        t.step_batch(tstacked[0].astype(float), *tstacked[1:])


def test_single_step_fast_and_general_paths_agree(built):
    """The C step's fast path (exact float64 arrays) and its general path (lists, a row
    vector, integers) give the same result."""
    S = Setup(built, "planar3", seed=15)
    rng = np.random.default_rng(16)
    rows, _ = batch(S, "NewtonEulerController", rng)
    c = S.pkg.NewtonEulerController(backend="c")
    row = rows[0]
    fast = c.step(*row)
    general = c.step(row[0].tolist(), row[1].reshape(1, -1), *row[2:7], row[7].tolist())
    for x, y in zip(fast, general):
        assert np.array_equal(x, y)
    with pytest.raises(ValueError, match=r"m_hat must have shape \(3, 10\)"):
        c.step(*row[:7], row[7].T)
