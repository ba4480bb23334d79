"""The generated controllers (Python backend) against independent numpy implementations of
the spec built from Pinocchio quantities, and against the paper's identities (spec 6-7)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from helpers import SHIPPED, rel_err
from test_model import christoffel_regressor, pin_dynamics, truth_model

CASES = list(SHIPPED) + ["chain7", "planar3_full"]  # planar3_full: full-matrix gains (helpers.FULL_GAINS)


def spd(rng, k, scale=1.0):
    a = rng.normal(size=(k, k))
    return scale * (a @ a.T / k + np.eye(k))


class Setup:
    """One robot: its generated package, Pinocchio truth model and a random-state source."""

    def __init__(self, built, name, seed=0):
        self.b, self.pkg = built(name)
        self.model = self.pkg.model
        self.pm = truth_model(self.b)
        self.rng = np.random.default_rng(seed)
        self.dep, self.ind = list(self.model.DEPENDENT), list(self.model.INDEPENDENT)
        self.n, self.m = self.model.N_JOINTS, self.model.N_INDEPENDENT
        self.nd = self.n - self.m

    def put(self, x1, x2):
        x = np.zeros(self.n)
        x[self.dep], x[self.ind] = x1, x2
        return x

    def state(self, spread=0.05):
        """A random constrained state near the trajectory and random desired signals."""
        while True:
            t = self.rng.uniform(0, self.model.DURATION)
            q2d, dq2d, ddq2d, lam_d = self.model.desired(t)
            q2 = q2d + self.rng.normal(scale=spread, size=self.m)
            try:
                om = self.model.omega(q2)
            except ValueError:
                continue
            if np.all(np.isfinite(om)):
                break
        dq2 = dq2d + self.rng.normal(scale=0.3, size=self.m)
        q, dq = self.put(om, q2), self.put(self.model.E(q2) @ dq2, dq2)
        lam = lam_d + self.rng.normal(size=self.nd)
        return q, dq, lam, q2d, dq2d, ddq2d, lam_d

    def X(self, q2):
        X = np.zeros((self.n, self.m))
        X[self.dep], X[self.ind] = self.model.E(q2), np.eye(self.m)
        return X

    def slotine(self, q2, dq2, v, u):
        """Pinocchio's Christoffel regressor at the constrained state, q1 rows and q2 rows."""
        E, F = self.model.E(q2), self.model.F(q2, dq2)
        q = self.put(self.model.omega(q2), q2)
        Y = christoffel_regressor(self.pm, q, self.put(E @ dq2, dq2), self.put(E @ v, v),
                                  self.put(E @ u + F @ v, u))
        return Y[self.dep], Y[self.ind]

    def gains(self):
        """Random gains: full SPD matrices for a gains.structure: full build, random positive
        diagonals for a diagonal one (which refuses off-diagonal entries)."""
        if self.b.spec.gains.structure == "full":
            return dict(kr=float(self.rng.uniform(1, 5)), Kv=spd(self.rng, self.m, 20),
                        Kp=spd(self.rng, self.m, 50), Kf=spd(self.rng, self.nd, 2))
        return dict(kr=float(self.rng.uniform(1, 5)), Kv=np.diag(self.rng.uniform(5, 40, self.m)),
                    Kp=np.diag(self.rng.uniform(20, 100, self.m)), Kf=np.diag(self.rng.uniform(1, 4, self.nd)))


def reference_lagrange(S, g, Ginv, q, dq, lam, q2d, dq2d, ddq2d, lam_d, theta, W=None):
    """(3.4)-(3.7) from Pinocchio's regressor; W = (W1, W2) given for the table variant."""
    md = S.model
    p1 = md.N_THETA1
    q2, dq2 = q[S.ind], dq[S.ind]
    E = md.E(q2)
    q2t = q2 - q2d
    dq2r = dq2d - g["kr"] * q2t
    ddq2r = ddq2d - g["kr"] * (dq2 - dq2d)
    s = dq2 - dq2r
    K = g["Kf"] @ (lam - lam_d) - lam
    if W is None:
        Y1, Y2 = S.slotine(q2, dq2, dq2r, ddq2r)
        W1, W2 = Y1[:, list(md.BASE_COLUMNS1)], Y2[:, list(md.BASE_COLUMNS2)]
        extra = 0.0
    else:
        W1, W2 = W
        extra = g["sigma"] * (q2t @ q2t) * s
    tau1 = W1 @ theta[:p1] + K
    tau2 = W2 @ theta[p1:] - E.T @ K - g["Kv"] @ s - g["Kp"] @ q2t - extra
    dtheta = -Ginv @ np.concatenate([W1.T @ (E @ s), W2.T @ s])
    return S.put(tau1, tau2), dtheta


