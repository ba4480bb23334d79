"""Surface constraints phi(p(q)) = 0 against outside truth: Pinocchio's frame placement and
frame Jacobian, finite differences of project(), crba / computeCoriolisMatrix /
computeGeneralizedGravity / computeJointTorqueRegressor; the generated C against the
generated Python; the surface and the explicit form of the same wall; bad input."""
from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from helpers import EXAMPLES, SURFACES, rel_err, run_cli, write_variant

NAMES = list(SURFACES)


def truth(b):
    """Pinocchio's model and the id of the contact frame: parsed from the URDF itself for URDF
    robots; for DH robots the spec's chain with a frame added on the contact joint."""
    from ahcgen.description.pinocchio_model import to_pinocchio

    src = Path(b.spec.source)
    doc = yaml.safe_load(src.read_text())
    s = b.spec.constraint.surface
    if "urdf" in doc["kinematics"]:
        model = pin.buildModelFromUrdf(str(src.parent / doc["kinematics"]["urdf"]["file"]))
        model.gravity.linear = np.asarray(b.spec.gravity, dtype=float)
        assert tuple(model.names[1:]) == b.spec.joint_names
        fid = model.getFrameId(s.frame)
        placement = model.frames[fid].placement
        # the contact point as a frame of its own, so Pinocchio computes its Jacobian
        point = pin.Frame("contact", model.frames[fid].parentJoint, fid,
                          placement * pin.SE3(np.eye(3), np.asarray(s.point)), pin.OP_FRAME)
    else:
        model = to_pinocchio(b.spec)
        point = pin.Frame("contact", s.joint + 1, 0, pin.SE3(np.eye(3), np.asarray(s.point)), pin.OP_FRAME)
    return model, model.addFrame(point)


def surface_states(pkg, count=12, seed=1, spread=0.05):
    """Random (q on the surface, dq2, v, u): q2 near the desired trajectory, q1 by project()
    from the configuration at t = 0 of the table (continuation seed)."""
    model = pkg.model
    rng = np.random.default_rng(seed)
    m, dep, ind = model.N_INDEPENDENT, list(model.DEPENDENT), list(model.INDEPENDENT)
    seed_q = np.zeros(model.N_JOINTS)
    q2d0 = model.desired(0.0)[0]
    seed_q[ind] = q2d0
    seed_q[dep] = model.GUESS
    seed_q = model.project(seed_q)
    out = []
    while len(out) < count:
        t = rng.uniform(0.0, 0.3)
        q = seed_q.copy()
        q[ind] = model.desired(t)[0] + rng.normal(scale=spread, size=m)
        q = model.project(q)
        out.append((q, rng.normal(size=m), rng.normal(size=m), rng.normal(size=m)))
    return out


