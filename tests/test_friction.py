"""Joint friction and rotor inertia (docs/theory.md, "Friction and rotor inertia"): the
regressors against Pinocchio (armature in the model, Fv dq + Fc sgn(dq) added), the
Newton-Euler identities with the per-joint terms, C against Python, the closed loop with
friction in the plant, robot.yaml / URDF input, and no trace when the values are zero."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import yaml

from helpers import EXAMPLES, ROOT, rel_err, run_cli, write_variant

EXAMPLE = ROOT / "examples" / "planar3_friction.yaml"
WALL = ROOT / "examples" / "planar3_wall.yaml"
PANDA = ROOT / "examples" / "panda" / "panda.yaml"
PLANAR3 = EXAMPLES["planar3"]
#: the wall robot (a surface constraint) with friction on every joint and the exact sign
WALL_FRICTION = """
joints:
  q1: {viscous: 0.7, coulomb: 1.2, armature: 0.04}
  q2: {viscous: 0.4, coulomb: 0.9}
  q3: {coulomb: 0.6, armature: 0.02}
"""


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """name -> (Build, package): the shipped example (explicit Omega, smoothed Coulomb) and
    the wall robot with friction (surface, exact sign)."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot

    tmp = tmp_path_factory.mktemp("friction")
    mp = pytest.MonkeyPatch()
    sources = {"planar3_friction": EXAMPLE,
               "wall_friction": write_variant(tmp, WALL, yaml.safe_load(WALL_FRICTION), name="wall_friction"),
               "ur6_friction": ROOT / "examples" / "ur6" / "ur6_friction.yaml"}
    cache = {}

    def get(name):
        if name not in cache:
            b = build(load_robot(sources[name]))
            write_atomically(b.files, tmp / "out" / b.spec.name)
            cache[name] = (b, load(tmp / "out" / b.spec.name))
        return cache[name]

    yield get
    mp.undo()


NAMES = ("planar3_friction", "wall_friction")
#: the same with the shipped 6R example (UR-class values)
WITH_UR6 = NAMES + ("ur6_friction",)


# ---- helpers: states on the constraint and the Pinocchio truth --------------------------
class Robot:
    def __init__(self, robots, name, seed=0):
        self.b, self.pkg = robots(name)
        self.md = self.pkg.model
        self.spec = self.b.spec
        self.surface = self.md.CONSTRAINT == "surface"
        self.n, self.m = self.md.N_JOINTS, self.md.N_INDEPENDENT
        self.dep, self.ind = list(self.md.DEPENDENT), list(self.md.INDEPENDENT)
        self.rng = np.random.default_rng(seed)
        self.eps = float(self.md.COULOMB_SMOOTHING)
        if self.surface:
            q = np.zeros(self.n)
            q[self.ind] = self.md.desired(0.0)[0]
            q[self.dep] = self.md.GUESS
            self.seed_q = self.md.project(q)

    def put(self, x1, x2):
        x = np.zeros(self.n)
        x[self.dep], x[self.ind] = x1, x2
        return x

    def config(self, spread=0.05):
        """(config the model functions take, full q) near the desired trajectory."""
        while True:
            if self.surface:
                t = self.rng.uniform(0.0, 0.3)
                q = self.seed_q.copy()
                q[self.ind] = self.md.desired(t)[0] + self.rng.normal(scale=spread, size=self.m)
                q = self.md.project(q)
                return q, q
            t = self.rng.uniform(0.0, self.md.DURATION)
            q2 = self.md.desired(t)[0] + self.rng.normal(scale=spread, size=self.m)
            try:
                q1 = self.md.omega(q2)
            except ValueError:
                continue
            if np.all(np.isfinite(q1)):
                return q2, self.put(q1, q2)

    def X(self, c):
        X = np.zeros((self.n, self.m))
        X[self.dep], X[self.ind] = self.md.E(c), np.eye(self.m)
        return X

    def coulomb(self, dq):
        return np.tanh(dq / self.eps) if self.eps > 0 else np.sign(dq)

    def truth(self, pi, friction):
        """Pinocchio's model of the chain with inertias pi and the armature of ``friction``."""
        from ahcgen.description.pinocchio_model import to_pinocchio

        pm = to_pinocchio(self.spec)
        for i in range(self.n):
            pm.inertias[i + 1] = pin.Inertia.FromDynamicParameters(pi[10 * i:10 * i + 10])
        pm.armature = np.asarray(friction, dtype=float)[:, 2].copy()
        return pm

    def random_parameters(self):
        """Random (not physical) pi and a random friction table on the adapted entries."""
        pi = self.md.PI_NOMINAL * self.rng.uniform(0.5, 1.5, size=10 * self.n)
        f = np.zeros((self.n, 3))
        for j, k in self.md.FRICTION_COLUMNS:
            f[j, k] = self.rng.uniform(0.1, 2.0)
        return pi, f