@pytest.mark.parametrize("name", CASES)
def test_lagrange_matches_independent_implementation(built, name):
    S = Setup(built, name)
    p = S.model.N_THETA1 + S.model.N_THETA2
    for trial in range(20):
        g = S.gains()
        Gamma = spd(S.rng, p, 10) if trial % 2 else S.rng.uniform(1, 10, size=p)
        ctrl = S.pkg.LagrangeController(Gamma=Gamma, **g)
        Ginv = np.linalg.inv(Gamma if np.ndim(Gamma) == 2 else np.diag(Gamma))
        args = S.state()
        theta = S.rng.normal(size=p)  # non-physical estimates
        tau, dtheta = ctrl.step(*args, theta)
        tau_ref, dtheta_ref = reference_lagrange(S, g, Ginv, *args, theta)
        assert rel_err(tau, tau_ref) < 1e-9
        assert rel_err(dtheta, dtheta_ref) < 1e-9


@pytest.mark.parametrize("name", CASES)
def test_computed_torque_is_the_lagrange_torque(built, name):
    """The computed-torque tick, in the form the build kept (controllers/computed_torque.py:
    W theta by the regressor, or by the recursion with theta at the base columns), gives the
    torque (3.4)-(3.6) of the Lagrange tick at the same theta and gains (checked against
    Pinocchio above), and no adaptation.  ur6 keeps the recursion, so that form is run."""
    S = Setup(built, name, seed=3)
    p = S.model.N_THETA1 + S.model.N_THETA2
    for _ in range(10):
        g = S.gains()
        ct, lg = S.pkg.ComputedTorqueController(**g), S.pkg.LagrangeController(Gamma=1.0, **g)
        args, theta = S.state(), S.rng.normal(size=p)  # non-physical estimates
        (tau, dtheta), (tau_ref, _) = ct.step(*args, theta), lg.step(*args, theta)
        assert rel_err(tau, tau_ref) < 1e-12
        assert not np.any(dtheta)
    form = S.b.controllers["computed_torque"].stages[1][0]
    assert form == "recursion" if name == "ur6" else form in ("regressor", "recursion"), form


@pytest.mark.parametrize("name", CASES)
def test_table_controller_matches_independent_implementation(built, name):
    S = Setup(built, name, seed=1)
    md = S.model
    p = md.N_THETA1 + md.N_THETA2
    table = S.pkg.load_table()
    for _ in range(20):
        g = S.gains() | {"sigma": float(S.rng.uniform(0.5, 3))}
        ctrl = S.pkg.TableController(Gamma=3.0, table=table, **g)
        k = int(S.rng.integers(0, table.n_ticks))
        q2d, dq2d, ddq2d, lam_d = md.desired(k * md.DT)
        # the table's regressor is Pinocchio's at the desired state (3.11)
        Y1, Y2 = S.slotine(q2d, dq2d, dq2d, ddq2d)
        W = (Y1[:, list(md.BASE_COLUMNS1)], Y2[:, list(md.BASE_COLUMNS2)])
        q, dq, lam, *_ = S.state()
        theta = S.rng.normal(size=p)
        tau, dtheta = ctrl.step(k, q, dq, lam, theta)
        tau_ref, dtheta_ref = reference_lagrange(S, g, np.eye(p) / 3.0, q, dq, lam, q2d, dq2d, ddq2d,
                                                 lam_d, theta, W=W)
        assert rel_err(tau, tau_ref) < 1e-9
        assert rel_err(dtheta, dtheta_ref) < 1e-9


