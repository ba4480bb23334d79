"""Gain structure fixed at build time (robot.yaml gains.structure, docs/performance.md):
a diagonal build's kernels take the diagonals of Kv, Kp, Kf (fewer operations), give the
same torques and adaptation as a full build with the same gains, and refuse off-diagonal
gains; the loader's key and its errors."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import ALL_EXAMPLES, rel_err, write_variant
from test_controllers import Setup

from ahcgen.description.load import load_robot
from ahcgen.errors import InputError

MATRIX_GAINS = ("Kv", "Kp", "Kf")


def _planar3(tmp_path, **gains):
    return write_variant(tmp_path, ALL_EXAMPLES["planar3"], lambda doc: doc["gains"].update(gains))


def test_structure_key(tmp_path):
    assert load_robot(_planar3(tmp_path)).gains.structure == "diagonal"
    assert load_robot(_planar3(tmp_path, Kv=[20, 30])).gains.structure == "diagonal"
    assert load_robot(_planar3(tmp_path, structure="full")).gains.structure == "full"
    # a full matrix written in robot.yaml asks for the full-matrix path
    assert load_robot(_planar3(tmp_path, Kp=[[100, 1], [1, 100]])).gains.structure == "full"


@pytest.mark.parametrize("gains, why", [
    (dict(structure="banana"), "expected 'diagonal' or 'full', got 'banana'"),
    (dict(structure=["full"]), "expected 'diagonal' or 'full'"),
    (dict(structure="diagonal", Kv=[[20, 1], [1, 20]]), "'diagonal', but gains.Kv is a full matrix"),
])
def test_bad_structure(tmp_path, gains, why):
    path = _planar3(tmp_path, **gains)
    with pytest.raises(InputError, match=why) as exc:
        load_robot(path)
    assert "gains.structure" in str(exc.value) and str(path) in str(exc.value)
    assert "\n" not in str(exc.value)


def _gain_ports(b):
    return {c: {p.name: p.size for p in k.kernel.inputs if p.name in MATRIX_GAINS}
            for c, k in b.controllers.items()}


def test_diagonal_kernels_take_diagonals(built):
    bd, _ = built("planar3")
    bf, _ = built("planar3_full")
    m, nd = bd.spec.m, bd.spec.n - bd.spec.m
    size = {"Kv": m, "Kp": m, "Kf": nd}
    for ctrl, ports in _gain_ports(bd).items():
        assert ports == {g: size[g] for g in ports}, ctrl
        assert _gain_ports(bf)[ctrl] == {g: size[g] ** 2 for g in ports}, ctrl
        ops_d = bd.controllers[ctrl].kernel.op_counts()["total"]
        ops_f = bf.controllers[ctrl].kernel.op_counts()["total"]
        # m x m products with Kv and Kp: m (m - 1) multiplications and additions each saved
        if "Kv" in ports:
            assert ops_d <= ops_f - 4 * m * (m - 1), ctrl
        else:
            assert ops_d <= ops_f, ctrl


@pytest.mark.parametrize("backend", ["python", "c"])
def test_diagonal_build_equals_full_build(built, backend):
    """The same diagonal gains through the diagonal kernels and the full-matrix kernels."""
    S = Setup(built, "planar3", seed=3)
    _, full = built("planar3_full")
    rng = np.random.default_rng(4)
    md = S.model
    p = md.N_THETA1 + md.N_THETA2
    for cls in ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController"):
        gains = {"kr": 2.5, "Kv": rng.uniform(5, 30, S.m), "Kp": np.diag(rng.uniform(50, 150, S.m)),
                 "Kf": rng.uniform(1, 3, S.nd)}
        if cls == "NewtonEulerController":
            gains = {"kr": 2.5, "Kf": gains["Kf"], "rho": 3.0}
        a = getattr(S.pkg, cls)(backend=backend, **gains)
        b = getattr(full, cls)(backend=backend, **gains)
        for _ in range(5):
            q, dq, lam, q2d, dq2d, ddq2d, lam_d = S.state()
            if cls == "TableController":
                args = (int(rng.integers(0, len(a.table.t))), q, dq, lam, rng.normal(size=p))
            elif cls == "NewtonEulerController":
                args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(size=(S.n, 10)))
            else:
                args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(size=p))
            for x, y in zip(a.step(*args), b.step(*args)):
                assert rel_err(x, y) <= 1e-13, cls


def test_diagonal_build_refuses_off_diagonal_gains(built):
    _, pkg = built("planar3")
    with pytest.raises(ValueError, match=r"gain Kv must be diagonal: .*gains.structure: full"):
        pkg.LagrangeController(Kv=[[20.0, 1.0], [1.0, 20.0]])
    with pytest.raises(ValueError, match="gain Kp must be diagonal"):
        pkg.TableController(Kp=np.array([[100.0, 1e-9], [1e-9, 100.0]]))
    # the value is validated first: an indefinite full matrix is refused as such
    with pytest.raises(ValueError, match="gain Kv must be positive definite"):
        pkg.LagrangeController(Kv=[[1.0, 2.0], [2.0, 1.0]])
    # scalars, diagonals and diagonal matrices are accepted; the public gain is the matrix
    c = pkg.LagrangeController(Kv=[10.0, 20.0], Kp=np.diag([30.0, 40.0]), Kf=2.0)
    assert np.array_equal(c.Kv, np.diag([10.0, 20.0])) and np.array_equal(c.Kp, np.diag([30.0, 40.0]))
    _, full = built("planar3_full")
    assert full.LagrangeController(Kv=[[20.0, 1.0], [1.0, 20.0]]).Kv[0, 1] == 1.0