# ---- the regressors ------------------------------------------------------------------------
@pytest.mark.parametrize("name", WITH_UR6)
def test_regressors_equal_pinocchio_with_armature_and_friction(robots, name):
    """w1 theta1 + w2 theta2 = rnea (with armature) + Fv dq + Fc sgn(dq) at v = dq2, u = ddq2,
    and the Slotine-Li form (M + Ia) a + C v + G + Fv v + Fc sgn(dq) for any v, u; for the
    nominal and for random parameters (theta_from_pi(pi, friction))."""
    R = Robot(robots, name, seed=1)
    md = R.md
    cases = [(md.PI_NOMINAL, md.FRICTION_NOMINAL, False)] + [(*R.random_parameters(), True) for _ in range(3)]
    for pi, fric, explicit in cases:
        pm = R.truth(pi, fric)
        d = pm.createData()
        th1, th2 = md.theta_from_pi(pi, fric) if explicit else md.theta_from_pi(pi)
        for _ in range(6):
            c, q = R.config()
            dq2, v, u = R.rng.normal(size=(3, R.m))
            X = R.X(c)
            F = md.F(c, dq2)
            dq = X @ dq2
            a_true = X @ u + R.put(F @ dq2, np.zeros(R.m))
            tau = pin.rnea(pm, d, q, dq, a_true) + fric[:, 0] * dq + fric[:, 1] * R.coulomb(dq)
            assert rel_err(md.w1(c, dq2, dq2, u) @ th1, tau[R.dep]) < 1e-9
            assert rel_err(md.w2(c, dq2, dq2, u) @ th2, tau[R.ind]) < 1e-9
            M = pin.crba(pm, d, q)
            M = np.triu(M) + np.triu(M, 1).T  # armature included
            C = pin.computeCoriolisMatrix(pm, d, q, dq)
            G = pin.computeGeneralizedGravity(pm, d, q)
            vf, af = X @ v, X @ u + R.put(F @ v, np.zeros(R.m))
            h = M @ af + C @ vf + G + fric[:, 0] * vf + fric[:, 1] * R.coulomb(dq)
            assert rel_err(md.w1(c, dq2, v, u) @ th1, h[R.dep]) < 1e-9
            assert rel_err(md.w2(c, dq2, v, u) @ th2, h[R.ind]) < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_reduced_inertia_includes_the_armature(robots, name):
    """Mbar = X'(M + Ia)X and Cbar = X'(M + Ia)[F; 0] + X' C X (Pinocchio with armature)."""
    R = Robot(robots, name, seed=2)
    md = R.md
    pm = R.truth(md.PI_NOMINAL, md.FRICTION_NOMINAL)
    assert np.any(pm.armature > 0)
    d = pm.createData()
    for _ in range(6):
        c, q = R.config()
        dq2 = R.rng.normal(size=R.m)
        X = R.X(c)
        dX = np.zeros_like(X)
        dX[R.dep] = md.F(c, dq2)
        M = pin.crba(pm, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(pm, d, q, X @ dq2)
        assert rel_err(md.Mbar(c), X.T @ M @ X) < 1e-9
        assert rel_err(md.Cbar(c, dq2), X.T @ M @ dX + X.T @ C @ X) < 1e-9
        qf = R.put(q[R.dep], q[R.ind])
        assert rel_err(md.M(qf), M) < 1e-9


# ---- the Newton-Euler controller's per-joint terms -----------------------------------------
def ne_rates(R, q, dq, q2d, dq2d, ddq2d, kr):
    c = q if R.surface else q[R.ind]
    dq2 = dq[R.ind]
    E, F = R.md.E(c), R.md.F(c, dq2)
    dq2r = dq2d - kr * (q[R.ind] - q2d)
    ddq2r = ddq2d - kr * (dq2 - dq2d)
    return c, dq2r, ddq2r, R.put(E @ dq2r, dq2r), R.put(E @ ddq2r + F @ dq2r, ddq2r)


def ne_state(R):
    c, q = R.config()
    t = R.rng.uniform(0.0, 0.3 if R.surface else R.md.DURATION)
    q2d, dq2d, ddq2d, _ = R.md.desired(t)
    dq2 = dq2d + R.rng.normal(scale=0.3, size=R.m)
    return c, q, R.X(c) @ dq2, q2d, dq2d, ddq2d


@pytest.mark.parametrize("name", WITH_UR6)
def test_newton_euler_lemma_3_4_with_friction(robots, name):
    """tau_r = (M^ + Ia^) acc + C_ne^ qdr + G^ + Fv^ qdr + Fc^ sgn(dq), acc = X nu + [F dq2r; 0],
    nu = ddq2r - rho s (Lemma 3.4 with the rotor inertia in M); C_ne^ qdr from the reference
    recursion of tests/test_controllers.py at zero acceleration, without armature."""
    from test_controllers import reference_recursion

    R = Robot(robots, name, seed=3)
    md, zero = R.md, np.zeros(R.n - R.m)
    for _ in range(8):
        kr, rho = 2.0, float(R.rng.uniform(0.5, 4))
        ctrl = R.pkg.NewtonEulerController(kr=kr, rho=rho, Kf=1.0, Gamma=1.0)
        assert ctrl.Gamma_inv.shape == (R.n, 13, 13)
        c, q, dq, q2d, dq2d, ddq2d = ne_state(R)
        pi, fric = R.random_parameters()
        m_hat = np.hstack([pi.reshape(R.n, 10), fric])
        tau_r, _ = ctrl.step(q, dq, zero, q2d, dq2d, ddq2d, zero, m_hat)
        c, dq2r, ddq2r, qdr, _ = ne_rates(R, q, dq, q2d, dq2d, ddq2d, kr)
        s = dq[R.ind] - dq2r
        nu = ddq2r - rho * s
        est = R.truth(pi, fric)
        d = est.createData()
        M = pin.crba(est, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        G = pin.computeGeneralizedGravity(est, d, q)
        rigid = R.truth(pi, np.zeros((R.n, 3)))
        Cv = reference_recursion(rigid, q, dq, qdr, np.zeros(R.n), pi.reshape(R.n, 10), 0.0)[0] - G
        acc = R.X(c) @ nu + R.put(md.F(c, dq[R.ind]) @ dq2r, np.zeros(R.m))
        want = M @ acc + Cv + G + fric[:, 0] * qdr + fric[:, 1] * R.coulomb(dq)
        assert rel_err(tau_r, want) < 1e-9


@pytest.mark.parametrize("name", WITH_UR6)
def test_newton_euler_power_identity_with_friction(robots, name):
    """sum_i m~_i' w_i = s' X' p_r(m~) for any m~ (n x 13, friction entries included), and
    the entries of kinds without a column have rate 0."""
    R = Robot(robots, name, seed=4)
    zero = np.zeros(R.n - R.m)
    adapted = np.zeros((R.n, 13), dtype=bool)
    adapted[:, :10] = True
    for j, k in R.md.FRICTION_COLUMNS:
        adapted[j, 10 + k] = True
    for _ in range(8):
        ctrl = R.pkg.NewtonEulerController(kr=3.0, rho=float(R.rng.uniform(0.5, 4)), Kf=1.0, Gamma=1.0)
        c, q, dq, q2d, dq2d, ddq2d = ne_state(R)
        m_t = R.rng.normal(size=(R.n, 13))
        p_r, dm = ctrl.step(q, dq, zero, q2d, dq2d, ddq2d, zero, m_t)
        w = -dm
        s = dq[R.ind] - (dq2d - 3.0 * (q[R.ind] - q2d))
        lhs = float(np.sum(m_t * w))
        rhs = float(s @ (R.X(c).T @ p_r))
        assert abs(lhs - rhs) <= 1e-9 * max(1.0, abs(rhs), np.abs(m_t * w).sum())
        assert np.all(w[~adapted] == 0.0)
        assert np.any(w[:, 10:][adapted[:, 10:]] != 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_lyapunov_derivative_pointwise_with_friction(robots, name):
    """On the plant with friction (Mbar, Cbar with armature, X'(Fv dq + Fc sgn dq) added),
    Lagrange: dV/dt = -s'Kv s - kr q2~'Kp q2~ - s'X'Fv X s; Newton-Euler: dV/dt = -rho s'Mbar s
    - s'X'Fv X s: the viscous term only adds damping, Coulomb cancels exactly."""
    R = Robot(robots, name, seed=5)
    md = R.md
    fric = md.FRICTION_NOMINAL
    th_true = np.concatenate(md.theta_from_pi(md.PI_NOMINAL))
    m_true = np.hstack([md.PI_NOMINAL.reshape(R.n, 10), fric])
    for _ in range(8):
        c, q, dq, q2d, dq2d, ddq2d = ne_state(R)
        _, lam_d = None, md.desired(0.0)[3]
        lam = lam_d + R.rng.normal(size=R.n - R.m)
        q2, dq2 = q[R.ind], dq[R.ind]
        Mb, Cb, Gb, X = md.Mbar(c), md.Cbar(c, dq2), md.Gbar(c), R.X(c)
        dMb = Cb + Cb.T
        tf = fric[:, 0] * dq + fric[:, 1] * R.coulomb(dq)
        kr = 2.5
        q2t = q2 - q2d
        s = dq2 - (dq2d - kr * q2t)
        damping = s @ X.T @ np.diag(fric[:, 0]) @ X @ s

        def ds(tau):
            ddq2 = np.linalg.solve(Mb, X.T @ (tau - tf) - Cb @ dq2 - Gb)  # (2.6) with friction
            return ddq2 - (ddq2d - kr * (dq2 - dq2d))

        Kv, Kp = np.diag([15.0, 25.0]), np.diag([80.0, 60.0])
        lag = R.pkg.LagrangeController(kr=kr, Kv=Kv, Kp=Kp, Kf=2.0, Gamma=3.0)
        theta = th_true + R.rng.normal(size=th_true.size)
        tau, dth = lag.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, theta)
        dV = s @ Mb @ ds(tau) + s @ dMb @ s / 2 + q2t @ Kp @ (dq2 - dq2d) + 3.0 * (theta - th_true) @ dth
        claim = -s @ Kv @ s - kr * q2t @ Kp @ q2t - damping
        assert abs(dV - claim) <= 1e-8 * max(1.0, abs(claim))

        rho = float(R.rng.uniform(0.5, 5))
        ne = R.pkg.NewtonEulerController(kr=kr, rho=rho, Kf=2.0, Gamma=2.0)
        m_hat = m_true + R.rng.normal(size=m_true.shape)
        tau, dm = ne.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, m_hat)
        dV = s @ Mb @ ds(tau) + s @ dMb @ s / 2 + 2.0 * np.sum((m_hat - m_true) * dm)
        claim = -rho * s @ Mb @ s - damping
        assert abs(dV - claim) <= 1e-8 * max(1.0, abs(claim))


def test_table_controller_reads_coulomb_on_the_measured_velocity(robots):
    """The table's rows hold the desired-trajectory regressor; the Coulomb columns are
    evaluated on line at the measured velocity, so at the desired state with v = dq2 the
    table controller's torque equals the Lagrange controller's."""
    R = Robot(robots, "planar3_friction", seed=6)
    md = R.md
    table = R.pkg.load_table()
    th = np.concatenate(md.theta_from_pi(md.PI_NOMINAL))
    gains = dict(kr=3.0, Kv=10.0, Kp=50.0, Kf=2.0, Gamma=1.0)
    tab, lag = R.pkg.TableController(sigma=1.0, **gains), R.pkg.LagrangeController(**gains)
    for k in R.rng.integers(0, len(table.t), size=8):
        q2d, dq2d, ddq2d, lam_d = (np.asarray(x) for x in (table.q2d[k], table.dq2d[k], table.ddq2d[k], table.lam_d[k]))
        q, dq = R.put(md.omega(q2d), q2d), R.put(md.E(q2d) @ dq2d, dq2d)
        lam = lam_d + 0.1
        t1, d1 = tab.step(int(k), q, dq, lam, th)
        t2, d2 = lag.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, th)
        assert rel_err(t1, t2) < 1e-9 and rel_err(d1, d2) < 1e-9
        # off the trajectory the measured velocity's sign enters: flip dq2 (the table's sign is dq2d's)
        dq_f = R.put(md.E(q2d) @ -dq2d, -dq2d)
        t3, _ = tab.step(int(k), q, dq_f, lam, th)
        W1, W2 = np.asarray(table.W1[k]), np.asarray(table.W2[k])
        cols = [i for i, col in enumerate(md.BASE_COLUMNS2) if col >= 10 * R.n
                and md.FRICTION_COLUMNS[col - 10 * R.n][1] == 1]
        assert cols, "the example adapts Coulomb friction of an independent joint"
        W2m = W2.copy()
        W2m[:, cols] = -W2[:, cols]
        s = -dq2d - dq2d  # q2~ = 0: s = dq2 - dq2d
        K = 2.0 * (lam - lam_d) - lam
        E = md.E(q2d)
        tau2 = W2m @ th[md.N_THETA1:] - E.T @ K - 10.0 * s
        assert rel_err(t3[R.ind], tau2) < 1e-9
        assert W1.shape[1] == md.N_THETA1