def unreachable(model, seed=0):
    """A q whose q2 puts the surface out of reach of the dependent joints: on a grid over
    the dependent joints' whole turn, |phi| stays above 0.2 (m for unit-gradient phi)."""
    rng = np.random.default_rng(seed)
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    axes = np.meshgrid(*[np.linspace(-np.pi, np.pi, 25)] * len(dep))
    grid = np.stack([a.ravel() for a in axes], axis=1)
    for _ in range(2000):
        q = np.zeros(model.N_JOINTS)
        q[ind] = rng.uniform(-np.pi, np.pi, size=len(ind))
        best = np.inf
        for g in grid:
            q[dep] = g
            best = min(best, np.abs(model.phi(q)).max())
            if best < 0.2:
                break
        if best >= 0.2:
            q[dep] = grid[len(grid) // 3]
            return q
    raise AssertionError("no configuration with the surface out of reach found")


def full(model, q, dq2, v, u):
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    E, F = model.E(q), model.F(q, dq2)

    def put(x1, x2):
        x = np.zeros(model.N_JOINTS)
        x[dep], x[ind] = x1, x2
        return x

    return put(E @ dq2, dq2), put(E @ v, v), put(E @ u + F @ v, u)


@pytest.mark.parametrize("name", NAMES)
def test_contact_point_and_jacobian_match_pinocchio_frame(built, name):
    b, pkg = built(name)
    model = pkg.model
    pm, fid = truth(b)
    d = pm.createData()
    assert model.CONSTRAINT == "surface"
    for q, *_ in surface_states(pkg):
        pin.framesForwardKinematics(pm, d, q)
        assert rel_err(model.contact_point(q), d.oMf[fid].translation) < 1e-12
        J = pin.computeFrameJacobian(pm, d, q, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
        assert rel_err(model.contact_jacobian(q), J) < 1e-12
        assert np.abs(model.phi(q)).max() < 1e-11


@pytest.mark.parametrize("name", NAMES)
def test_E_F_match_finite_differences_of_project(built, name):
    _, pkg = built(name)
    model, h = pkg.model, 1e-6
    ind = list(model.INDEPENDENT)
    dep = list(model.DEPENDENT)

    def on(q, dq2_step):
        p = q.copy()
        p[ind] += dq2_step
        return model.project(p)

    for q, dq2, _, _ in surface_states(pkg, count=6):
        m = len(ind)
        E_fd = np.column_stack([(on(q, h * e)[dep] - on(q, -h * e)[dep]) / (2 * h) for e in np.eye(m)])
        assert rel_err(model.E(q), E_fd) < 1e-7
        F_fd = (model.E(on(q, h * dq2)) - model.E(on(q, -h * dq2))) / (2 * h)
        assert rel_err(model.F(q, dq2), F_fd) < 1e-6


@pytest.mark.parametrize("name", NAMES)
def test_reduced_dynamics_and_regressors_match_pinocchio(built, name):
    b, pkg = built(name)
    model = pkg.model
    pm, _ = truth(b)
    d = pm.createData()
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    rng = np.random.default_rng(5)
    for q, dq2, v, u in surface_states(pkg):
        dq, vf, af = full(model, q, dq2, v, u)
        M = pin.crba(pm, d, q)
        M = np.triu(M) + np.triu(M, 1).T
        C = pin.computeCoriolisMatrix(pm, d, q, dq).copy()
        G = pin.computeGeneralizedGravity(pm, d, q).copy()
        X = np.zeros((model.N_JOINTS, len(ind)))
        X[dep], X[ind] = model.E(q), np.eye(len(ind))
        dX = np.zeros_like(X)
        dX[dep] = model.F(q, dq2)
        assert rel_err(model.X(q), np.vstack([model.E(q), np.eye(len(ind))])) == 0.0
        assert rel_err(model.Mbar(q), X.T @ M @ X) < 1e-9
        assert rel_err(model.Cbar(q, dq2), X.T @ M @ dX + X.T @ C @ X) < 1e-9
        assert rel_err(model.Gbar(q), X.T @ G) < 1e-9
        # with v = dq2, u = ddq2 the regressor is Pinocchio's joint torque regressor, for
        # any (random, non-physical) parameters
        Y = pin.computeJointTorqueRegressor(pm, d, q, dq, full(model, q, dq2, dq2, u)[2]).copy()
        pi = rng.normal(size=10 * model.N_JOINTS)
        th1, th2 = model.theta_from_pi(pi)
        assert rel_err(model.w1(q, dq2, dq2, u) @ th1, Y[dep] @ pi) < 1e-9
        assert rel_err(model.w2(q, dq2, dq2, u) @ th2, Y[ind] @ pi) < 1e-9
        h = M @ af + C @ vf + G  # Slotine-Li form, nominal parameters
        th1, th2 = model.theta_from_pi(model.PI_NOMINAL)
        assert rel_err(model.w1(q, dq2, v, u) @ th1, h[dep]) < 1e-9
        assert rel_err(model.w2(q, dq2, v, u) @ th2, h[ind]) < 1e-9


@pytest.mark.parametrize("name", NAMES)
def test_force_maps_and_wrench(built, name):
    _, pkg = built(name)
    model = pkg.model
    rng = np.random.default_rng(2)
    for q, *_ in surface_states(pkg, count=4):
        f = rng.normal(size=len(model.DEPENDENT))
        lam = model.lambda_from_force(q, f)
        assert rel_err(lam, model.J1(q).T @ f) < 1e-14
        assert rel_err(model.force_from_lambda(q, lam), f) < 1e-12
        # a contact force N f in base axes, seen by a sensor aligned with the contact frame
        normals, rotation = model.surface_frames(q)
        force_base = normals @ f
        wrench = np.concatenate([rotation.T @ force_base, rng.normal(size=3)])
        assert rel_err(model.force_from_wrench(q, wrench), f) < 1e-12
        assert rel_err(model.force_from_wrench(q, force_base, frame="base"), f) < 1e-12
        # the generalized force of the contact: J' f = Jp' N f
        J = normals.T @ model.contact_jacobian(q)
        assert rel_err(J[:, list(model.DEPENDENT)], model.J1(q)) < 1e-12


@pytest.mark.parametrize("name", NAMES)
def test_project_converges_keeps_q2_and_refuses_far_points(built, name):
    _, pkg = built(name)
    model = pkg.model
    dep, ind = list(model.DEPENDENT), list(model.INDEPENDENT)
    for q, *_ in surface_states(pkg, count=4, seed=9):
        p = q.copy()
        p[dep] += 0.02
        r = model.project(p)
        assert np.array_equal(r[ind], q[ind])
        assert np.abs(model.phi(r)).max() <= model.PROJECT_TOL
        assert rel_err(r, q) < 1e-10
    with pytest.raises(model.ProjectionError, match="no point of the surface near q"):
        model.project(unreachable(model))
    with pytest.raises(ValueError, match="entries"):
        model.project(np.zeros(model.N_JOINTS + 1))


def _clib(pkg):
    from importlib import import_module

    return import_module(pkg.__name__ + "._cbackend").library()


def _call(lib, fn, ins, out_sizes):
    outs = [np.zeros(s) for s in out_sizes]
    args = [np.ascontiguousarray(x, dtype=float).ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for x in ins]
    args += [o.ctypes.data_as(ctypes.POINTER(ctypes.c_double)) for o in outs]
    status = getattr(lib, fn)(*args)
    return status, outs


def _c_project(lib, model, q):
    """The generated C <name>_project on a copy of q, with the model's tolerance and
    iteration limit: (status, the projected q)."""
    project = getattr(lib, f"{model.NAME}_project")
    project.restype = ctypes.c_int
    project.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_double, ctypes.c_int]
    buf = np.ascontiguousarray(np.array(q, dtype=float))
    status = project(buf.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), model.PROJECT_TOL, model.PROJECT_MAX_ITER)
    return status, buf