def test_table_ticks_outside_are_errors(built):
    S = Setup(built, "planar3")
    ctrl = S.pkg.TableController()
    q, dq, lam, *_ = S.state()
    theta = np.zeros(S.model.N_THETA1 + S.model.N_THETA2)
    for k in (-1, ctrl.table.n_ticks):
        with pytest.raises(IndexError, match=rf"tick {k} outside the table"):
            ctrl.step(k, q, dq, lam, theta)


# ---- Newton-Euler: an independent spatial recursion on Pinocchio's model -------------

def skew(x):
    return np.array([[0, -x[2], x[1]], [x[2], 0, -x[0]], [-x[1], x[0], 0]])


def crm(v):
    """Motion cross product matrix in Pinocchio's (linear, angular) order."""
    vl, w = v[:3], v[3:]
    out = np.zeros((6, 6))
    out[:3, :3], out[:3, 3:], out[3:, 3:] = skew(w), skew(vl), skew(w)
    return out


def crf(v):
    return -crm(v).T


def unit_inertia(k):
    """Spatial inertia (linear, angular order) of the k-th standard parameter set to 1:
    [[m 1, -h x], [h x, I_o]]."""
    p = np.zeros(10)
    p[k] = 1.0
    m, h = p[0], p[1:4]
    io = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    out = np.zeros((6, 6))
    out[:3, :3], out[:3, 3:], out[3:, :3], out[3:, 3:] = m * np.eye(3), -skew(h), skew(h), io
    return out


UNIT = [unit_inertia(k) for k in range(10)]


def reference_recursion(pm, q, dq, qdr, qddr, m_hat, rho):
    """C2): v_i, v_ir, a_ir outward; F_ir, f_ir, p_ir inward; w_ik."""
    d = pm.createData()
    pin.forwardKinematics(pm, d, q)
    n = pm.nq
    X = [d.liMi[i].inverse().action for i in range(1, n + 1)]  # parent motion -> link i
    Ssub = []
    for i in range(1, n + 1):
        jd = pm.joints[i].createData()
        pm.joints[i].calc(jd, q[pm.joints[i].idx_q:pm.joints[i].idx_q + 1])
        Ssub.append(np.asarray(jd.S).reshape(6))
    v = vr = np.zeros(6)
    a = np.concatenate([-pm.gravity.linear, np.zeros(3)])
    vs, vrs, accs = [], [], []
    for i in range(n):
        v = X[i] @ v + Ssub[i] * dq[i]
        vr = X[i] @ vr + Ssub[i] * qdr[i]
        a = X[i] @ a + Ssub[i] * qddr[i] + crm(v) @ Ssub[i] * qdr[i]
        vs.append(v), vrs.append(vr), accs.append(a - rho * (v - vr))
    f = np.zeros(6)
    tau = np.zeros(n)
    for i in reversed(range(n)):
        inertia = sum(m_hat[i, k] * UNIT[k] for k in range(10))
        F = inertia @ accs[i] + crf(vs[i]) @ inertia @ vrs[i]
        f = F + (X[i + 1].T @ f if i + 1 < n else 0.0)
        tau[i] = Ssub[i] @ f
    w = np.array([[(vs[i] - vrs[i]) @ (UNIT[k] @ accs[i] + crf(vs[i]) @ UNIT[k] @ vrs[i]) for k in range(10)]
                  for i in range(n)])
    return tau, w


def ne_reference_rates(S, q, dq, q2d, dq2d, ddq2d, kr):
    md = S.model
    q2, dq2 = q[S.ind], dq[S.ind]
    E, F = md.E(q2), md.F(q2, dq2)
    dq2r = dq2d - kr * (q2 - q2d)
    ddq2r = ddq2d - kr * (dq2 - dq2d)
    return dq2r, ddq2r, S.put(E @ dq2r, dq2r), S.put(E @ ddq2r + F @ dq2r, ddq2r)  # (3.14)-(3.15)


