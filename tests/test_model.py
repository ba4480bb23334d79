"""The generated model against outside truth: finite differences of Omega and Pinocchio's
crba, computeCoriolisMatrix, computeGeneralizedGravity, computeJointTorqueRegressor."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from helpers import EXAMPLES, rel_err, valid_states

ALL = list(EXAMPLES)


def truth_model(b):
    """Pinocchio's own model: parsed from the URDF for URDF robots; for DH robots the spec's
    chain (its DH placements are checked against textbook DH in test_description)."""
    from ahcgen.description.pinocchio_model import to_pinocchio

    import yaml

    src = Path(b.spec.source)
    doc = yaml.safe_load(src.read_text())
    if "urdf" in doc["kinematics"]:
        model = pin.buildModelFromUrdf(str(src.parent / doc["kinematics"]["urdf"]["file"]))
        model.gravity.linear = np.asarray(b.spec.gravity, dtype=float)
        assert model.nq == b.spec.n and tuple(model.names[1:]) == b.spec.joint_names
        return model
    return to_pinocchio(b.spec)


def full_state(model, q2, dq2, v, u):
    """q = P[Omega; q2], dq = P X dq2, v_full = P X v, a_full = P(X u + [F v; 0])."""
    n, dep, ind = model.N_JOINTS, list(model.DEPENDENT), list(model.INDEPENDENT)
    E, F = model.E(q2), model.F(q2, dq2)

    def put(x1, x2):
        x = np.zeros(n)
        x[dep], x[ind] = x1, x2
        return x

    return (put(model.omega(q2), q2), put(E @ dq2, dq2), put(E @ v, v), put(E @ u + F @ v, u))


def pin_dynamics(pm, q, dq):
    d = pm.createData()
    M = pin.crba(pm, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    return M, pin.computeCoriolisMatrix(pm, d, q, dq).copy(), pin.computeGeneralizedGravity(pm, d, q).copy()


def christoffel_regressor(pm, q, dq, v, a):
    """Y with M a + C(q, dq) v + G = Y pi, from computeJointTorqueRegressor by polarization:
    C(q, .) is symmetric bilinear, so C(q, dq) v = (h(dq + v) - h(dq - v)) / 4, h(x) = C(q, x) x."""
    d = pm.createData()
    z = np.zeros_like(q)
    y = lambda vel, acc: pin.computeJointTorqueRegressor(pm, d, q, vel, acc).copy()  # noqa: E731
    return y(z, a) + (y(dq + v, z) - y(dq - v, z)) / 4.0


@pytest.mark.parametrize("name", ALL)
def test_E_F_match_finite_differences(built, name):
    _, pkg = built(name)
    model, h = pkg.model, 1e-6
    for q2, dq2, _, _ in valid_states(pkg):
        m = len(q2)
        E_fd = np.column_stack([(model.omega(q2 + h * e) - model.omega(q2 - h * e)) / (2 * h) for e in np.eye(m)])
        assert rel_err(model.E(q2), E_fd) < 1e-7
        F_fd = (model.E(q2 + h * dq2) - model.E(q2 - h * dq2)) / (2 * h)
        assert rel_err(model.F(q2, dq2), F_fd) < 1e-7
        assert rel_err(model.X(q2), np.vstack([model.E(q2), np.eye(m)])) == 0.0


@pytest.mark.parametrize("name", ALL)
def test_reduced_dynamics_match_pinocchio(built, name):
    b, pkg = built(name)
    model, pm = pkg.model, truth_model(b)
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    for q2, dq2, v, u in valid_states(pkg):
        q, dq, vf, af = full_state(model, q2, dq2, v, u)
        M, C, G = pin_dynamics(pm, q, dq)
        X = np.zeros((model.N_JOINTS, len(q2)))
        X[dep], X[ind] = model.E(q2), np.eye(len(q2))
        dX = np.zeros_like(X)
        dX[dep] = model.F(q2, dq2)
        assert rel_err(model.Mbar(q2), X.T @ M @ X) < 1e-9
        assert rel_err(model.Cbar(q2, dq2), X.T @ M @ dX + X.T @ C @ X) < 1e-9
        assert rel_err(model.Gbar(q2), X.T @ G) < 1e-9
        # the left sides of (2.5)/(2.6) in Slotine-Li form, from Pinocchio's M, C, G
        h = M @ af + C @ vf + G
        th1, th2 = model.theta_from_pi(model.PI_NOMINAL)
        assert rel_err(model.w1(q2, dq2, v, u) @ th1, h[dep]) < 1e-9
        assert rel_err(model.w2(q2, dq2, v, u) @ th2, h[ind]) < 1e-9


@pytest.mark.parametrize("name", ALL)
def test_regressors_match_pinocchio_regressor_for_any_parameters(built, name):
    """w1 theta_from_pi(pi) equals Pinocchio's regressor times pi for random, non-physical pi:
    this checks the base-parameter map, not only the nominal robot."""
    b, pkg = built(name)
    model, pm = pkg.model, truth_model(b)
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    rng = np.random.default_rng(7)
    for q2, dq2, v, u in valid_states(pkg, seed=3):
        q, dq, vf, af = full_state(model, q2, dq2, v, u)
        Y = christoffel_regressor(pm, q, dq, vf, af)
        pi = rng.normal(size=10 * model.N_JOINTS)
        th1, th2 = model.theta_from_pi(pi)
        assert rel_err(model.w1(q2, dq2, v, u) @ th1, Y[dep] @ pi) < 1e-9
        assert rel_err(model.w2(q2, dq2, v, u) @ th2, Y[ind] @ pi) < 1e-9
    assert model.N_THETA1 <= 10 * model.N_JOINTS and model.N_THETA2 <= 10 * model.N_JOINTS


@pytest.mark.parametrize("name", ALL)
def test_mbar_spd_and_skew_symmetry_both_factorizations(built, name):
    _, pkg = built(name)
    model, h = pkg.model, 1e-6
    for q2, dq2, _, _ in valid_states(pkg, seed=5):
        Mb = model.Mbar(q2)
        assert rel_err(Mb, Mb.T) < 1e-12
        assert np.linalg.eigvalsh(Mb).min() > 0
        dMb = (model.Mbar(q2 + h * dq2) - model.Mbar(q2 - h * dq2)) / (2 * h)
        for Cb in (model.Cbar(q2, dq2), model.Cbar_ne(q2, dq2)):
            S = dMb - 2 * Cb
            assert rel_err(S + S.T, np.zeros_like(S)) < 1e-6 * max(1.0, np.abs(S).max())
        # both factorizations give the same Cbar dq2
        assert rel_err(model.Cbar_ne(q2, dq2) @ dq2, model.Cbar(q2, dq2) @ dq2) < 1e-9


@pytest.mark.parametrize("name", ALL)
def test_full_chain_M_C_G_match_pinocchio(built, name):
    b, pkg = built(name)
    model, pm = pkg.model, truth_model(b)
    rng = np.random.default_rng(11)
    differs = False
    for _ in range(20):
        q, dq = rng.uniform(-np.pi, np.pi, model.N_JOINTS), rng.normal(size=model.N_JOINTS)
        M, C, G = pin_dynamics(pm, q, dq)
        assert rel_err(model.M(q), M) < 1e-9
        assert rel_err(model.C(q, dq), C) < 1e-9
        assert rel_err(model.G(q), G) < 1e-9
        assert rel_err(model.C_ne(q, dq) @ dq, C @ dq) < 1e-9
        differs |= rel_err(model.C_ne(q, dq), C) > 1e-6
    assert differs, "the Newton-Euler factorization should differ from the Christoffel one"


def test_newton_euler_factorization_is_skew_on_the_full_chain(built):
    """dM/dt - 2 C_ne is skew-symmetric on the unconstrained chain too (dM/dt by finite
    differences of the generated M, itself checked against crba)."""
    _, pkg = built("ur6")
    model, h = pkg.model, 1e-6
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, dq = rng.uniform(-np.pi, np.pi, 6), rng.normal(size=6)
        dM = (model.M(q + h * dq) - model.M(q - h * dq)) / (2 * h)
        S = dM - 2 * model.C_ne(q, dq)
        assert np.abs(S + S.T).max() < 1e-6


def test_pi_nominal_matches_pinocchio_dynamic_parameters(built):
    b, pkg = built("ur6")
    pm = truth_model(b)
    pi = np.concatenate([pm.inertias[i].toDynamicParameters() for i in range(1, pm.njoints)])
    assert rel_err(pkg.model.PI_NOMINAL, pi) < 1e-12