@pytest.mark.parametrize("name", ["planar3_wall", "ur6_groove"])
def test_c_constraint_functions_equal_python(built, name):
    _, pkg = built(name)
    model = pkg.model
    lib = _clib(pkg)
    n, nd = model.N_JOINTS, len(model.DEPENDENT)
    m = model.N_INDEPENDENT
    pre = model.NAME
    for q, dq2, _, _ in surface_states(pkg, count=5):
        for fn, ins, py in (("phi", [q], [model.phi(q)]), ("contact_point", [q], [model.contact_point(q)]),
                            ("contact_jacobian", [q], [model.contact_jacobian(q)]), ("E", [q], [model.E(q)]),
                            ("F", [q, dq2], [model.F(q, dq2)]), ("J1", [q], [model.J1(q)]),
                            ("lambda_from_force", [q, np.ones(nd)], [model.lambda_from_force(q, np.ones(nd))]),
                            ("force_from_lambda", [q, np.ones(nd)], [model.force_from_lambda(q, np.ones(nd))])):
            status, outs = _call(lib, f"{pre}_{fn}", ins, [np.size(p) for p in py])
            assert status == 0, fn
            for o, p in zip(outs, py):
                assert rel_err(o, np.asarray(p).reshape(-1)) < 1e-12, fn
        p = q.copy()
        p[list(model.DEPENDENT)] += 0.01
        status, buf = _c_project(lib, model, p)
        assert status == 0
        assert rel_err(buf, model.project(p)) < 1e-12
    assert _c_project(lib, model, unreachable(model))[0] == 11  # ..._ERR_NO_CONVERGENCE
    assert m == len(model.INDEPENDENT)