@pytest.mark.parametrize("name", CASES)
def test_newton_euler_matches_independent_recursion(built, name):
    S = Setup(built, name, seed=2)
    for trial in range(20):
        g = S.gains()
        rho = float(S.rng.uniform(0.5, 5))
        Gam = [spd(S.rng, 10, 5) for _ in range(S.n)] if trial % 2 else 4.0
        ctrl = S.pkg.NewtonEulerController(kr=g["kr"], rho=rho, Kf=g["Kf"], Gamma=Gam)
        q, dq, lam, q2d, dq2d, ddq2d, lam_d = S.state()
        m_hat = S.rng.normal(size=(S.n, 10))  # non-physical estimates
        tau, dm = ctrl.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, m_hat)
        _, _, qdr, qddr = ne_reference_rates(S, q, dq, q2d, dq2d, ddq2d, g["kr"])
        p_r, w = reference_recursion(S.pm, q, dq, qdr, qddr, m_hat, rho)
        K = g["Kf"] @ (lam - lam_d) - lam
        E = S.model.E(q[S.ind])
        tau_ref = S.put(p_r[S.dep] + K, p_r[S.ind] - E.T @ K)  # (3.17)-(3.18)
        Ginv = [np.linalg.inv(G) for G in Gam] if trial % 2 else [np.eye(10) / 4.0] * S.n
        dm_ref = -np.array([Ginv[i] @ w[i] for i in range(S.n)])
        assert rel_err(tau, tau_ref) < 1e-9
        assert dm.shape == (S.n, 10)
        assert rel_err(dm, dm_ref) < 1e-9


def _pin_with(pm, m_hat):
    """A copy of Pinocchio's model with the inertias of the estimate m_hat."""
    est = pin.Model(pm)
    for i in range(pm.nq):
        est.inertias[i + 1] = pin.Inertia.FromDynamicParameters(m_hat[i])
    return est


@pytest.mark.parametrize("name", CASES)
def test_lemma_3_4(built, name):
    """tau_r = (M11^ E + M12^) nu + (M11^ F + C1^ X) dq2r + G1^ (and the q2 rows), nu = ddq2r - rho s,
    with the Newton-Euler factorization of C built from m_hat; with Christoffel C only when s = 0, rho = 0."""
    S = Setup(built, name, seed=3)
    mismatch = 0.0
    for trial in range(12):
        kr, rho = 2.0, float(S.rng.uniform(0.5, 4))
        ctrl = S.pkg.NewtonEulerController(kr=kr, rho=rho, Kf=1.0, Gamma=1.0)
        q, dq, _, q2d, dq2d, ddq2d, _ = S.state()
        zero = np.zeros(S.nd)
        m_hat = S.pkg.model.PI_NOMINAL.reshape(S.n, 10) * S.rng.uniform(0.5, 1.5, size=(S.n, 10))
        tau_r, _ = ctrl.step(q, dq, zero, q2d, dq2d, ddq2d, zero, m_hat)  # lam = lam_d = 0: K = 0
        q2, dq2 = q[S.ind], dq[S.ind]
        dq2r, ddq2r, qdr, _ = ne_reference_rates(S, q, dq, q2d, dq2d, ddq2d, kr)
        s = dq2 - dq2r
        nu = ddq2r - rho * s
        est = _pin_with(S.pm, m_hat)
        M, C_ch, G = pin_dynamics(est, q, dq)
        E, F, X = S.model.E(q2), S.model.F(q2, dq2), S.X(q2)
        acc = S.put(E @ nu + F @ dq2r, nu)
        # Newton-Euler C(q, dq) v from the recursion at reference velocity v, no acceleration, minus G
        Cv_ne = reference_recursion(est, q, dq, qdr, np.zeros(S.n), m_hat, 0.0)[0] - G
        lemma_ne = M @ acc + Cv_ne + G
        assert rel_err(tau_r, lemma_ne) < 1e-9
        lemma_ch = M @ acc + C_ch @ (X @ dq2r) + G
        mismatch = max(mismatch, rel_err(tau_r, lemma_ch))
        # s = 0 (so v~ = 0 and rho has no effect): both factorizations agree
        on_ref = S.put(E @ dq2r, dq2r)
        tau0, _ = ctrl.step(q, on_ref, zero, q2d, dq2d, ddq2d, zero, m_hat)
        M0, C0, G0 = pin_dynamics(est, q, on_ref)
        dq2r0 = dq2d - kr * (q2 - q2d)
        ddq2r0 = ddq2d - kr * (dq2r0 - dq2d)
        acc0 = S.put(E @ ddq2r0 + S.model.F(q2, dq2r0) @ dq2r0, ddq2r0)
        assert rel_err(tau0, M0 @ acc0 + C0 @ on_ref + G0) < 1e-9
    assert mismatch > 1e-6, "with s != 0 the Christoffel form should differ from the recursion"