# ---- C against Python ---------------------------------------------------------------------
@pytest.mark.skipif(__import__("shutil").which("gcc") is None, reason="gcc not installed")
@pytest.mark.parametrize("name", NAMES)
def test_c_equals_python_with_friction(robots, name):
    R = Robot(robots, name, seed=7)
    md = R.md
    p = md.N_THETA1 + md.N_THETA2
    n_ticks = len(R.pkg.load_table().t)
    for cname in ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController"):
        cls = getattr(R.pkg, cname)
        py, cc = cls(backend="python"), cls(backend="c")
        for _ in range(8):
            c, q, dq, q2d, dq2d, ddq2d = ne_state(R)
            dq = dq + R.rng.normal(scale=0.1, size=R.n)
            lam_d = md.desired(0.0)[3]
            lam = lam_d + R.rng.normal(size=R.n - R.m)
            if cname == "TableController":
                args = (int(R.rng.integers(0, n_ticks)), q, dq, lam, R.rng.normal(scale=3, size=p))
            elif cname == "NewtonEulerController":
                args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, R.rng.normal(scale=3, size=(R.n, 13)))
            else:
                args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, R.rng.normal(scale=3, size=p))
            for x, y in zip(cc.step(*args), py.step(*args)):
                assert np.shape(x) == np.shape(y)
                assert rel_err(x, y) <= 1e-12, cname