def test_surface_and_omega_forms_of_the_same_wall_agree(built):
    """planar3 (q3 = Omega(q1, q2)) and planar3_wall (0.95 - x = 0): same E, F, Mbar, w1, w2,
    and the same torques when lambda = J1' f."""
    _, a = built("planar3")
    _, b = built("planar3_wall")
    A, B = a.model, b.model
    rng = np.random.default_rng(4)
    th_a, th_b = A.theta_from_pi(A.PI_NOMINAL), B.theta_from_pi(B.PI_NOMINAL)
    lag_a, lag_b = a.LagrangeController(), b.LagrangeController()
    ne_a, ne_b = a.NewtonEulerController(), b.NewtonEulerController()
    for _ in range(10):
        t = rng.uniform(0, 10)
        q2 = A.desired(t)[0] + rng.normal(scale=0.05, size=2)
        q = np.concatenate([q2, A.omega(q2)])
        dq2, v, u = rng.normal(size=(3, 2))
        assert rel_err(B.E(q), A.E(q2)) < 1e-12
        assert rel_err(B.F(q, dq2), A.F(q2, dq2)) < 1e-12
        assert rel_err(B.Mbar(q), A.Mbar(q2)) < 1e-12
        assert rel_err(B.Cbar(q, dq2), A.Cbar(q2, dq2)) < 1e-12
        assert rel_err(B.Gbar(q), A.Gbar(q2)) < 1e-12
        assert rel_err(B.w1(q, dq2, v, u) @ th_b[0], A.w1(q2, dq2, v, u) @ th_a[0]) < 1e-12
        assert rel_err(B.w2(q, dq2, v, u) @ th_b[1], A.w2(q2, dq2, v, u) @ th_a[1]) < 1e-12
        dq = np.concatenate([dq2, A.E(q2) @ dq2])
        f, f_d = rng.uniform(1, 10, size=(2, 1))
        lam, lam_d = B.lambda_from_force(q, f), B.lambda_from_force(q, f_d)
        d = [A.desired(t)[k] for k in range(3)]
        tau_a, _ = lag_a.step(q, dq, lam, *d, lam_d, np.concatenate(th_a))
        tau_b, _ = lag_b.step(q, dq, f, *d, f_d, np.concatenate(th_b))
        assert rel_err(tau_b, tau_a) < 1e-12
        m_hat = A.PI_NOMINAL.reshape(3, 10)
        assert rel_err(ne_b.step(q, dq, f, *d, f_d, m_hat)[0], ne_a.step(q, dq, lam, *d, lam_d, m_hat)[0]) < 1e-12


# ---- bad input ---------------------------------------------------------------------------