@pytest.mark.parametrize("name", CASES)
def test_power_identity(built, name):
    """sum_i m~_i' w_i = s' X' p_r(m~) for any m~ (Gamma = I, lam = lam_d = 0)."""
    S = Setup(built, name, seed=4)
    for _ in range(10):
        ctrl = S.pkg.NewtonEulerController(kr=3.0, rho=float(S.rng.uniform(0.5, 4)), Kf=1.0, Gamma=1.0)
        q, dq, _, q2d, dq2d, ddq2d, _ = S.state()
        zero = np.zeros(S.nd)
        m_t = S.rng.normal(size=(S.n, 10))
        p_r, dm = ctrl.step(q, dq, zero, q2d, dq2d, ddq2d, zero, m_t)
        w = -dm
        q2, dq2 = q[S.ind], dq[S.ind]
        s = dq2 - (dq2d - 3.0 * (q2 - q2d))
        lhs = float(np.sum(m_t * w))
        rhs = float(s @ (S.X(q2).T @ p_r))
        assert abs(lhs - rhs) <= 1e-9 * max(1.0, abs(rhs), np.abs(m_t * w).sum())


@pytest.mark.parametrize("name", CASES)
def test_newton_euler_on_trajectory_is_rnea(built, name):
    """True parameters, q on the desired trajectory: tau = rnea(q, dq, qdd_r) + [K; -E'K]."""
    S = Setup(built, name, seed=5)
    ctrl = S.pkg.NewtonEulerController()  # on the trajectory s = 0, so v~ = 0 and rho has no effect
    md = S.model
    for _ in range(10):
        t = S.rng.uniform(0, md.DURATION)
        q2d, dq2d, ddq2d, lam_d = md.desired(t)
        E, F = md.E(q2d), md.F(q2d, dq2d)
        q, dq = S.put(md.omega(q2d), q2d), S.put(E @ dq2d, dq2d)
        lam = lam_d + S.rng.normal(size=S.nd)
        tau, _ = ctrl.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, md.PI_NOMINAL.reshape(S.n, 10))
        qdd = S.put(E @ ddq2d + F @ dq2d, ddq2d)
        K = ctrl.Kf @ (lam - lam_d) - lam
        ref = pin.rnea(S.pm, S.pm.createData(), q, dq, qdd) + S.put(K, -E.T @ K)
        assert rel_err(tau, ref) < 1e-9