# ---- the closed loop ------------------------------------------------------------------------
@pytest.mark.parametrize("controller", ["lagrange", "table", "newton-euler"])
def test_closed_loop_with_friction_converges_from_half_the_friction(robots, controller):
    """Friction and rotor inertia in the plant, every parameter (inertial and friction) at
    0.5 x nominal at t = 0: |q2~| falls below 2 % of its initial value in 4 s (measured
    0.37 %, 0.32 %, 0.61 % for Lagrange, table, Newton-Euler)."""
    from ahcgen.simulate import Options, simulate

    b, pkg = robots("planar3_friction")
    opts = Options(controller=controller, duration=4.0, param_scale=0.5, backend="c")
    s = simulate(b.spec, pkg, opts, progress=False, identifiable=False).summary
    assert s["complete"]
    assert s["q2_err"]["final_over_initial"] < 0.02, s["q2_err"]
    assert s["residual_2_3"]["relative"] < 1e-12  # the plant satisfies the model with friction
    # smoothed Coulomb friction: V never rises beyond the sample-and-hold bound (docs/theory.md section 10)
    assert s["V"]["ticks_rising_beyond_tolerance"] == 0, s["V"]


def test_plant_residual_includes_friction(robots):
    """The plant's (2.3) check is rnea (with armature) + Fv dq + Fc sgn(dq): zero friction
    in a copy of the plant gives a residual of the size of the friction torque."""
    from ahcgen.simulate.plant import Plant

    b, pkg = robots("wall_friction")
    plant = Plant(b.spec, pkg.model)
    R = Robot(robots, "wall_friction", seed=8)
    q2 = R.config()[1][R.ind]
    dq2 = np.array([0.4, -0.3])
    tau = R.rng.normal(size=R.n)
    st = plant.evaluate(q2, dq2, tau)
    assert np.abs(plant.residual(st, tau, st.lam)).max() < 1e-10
    fric = b.spec.friction_nominal()
    assert rel_err(plant.friction(st.dq), fric[:, 0] * st.dq + fric[:, 1] * np.sign(st.dq)) == 0.0
    assert np.abs(st.dq).min() > 0 and np.abs(plant.friction(st.dq)).max() > 0.1