BAD = {
    "unknown frame": (lambda d: d["constraint"]["surface"].update(frame="q9"), "planar3_wall",
                      r"constraint\.surface\.frame: unknown frame 'q9'"),
    "unknown URDF frame": (lambda d: d["constraint"]["surface"].update(frame="gripper"), "ur6_plane",
                           r"constraint\.surface\.frame: unknown frame 'gripper'"),
    "phi names a joint": (lambda d: d["constraint"]["surface"].update(phi=["x - q1"]), "planar3_wall",
                          r"constraint\.surface\.phi\[0\]: .*only x, y, z"),
    "phi names time": (lambda d: d["constraint"]["surface"].update(phi=["x - t"]), "planar3_wall",
                       r"constraint\.surface\.phi\[0\]: phi cannot depend on time"),
    "phi names anything else": (lambda d: d["constraint"]["surface"].update(phi=["x - w"]), "planar3_wall",
                                r"constraint\.surface\.phi\[0\]: "),
    "too many phi": (lambda d: d["constraint"]["surface"].update(phi=["0.95 - x", "y"]), "planar3_wall",
                     r"constraint\.surface\.phi: 2 surface equations for 1 dependent"),
    "too few phi": (lambda d: d["constraint"]["surface"].update(phi=["z - 0.3"]), "ur6_groove",
                    r"constraint\.surface\.phi: 1 surface equations for 2 dependent"),
    "omega and surface": (lambda d: d["constraint"].update(omega={"q3": "q1"}), "planar3_wall",
                          r"constraint: give exactly one of omega"),
    # q3 does not move the point 0 of its own frame: J1 = 0 at t = 0
    "J1 singular at t = 0": (lambda d: d["constraint"]["surface"].update(point=[0, 0, 0], phi=["0.8 - x"]),
                             "planar3_wall", r"constraint\.surface: .*(singular|does not converge)"),
    # the wall moves out of reach of link 3 while the trajectory runs
    "Newton fails along the trajectory": (
        lambda d: d["trajectory"]["q2d"].update(q1="0.6 + 0.25*t"), "planar3_wall",
        r"constraint\.surface: .*at t = [0-9.]+ s"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_surface_input_is_one_line_and_exit_2(tmp_path, case):
    edit, source, pattern = BAD[case]
    path = write_variant(tmp_path, SURFACES[source], edit)
    r = run_cli("build", "-q", path, "-o", tmp_path / "out", in_process=False)
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error: "), r.stderr[-2000:]
    import re
    assert re.search(pattern, lines[0]), lines[0]
    assert not (tmp_path / "out").exists()


def _dh_standard(rows, q):
    """Textbook standard DH: prod RotZ(theta) TransZ(d) TransX(a) RotX(alpha)."""
    T = np.eye(4)
    for row, qi in zip(rows, q):
        theta = qi + row.get("offset", 0.0) if row["type"] == "revolute" else row.get("theta", 0.0)
        d = row.get("d", 0.0) if row["type"] == "revolute" else qi + row.get("offset", 0.0)
        ct, st, ca_, sa = np.cos(theta), np.sin(theta), np.cos(row["alpha"]), np.sin(row["alpha"])
        T = T @ np.array([[ct, -st * ca_, st * sa, row["a"] * ct], [st, ct * ca_, -ct * sa, row["a"] * st],
                          [0, sa, ca_, d], [0, 0, 0, 1]])
    return T


def test_standard_dh_link_frame_and_the_scara_plane_as_a_surface(tmp_path):
    """scara4's tilted plane z = 0.1 + 0.1 x written as a surface on the standard-DH link
    frame of q4 (at the far end of the link): the contact point is textbook DH forward
    kinematics, and E, Mbar, w1, w2 equal the explicit form's."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot

    path = write_variant(tmp_path, EXAMPLES["scara4"], {"constraint": {"dependent": ["q3"], "surface": {
        "frame": "q4", "phi": ["(z - 0.1*x - 0.1)/1.004987562112089"], "guess": {"q3": 0.15}}}},
        name="scara4_plane")
    doc = yaml.safe_load(path.read_text())
    b = build(load_robot(path))
    write_atomically(b.files, tmp_path / "out" / "scara4_plane")
    B = load(tmp_path / "out" / "scara4_plane").model
    b0 = build(load_robot(EXAMPLES["scara4"]))
    write_atomically(b0.files, tmp_path / "out" / "scara4")
    A = load(tmp_path / "out" / "scara4").model
    rows = doc["kinematics"]["dh"]["joints"]
    rng = np.random.default_rng(3)
    ind = list(A.INDEPENDENT)
    th_a, th_b = A.theta_from_pi(A.PI_NOMINAL), B.theta_from_pi(B.PI_NOMINAL)
    for _ in range(8):
        q = rng.uniform(-1, 1, size=4)
        assert rel_err(B.contact_point(q), _dh_standard(rows, q)[:3, 3]) < 1e-14
        q2 = A.desired(rng.uniform(0, 10))[0] + rng.normal(scale=0.05, size=3)
        qc = np.zeros(4)
        qc[ind], qc[list(A.DEPENDENT)] = q2, A.omega(q2)
        assert np.abs(B.phi(qc)).max() < 1e-14
        dq2, v, u = rng.normal(size=(3, 3))
        assert rel_err(B.E(qc), A.E(q2)) < 1e-12
        assert rel_err(B.F(qc, dq2), A.F(q2, dq2)) < 1e-12
        assert rel_err(B.Mbar(qc), A.Mbar(q2)) < 1e-12
        assert rel_err(B.w1(qc, dq2, v, u) @ th_b[0], A.w1(q2, dq2, v, u) @ th_a[0]) < 1e-12
        assert rel_err(B.w2(qc, dq2, v, u) @ th_b[1], A.w2(q2, dq2, v, u) @ th_a[1]) < 1e-12


@pytest.mark.parametrize("name", ["planar3_wall", "ur6_groove"])
def test_surface_controllers_c_equals_python(built, name):
    """Every controller of a surface robot (force f in newtons, K = J1'[Kf (f - f_d) - f]):
    the generated C gives the Python numbers at random states on the surface."""
    from ahcgen.controllers import CONTROLLERS

    _, pkg = built(name)
    model = pkg.model
    rng = np.random.default_rng(11)
    table = pkg.load_table()
    p = model.N_THETA1 + model.N_THETA2
    for c in CONTROLLERS:
        cls = getattr(pkg, c.class_name)
        py, cc = cls(backend="python"), cls(backend="c")
        for q, dq2, _, _ in surface_states(pkg, count=4, seed=5):
            dq = full(model, q, dq2, dq2, dq2)[0]
            f = rng.uniform(1, 20, size=len(model.DEPENDENT))
            est = rng.normal(scale=2, size=(model.N_JOINTS, 10)) if c.estimate_is_matrix else rng.normal(scale=2, size=p)
            if c.uses_table:
                k = int(rng.integers(0, len(table.t)))
                args = (k, q, dq, f, est)
            else:
                des = model.desired(rng.uniform(0, model.DURATION))
                args = (q, dq, f, *des[:3], des[3], est)
            (tau_p, d_p), (tau_c, d_c) = py.step(*args), cc.step(*args)
            assert rel_err(tau_c, tau_p) < 1e-12, c.name
            assert rel_err(d_c, d_p) < 1e-12, c.name


@pytest.mark.parametrize("name", ["planar3_wall", "ur6_plane", "panda"])
def test_surface_computed_torque_is_the_lagrange_torque(built, name):
    """On a surface too the computed-torque tick (the form the build kept: the Panda's is the
    recursion with theta at the base columns, ur6_plane's the regressor) gives the Lagrange
    tick's torque (3.4)-(3.6) at the same theta, the regressors being Pinocchio's
    (test_reduced_dynamics_and_regressors_match_pinocchio)."""
    b, pkg = built(name)
    model = pkg.model
    rng = np.random.default_rng(13)
    p = model.N_THETA1 + model.N_THETA2
    ct, lg = pkg.ComputedTorqueController(backend="python"), pkg.LagrangeController(backend="python")
    for q, dq2, _, _ in surface_states(pkg, count=6, seed=7):
        dq = full(model, q, dq2, dq2, dq2)[0]
        des = model.desired(rng.uniform(0, model.DURATION))
        args = (q, dq, rng.uniform(1, 20, size=len(model.DEPENDENT)), *des[:3], des[3], rng.normal(size=p))
        (tau, dtheta), (tau_ref, _) = ct.step(*args), lg.step(*args)
        assert rel_err(tau, tau_ref) < 1e-12
        assert not np.any(dtheta)
    form = b.controllers["computed_torque"].stages[1][0]
    assert form == {"panda": "recursion", "ur6_plane": "regressor"}.get(name, form), form


def test_newton_steps_are_limited_so_a_far_guess_finds_the_near_branch(built, monkeypatch):
    """planar3_wall's q3 from 0.2 rad at q2 = (0.6, -0.9): J1 is small there, and the full
    Newton step lands a turn away (q3 = 1.327 - 2 pi); with each step at most
    NEWTON_MAX_STEP the build's solve reaches the root -0.727 beside the start, and the
    generated project() does the same in Python and in C (the same limit)."""
    import ahcgen.symbolic.constraint as constraint

    b, pkg = built("planar3_wall")
    model = pkg.model
    ck = b.model.ck
    start = np.array([0.0, 0.0, 0.2])
    start[list(model.INDEPENDENT)] = [0.6, -0.9]
    near = ck.solve(start[list(model.INDEPENDENT)], start)
    assert abs(near[2] - start[2]) < np.pi and abs(model.phi(near)).max() < 1e-12, near
    assert rel_err(model.project(start.copy()), near) < 1e-12
    status, buf = _c_project(_clib(pkg), model, start)
    assert status == 0
    assert rel_err(buf, near) < 1e-12
    monkeypatch.setattr(constraint, "NEWTON_MAX_STEP", np.inf)  # the full steps: another branch
    far = ck.solve(start[list(model.INDEPENDENT)], start)
    assert abs(far[2] - start[2]) > np.pi and abs(model.phi(far)).max() < 1e-12, far