@pytest.mark.parametrize("name", CASES)
def test_lyapunov_derivative_pointwise(built, name):
    """Along the closed loop on the true plant, at random states and estimates:
    Lagrange dV/dt = -s'Kv s - kr q2~'Kp q2~ (3.9); Newton-Euler dV/dt = -rho s'Mbar s (Thm 3.5)."""
    S = Setup(built, name, seed=6)
    md = S.model
    th_true = np.concatenate(md.theta_from_pi(md.PI_NOMINAL))
    m_true = md.PI_NOMINAL.reshape(S.n, 10)
    for _ in range(10):
        q, dq, lam, q2d, dq2d, ddq2d, lam_d = S.state()
        q2, dq2 = q[S.ind], dq[S.ind]
        Mb, Cb, Gb = md.Mbar(q2), md.Cbar(q2, dq2), md.Gbar(q2)
        dMb = Cb + Cb.T  # exact for the Christoffel factorization
        X = S.X(q2)
        g = S.gains()
        q2t = q2 - q2d
        s = dq2 - (dq2d - g["kr"] * q2t)

        def ds(tau, kr):
            ddq2 = np.linalg.solve(Mb, X.T @ tau - Cb @ dq2 - Gb)  # (2.6)
            return ddq2 - (ddq2d - kr * (dq2 - dq2d))

        p = th_true.size
        Gamma = spd(S.rng, p, 5)
        lag = S.pkg.LagrangeController(Gamma=Gamma, **g)
        theta = th_true + S.rng.normal(size=p)
        tau, dth = lag.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, theta)
        dV = s @ Mb @ ds(tau, g["kr"]) + s @ dMb @ s / 2 + q2t @ g["Kp"] @ (dq2 - dq2d) \
            + (theta - th_true) @ Gamma @ dth
        claim = -s @ g["Kv"] @ s - g["kr"] * q2t @ g["Kp"] @ q2t
        assert abs(dV - claim) <= 1e-8 * max(1.0, abs(claim))

        rho = float(S.rng.uniform(0.5, 5))
        ne = S.pkg.NewtonEulerController(kr=g["kr"], rho=rho, Kf=g["Kf"], Gamma=2.0)
        m_hat = m_true + S.rng.normal(size=m_true.shape)
        tau, dm = ne.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, m_hat)
        dV = s @ Mb @ ds(tau, g["kr"]) + s @ dMb @ s / 2 + 2.0 * np.sum((m_hat - m_true) * dm)
        claim = -rho * s @ Mb @ s
        assert abs(dV - claim) <= 1e-8 * max(1.0, abs(claim))


@pytest.mark.parametrize("name", ["planar3", "planar3_full"])  # diagonal and full gains.structure
def test_gains_are_validated(built, name):
    _, pkg = built(name)
    for bad, why in ((dict(kr=-1.0), "gain kr must be a positive scalar, got -1.0"),
                     (dict(Kv=[1.0, -2.0]), "gain Kv must be positive definite"),
                     (dict(Kp=[[1.0, 2.0], [2.0, 1.0]]), "gain Kp must be positive definite"),
                     (dict(Kf=0.0), "gain Kf must be positive definite"),
                     (dict(Gamma=[1.0, 2.0]), r"Gamma of shape \(2,\) does not fit"),
                     (dict(Kv=np.ones((3, 3))), r"gain Kv must be .* got shape \(3, 3\)")):
        with pytest.raises(ValueError, match=why):
            pkg.LagrangeController(**bad)
    with pytest.raises(ValueError, match="gain rho must be a positive scalar"):
        pkg.NewtonEulerController(rho=-1.0)
    with pytest.raises(ValueError, match="backend must be 'python' or 'c', got 'fortran'"):
        pkg.LagrangeController(backend="fortran")


def _gamma_inv_is(ctrl, value):
    """Every block of the public Gamma_inv (blocks, size, size) is value * I."""
    blocks = np.asarray(ctrl.Gamma_inv)
    return np.allclose(blocks, value * np.eye(blocks.shape[1]))


def test_constructors_take_interface_order_positionally(built):
    """The constructors' order (README.md, "The generated package `generated/<name>/`"):
    LagrangeController(kr, Kv, Kp, Kf, Gamma), TableController(kr, Kv, Kp, Kf,
    Gamma, sigma, table), NewtonEulerController(kr, rho, Kf, Gamma)."""
    _, pkg = built("planar3")
    lag = pkg.LagrangeController(3.0, 21.0, 101.0, 2.5, 7.0)
    assert (lag.kr, lag.Kv[0, 0], lag.Kp[0, 0], lag.Kf[0, 0]) == (3.0, 21.0, 101.0, 2.5)
    assert _gamma_inv_is(lag, 1 / 7.0)
    tab = pkg.TableController(3.0, 21.0, 101.0, 2.5, 7.0, 0.25)
    assert tab.sigma == 0.25 and _gamma_inv_is(tab, 1 / 7.0)
    ne = pkg.NewtonEulerController(3.0, 4.0, 2.5, 7.0)
    assert (ne.kr, ne.rho, ne.Kf[0, 0]) == (3.0, 4.0, 2.5) and _gamma_inv_is(ne, 1 / 7.0)