# ---- input ----------------------------------------------------------------------------------
def test_urdf_dynamics_are_the_nominal_friction(tmp_path):
    """<dynamics damping friction> -> viscous, coulomb (Pinocchio's reading of the URDF);
    robot.yaml joints: overrides per key; friction.from_urdf: false ignores them."""
    from ahcgen.description.load import load_robot

    keep_urdf = {"friction": None}  # the shipped panda.yaml opts out; read the URDF's values here
    spec = load_robot(write_variant(tmp_path, PANDA, keep_urdf, name="panda_urdf"))
    pm = pin.buildModelFromUrdf(str(PANDA.parent / "panda.urdf"))
    idx = [pm.joints[pm.getJointId(nm)].idx_v for nm in spec.joint_names]
    f = spec.friction_nominal()
    assert np.array_equal(f[:, 0], pm.damping[idx]) and np.array_equal(f[:, 1], pm.friction[idx])
    assert np.all(f[:, 2] == 0) and np.any(f[:, :2] > 0)
    over = write_variant(tmp_path, PANDA, {**keep_urdf, "joints": {"panda_joint2": {"coulomb": 3, "armature": 0.2}}},
                         name="panda_over")
    g = load_robot(over).friction_nominal()
    assert g[1].tolist() == [f[1, 0], 3.0, 0.2] and np.array_equal(np.delete(g, 1, 0), np.delete(f, 1, 0))
    assert not load_robot(PANDA).friction_nominal().any()  # friction: {from_urdf: false}


BAD = {
    "negative viscous": ("joints:\n  q1: {viscous: -0.1}\n", "joints.q1.viscous"),
    "unknown joint": ("joints:\n  q9: {viscous: 0.1}\n", "joints.q9"),
    "unknown kind": ("joints:\n  q1: {damping: 0.1}\n", "joints.q1.damping"),
    "not a number": ("joints:\n  q1: {coulomb: lots}\n", "joints.q1.coulomb"),
    "too large": ("joints:\n  q1: {armature: 1e9}\n", "joints.q1.armature"),
    "smoothing range": ("friction: {coulomb_smoothing: 1e6}\n", "friction.coulomb_smoothing"),
    "negative smoothing": ("friction: {coulomb_smoothing: -1}\n", "friction.coulomb_smoothing"),
    "columns": ("friction: {columns: some}\n", "friction.columns"),
    "from_urdf": ("friction: {from_urdf: 1}\n", "friction.from_urdf"),
    "unknown friction key": ("friction: {eps: 0.1}\n", "friction.eps"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_friction_input_names_file_and_key(tmp_path, case):
    from ahcgen.description.load import load_robot
    from ahcgen.errors import InputError

    extra, key = BAD[case]
    path = write_variant(tmp_path, PLANAR3, yaml.safe_load(extra), name="bad")
    with pytest.raises(InputError) as exc:
        load_robot(path)
    assert exc.value.file == str(path) and exc.value.key == key, str(exc.value)


def test_bad_friction_input_on_the_cli_is_one_line_exit_2(tmp_path):
    extra, key = BAD["negative viscous"]
    path = write_variant(tmp_path, PLANAR3, yaml.safe_load(extra), name="bad")
    out = tmp_path / "out"
    r = run_cli("build", path, "-o", out, cwd=ROOT, in_process=False)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and key in lines[0], lines
    assert not out.exists()


def test_negative_urdf_damping_is_refused(tmp_path):
    from ahcgen.description.load import load_robot
    from ahcgen.errors import InputError

    path = write_variant(tmp_path, PANDA, name="panda_bad")
    urdf = tmp_path / "panda.urdf"
    urdf.write_text(urdf.read_text().replace('damping="0.5" friction="0.8"', 'damping="-0.5" friction="0.8"', 1))
    with pytest.raises(InputError) as exc:
        load_robot(path)
    assert "kinematics.urdf.file" in str(exc.value) and "negative" in str(exc.value)


def test_zero_friction_derives_the_rigid_model_byte_for_byte(tmp_path):
    """joints: with every value 0 gives no column: the generated files equal those of the
    robot without the key (up to the input hash, which covers the yaml's bytes)."""
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    src = PLANAR3
    zero = write_variant(tmp_path, src, {"joints": {"q1": {"viscous": 0, "coulomb": 0.0, "armature": 0}}}, name="planar3")
    a, b = load_robot(src), load_robot(zero)
    assert b.friction_columns() == ()
    fa, fb = build(a).files, build(b).files
    assert set(fa) == set(fb)
    for rel in fa:
        if rel.endswith("table.bin") or rel == "manifest.json":  # the manifest hashes the others
            continue
        assert fa[rel].replace(a.input_hash.encode(), b"H") == fb[rel].replace(b.input_hash.encode(), b"H"), rel


def test_all_columns_adapt_from_zero(tmp_path):
    """friction.columns: all gives every joint all three columns, even at nominal 0."""
    from ahcgen.description.load import load_robot

    spec = load_robot(write_variant(tmp_path, PLANAR3, {"friction": {"columns": "all"}}, name="p3all"))
    assert spec.friction_columns() == tuple((j, k) for j in range(3) for k in range(3))


def test_mujoco_plant_model_carries_armature_and_damping(robots):
    """The MuJoCo plant's MJCF: M(q) with the armature equals the generated M (which includes
    it), the passive force is -Fv dq, and the dry friction loss is Fc per joint."""
    mujoco = pytest.importorskip("mujoco")
    from ahcgen.simulate.mujoco_model import full_mass_matrix, mjcf_from_spec

    b, pkg = robots("wall_friction")
    mj = mujoco.MjModel.from_xml_string(mjcf_from_spec(b.spec))
    d = mujoco.MjData(mj)
    fric = b.spec.friction_nominal()
    assert np.array_equal(mj.dof_frictionloss, fric[:, 1]) and np.array_equal(mj.dof_armature, fric[:, 2])
    rng = np.random.default_rng(9)
    for _ in range(4):
        d.qpos[:] = rng.uniform(-1, 1, size=mj.nq)
        d.qvel[:] = rng.normal(size=mj.nv)
        mujoco.mj_forward(mj, d)
        M = full_mass_matrix(mj, d)
        assert rel_err(M, pkg.model.M(d.qpos.copy())) < 1e-9
        assert rel_err(d.qfrc_passive, -fric[:, 0] * d.qvel) < 1e-12


def test_param_scale_scales_the_friction_estimate(robots):
    """simulate's initial estimate: param_scale x (pi and friction), for both estimate kinds."""
    from ahcgen.simulate.adapter import ControllerAdapter
    from ahcgen.simulate.setup import Options

    _, pkg = robots("planar3_friction")
    md = pkg.model
    lag = ControllerAdapter(pkg, Options(controller="lagrange", param_scale=0.5))
    want = np.concatenate(md.theta_from_pi(0.5 * md.PI_NOMINAL, 0.5 * md.FRICTION_NOMINAL))
    assert rel_err(lag.initial, want) == 0.0
    assert rel_err(lag.true, np.concatenate(md.theta_from_pi(md.PI_NOMINAL))) == 0.0
    ne = ControllerAdapter(pkg, Options(controller="newton-euler", param_scale=0.5))
    m = ne.initial.reshape(md.N_JOINTS, 13)
    assert rel_err(m[:, :10].ravel(), 0.5 * md.PI_NOMINAL) == 0.0
    assert rel_err(m[:, 10:], 0.5 * md.FRICTION_NOMINAL) == 0.0


def test_rigid_models_still_take_a_friction_argument(built):
    """README.md, "Joint friction and rotor inertia": every model has FRICTION_NOMINAL (n, 3)
    and theta_from_pi(pi, friction);
    a model built without friction columns has zeros there, accepts zero friction, and
    refuses a nonzero one (it has no column to put it in) instead of dropping it."""
    _, pkg = built("planar3")
    md = pkg.model
    assert md.FRICTION_NOMINAL.shape == (md.N_JOINTS, 3) and not md.FRICTION_NOMINAL.any()
    assert md.FRICTION_COLUMNS == ()
    pi = np.asarray(md.PI_NOMINAL)
    for a, b in zip(md.theta_from_pi(pi), md.theta_from_pi(pi, np.zeros((md.N_JOINTS, 3)))):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="without friction columns"):
        md.theta_from_pi(pi, np.ones((md.N_JOINTS, 3)))


# ---- friction faster than the tick in the simulated plant ---------------------------------------
def test_substeps_keep_each_rk4_step_within_the_friction_rate():
    """integrator.substeps: one step without friction or for slow friction, else the fewest
    steps with h / k times the rate at most RK4_DAMPING, capped."""
    from ahcgen.simulate.integrator import MAX_SUBSTEPS, RK4_DAMPING, substeps

    h = 1e-3
    assert substeps(0.0, h) == 1 and substeps(float("nan"), h) == 1 and substeps(999.0, h) == 1
    for rate in (1000.0, 1001.0, 3596.5, 7.1e4):
        k = substeps(rate, h)
        assert h / k * rate <= RK4_DAMPING < h / (k - 1) * rate if k > 1 else h * rate <= RK4_DAMPING
    assert substeps(1e12, h) == MAX_SUBSTEPS


@pytest.mark.slow
def test_friction_faster_than_the_tick_is_integrated_not_diverged(tmp_path, monkeypatch):
    """A URDF's damping on a light joint can damp it far faster than the 1 ms tick (the
    xArm7's wrist: h Fv / M of about 70), where one RK4 step per tick diverges on the
    friction alone.  planar3_friction with q3's viscous friction 1500 N m s/rad (h x rate =
    3.6 > 2.79): the plant's damping rate equals the one read off finite differences of its
    ddq2 in dq2 at rest, the tick takes 4 RK4 steps, and the closed loop runs; forced to one
    step per tick it diverges within a few ticks."""
    from ahcgen import load
    from ahcgen.build import build, write_build
    from ahcgen.description.load import load_robot
    from ahcgen.simulate import Options, SimulationFailure, simulate
    from ahcgen.simulate import integrator
    from ahcgen.simulate.plant import Plant

    stiff = {"joints": {"q3": {"viscous": 1500.0, "coulomb": 0.5, "armature": 0.01}}}
    b = build(load_robot(write_variant(tmp_path, EXAMPLE, stiff, name="stiff_friction")))
    write_build(b, tmp_path / "out" / "stiff_friction")
    pkg = load(tmp_path / "out" / "stiff_friction")
    plant = Plant(b.spec, pkg.model)
    q2, zero, tau = pkg.model.desired(0.0)[0], np.zeros(b.spec.m), np.zeros(b.spec.n)
    rate = plant.damping_rate(plant.evaluate(q2, zero, tau))
    J = np.zeros((b.spec.m, b.spec.m))
    for j in range(b.spec.m):  # d ddq2 / d dq2 at dq2 = 0: C dq and F dq2 are quadratic there
        d = np.zeros(b.spec.m)
        d[j] = 1e-7
        J[:, j] = (plant.evaluate(q2, d, tau).ddq2 - plant.evaluate(q2, -d, tau).ddq2) / 2e-7
    assert abs(rate - max(np.linalg.eigvals(-J).real)) < 1e-6 * rate
    assert integrator.substeps(rate, b.spec.trajectory.dt) == 4
    opts = Options(controller="lagrange", duration=0.3, backend="python")
    s = simulate(b.spec, pkg, opts, progress=False, identifiable=False).summary
    assert s["complete"] and s["q2_err"]["final_over_initial"] < 0.5, s["q2_err"]
    monkeypatch.setattr(integrator, "substeps", lambda rate, h: 1)
    with pytest.raises(SimulationFailure, match="diverged"):
        simulate(b.spec, pkg, opts, progress=False, identifiable=False)


def test_the_build_says_which_friction_is_in_the_model():
    """`ahcgen build` prints the nonzero viscous/Coulomb coefficients per joint (a URDF's
    <dynamics> is read by default, and a strong one changes what the controllers and the
    plant do); nothing for a robot without friction."""
    from ahcgen.derivation import friction_line
    from ahcgen.description.load import load_robot

    line = friction_line(load_robot(EXAMPLE))
    assert line.startswith("joint friction in the model") and "q1 0.8/1.5, q2 0.5/1, q3 0.3/0.5" in line, line
    assert friction_line(load_robot(PLANAR3)) is None


def test_the_build_warns_of_viscous_friction_faster_than_the_tick():
    """gains.sampled.friction_notes: a warning naming the joint where h Fv / Mbar_jj >= 2
    along the trajectory, none below (planar3_friction's q1: Fv = 0.8 N m s/rad, h = 1 ms,
    so Mbar_11 = 4e-4 kg m^2 gives 2.0 and 1e-3 gives 0.8)."""
    from ahcgen.description.load import load_robot
    from ahcgen.gains.along import AlongTrajectory
    from ahcgen.gains.sampled import friction_notes

    spec = load_robot(EXAMPLE)
    names = [spec.joint_names[j] for j in spec.constraint.independent]

    def along(m11):
        Mbar = np.tile(np.diag([1.0, 1.0]), (3, 1, 1))
        Mbar[1, 0, 0] = m11
        return AlongTrajectory(np.array([0.0, 0.5, 1.0]), np.zeros((3, 2)), Mbar)

    assert friction_notes(spec, along(1e-3), names) == []
    (note,) = friction_notes(spec, along(4e-4), names)
    assert note.startswith("warning: joint q1's viscous friction") and "= 2 at t = 0.5 s" in note, note
