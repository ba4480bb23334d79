"""The integral force law (docs/theory.md section 9): robot.yaml / --force-law, the generated
bracket u = Kf (f - f_d) - f + sat(Ki z) and the rate dz in Python and C, its place in the
range of the constraint (the motion part untouched), its default gains against an
independent Pinocchio computation of the effective mass, and the rigid closed loop.

The MuJoCo closed loops (paper law against integral law) are in test_contact.py."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from helpers import ALL_EXAMPLES, EXAMPLES, SURFACES, one_line_error, package_builder, run_cli, write_variant

from ahcgen.controllers import force_law as fl
from ahcgen.description.load import load_robot, with_force_law
from ahcgen.description.pinocchio_model import to_pinocchio
from ahcgen.errors import InputError
from ahcgen.simulate import Options, simulate


@pytest.fixture(scope="module")
def integral(tmp_path_factory):
    """name -> (Build, package) of an example built with force_law: integral."""
    get = package_builder(tmp_path_factory.mktemp("integral"), ALL_EXAMPLES)
    return lambda name: get(f"{name}_integral")


def _state(pkg, rng):
    """A state near the desired trajectory early in the run, on the constraint: q, dq, and
    the desired q2d, dq2d, ddq2d, lam_d at that time."""
    md = pkg.model
    t = rng.uniform(0.0, 0.3)
    q2d, dq2d, ddq2d, lam_d = md.desired(t)
    q2 = q2d + 0.02 * rng.standard_normal(len(q2d))
    dq2 = dq2d + 0.1 * rng.standard_normal(len(q2d))
    if md.CONSTRAINT == "surface":
        q = md.project(_near(md, md.desired(0.0)[0]))  # the continuation seed at t = 0
        q[list(md.INDEPENDENT)] = q2
        q = md.project(q)
        X = np.asarray(md.X(q))
    else:
        q = np.zeros(md.N_JOINTS)
        q[list(md.INDEPENDENT)] = q2
        q[list(md.DEPENDENT)] = md.omega(q2)
        X = np.asarray(md.X(q2))
    return q, _robot_order(md, X) @ dq2, q2d, dq2d, ddq2d, lam_d


def _robot_order(md, X):
    """model.X has its rows in [q1; q2] order: the same matrix in the robot's joint order."""
    nd = md.N_JOINTS - md.N_INDEPENDENT
    out = np.zeros_like(X)
    out[list(md.DEPENDENT)] = X[:nd]
    out[list(md.INDEPENDENT)] = X[nd:]
    return out


def _near(md, q2d):
    """q2d with the dependent joints at the surface's Newton guess."""
    q = np.zeros(md.N_JOINTS)
    q[list(md.INDEPENDENT)] = q2d
    q[list(md.DEPENDENT)] = md.GUESS
    return q


def _estimate(pkg, cls):
    md = pkg.model
    pi = np.asarray(md.PI_NOMINAL)
    return pi.reshape(-1, 10) if cls is pkg.NewtonEulerController else np.concatenate(md.theta_from_pi(pi))


CONTROLLERS = ("LagrangeController", "NewtonEulerController", "ComputedTorqueController")


# ---- robot.yaml and the CLI --------------------------------------------------------------

def test_force_law_keys_parse(tmp_path):
    src = SURFACES["planar3_wall"]
    p = write_variant(tmp_path, src, {"force_law": {"law": "integral", "Ki": 40, "f_max": [9.0],
                                                   "lift_off": 0.5, "Kf": 1.5}}, name="fl_parse")
    law = load_robot(p).force_law
    assert (law.law, law.Ki, law.f_max, law.lift_off, law.Kf) == ("integral", (40.0,), (9.0,), 0.5, 1.5)
    assert load_robot(src).force_law.law == "paper"
    s = with_force_law(load_robot(src), "integral")
    assert s.force_law.integral and s.force_law.lift_off == 0.0
    assert s.input_hash != load_robot(src).input_hash  # never reuses the paper law's package
    assert with_force_law(load_robot(EXAMPLES["planar3"]), "integral").force_law.lift_off is None


@pytest.mark.parametrize("value, key", [
    ("pid", "force_law.law"),
    ({"law": "integral", "Ki": -1}, "force_law.Ki"),
    ({"law": "integral", "f_max": [1, 2]}, "force_law.f_max"),
    ({"law": "integral", "gain": 1}, "force_law"),
    ({"law": "paper", "Ki": 3}, "force_law.Ki"),
    ({"law": "integral", "lift_off": "x"}, "force_law.lift_off"),
])
def test_bad_force_law_is_one_line_exit_2(tmp_path, value, key):
    p = write_variant(tmp_path, SURFACES["planar3_wall"], {"force_law": value}, name="fl_bad")
    proc = run_cli("build", p, "-o", tmp_path / "out", in_process=False)
    one_line_error(proc, key, "fl_bad")
    assert not (tmp_path / "out").exists()


def test_simulate_refuses_a_bad_force_law_and_force_gain():
    proc = run_cli("simulate", SURFACES["planar3_wall"], "--controller", "lagrange", "--force-law", "pid",
                   in_process=False)
    assert proc.returncode == 2 and "--force-law" in proc.stderr
    proc = run_cli("simulate", SURFACES["planar3_wall"], "--controller", "lagrange", "--gain", "Ki=5",
                   in_process=False)
    one_line_error(proc, "Ki is not a gain")


# ---- the generated bracket ---------------------------------------------------------------

@pytest.mark.parametrize("name", ["planar3_wall", "planar3"])
def test_integral_step_python_equals_c_in_every_regime(integral, name):
    b, pkg = integral(name)
    md = pkg.model
    rng = np.random.default_rng(3)
    g = md.DEFAULT_GAINS
    ki, fmax = np.asarray(g["Ki"]), np.asarray(g["f_max"])
    for cls_name in CONTROLLERS:
        py, c = getattr(pkg, cls_name)(), getattr(pkg, cls_name)(backend="c")
        est = _estimate(pkg, getattr(pkg, cls_name))
        for _ in range(6):
            q, dq, q2d, dq2d, ddq2d, lam_d = _state(pkg, rng)
            for lam in (lam_d + 1.5, lam_d - 1.5, -np.abs(lam_d) - 0.5):
                for z in (np.zeros_like(lam), 0.5 * fmax / ki, 3 * fmax / ki, -3 * fmax / ki):
                    a = py.step(q, dq, lam, q2d + 0.01, dq2d, ddq2d, lam_d, est, z)
                    bb = c.step(q, dq, lam, q2d + 0.01, dq2d, ddq2d, lam_d, est, z)
                    assert len(a) == 3 and len(bb) == 3
                    for x, y in zip(a, bb):
                        np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)
                    # dz: f - f_d, unless saturated outward or (surface) the contact is open
                    e = lam - lam_d
                    iz = ki * z
                    held = ((iz >= fmax) & (e > 0)) | ((iz <= -fmax) & (e < 0))
                    if md.CONSTRAINT == "surface":  # open contact: frozen unless unwinding Ki z > 0
                        held |= (lam <= g["lift_off"]) & (iz <= 0)
                    np.testing.assert_array_equal(a[2], np.where(held, 0.0, e))
    t_py, t_c = pkg.TableController(), pkg.TableController(backend="c")
    est = _estimate(pkg, pkg.TableController)
    q, dq, *_ = _state(pkg, rng)
    for z in (np.zeros(md.N_JOINTS - md.N_INDEPENDENT), 0.5 * fmax / ki):
        a, bb = t_py.step(500, q, dq, md.desired(0.5)[3] + 1.0, est, z), t_c.step(500, q, dq, md.desired(0.5)[3] + 1.0, est, z)
        for x, y in zip(a, bb):
            np.testing.assert_allclose(x, y, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["planar3_wall", "ur6_groove", "planar3"])
def test_integral_term_is_in_the_range_of_the_constraint(integral, name):
    """tau(z) - tau(0) = A(q)' sat(Ki z) with A = dphi/dq (surface; from the contact Jacobian
    and the surface normals, both checked against Pinocchio in test_surface) or [I, -dOmega/dq2]
    (explicit), so X' (tau(z) - tau(0)) = 0: the motion equations do not see it."""
    b, pkg = integral(name)
    md = pkg.model
    rng = np.random.default_rng(5)
    g = md.DEFAULT_GAINS
    ki, fmax = np.asarray(g["Ki"]), np.asarray(g["f_max"])
    for cls_name in CONTROLLERS:
        ctrl = getattr(pkg, cls_name)()
        est = _estimate(pkg, getattr(pkg, cls_name))
        for _ in range(5):
            q, dq, q2d, dq2d, ddq2d, lam_d = _state(pkg, rng)
            lam = lam_d + rng.standard_normal(lam_d.shape)
            z = rng.uniform(-2, 2, lam.shape) * fmax / ki
            t0 = ctrl.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, est, 0 * z)[0]
            t1 = ctrl.step(q, dq, lam, q2d, dq2d, ddq2d, lam_d, est, z)[0]
            sat = np.clip(ki * z, -fmax, fmax)
            if md.CONSTRAINT == "surface":
                N, _ = md.surface_frames(q)
                A = np.asarray(N).reshape(3, -1).T @ np.asarray(md.contact_jacobian(q))  # dphi/dq
                X = _robot_order(md, np.asarray(md.X(q)))
            else:
                X = _robot_order(md, np.asarray(md.X(q[list(md.INDEPENDENT)])))
                A = np.zeros((len(lam), md.N_JOINTS))
                A[:, list(md.DEPENDENT)] = np.eye(len(lam))
                A[:, list(md.INDEPENDENT)] = -np.asarray(md.E(q[list(md.INDEPENDENT)]))
            np.testing.assert_allclose(t1 - t0, A.T @ sat, rtol=1e-10, atol=1e-10 * (1 + np.abs(t1).max()))
            assert np.abs(X.T @ (t1 - t0)).max() < 1e-10 * (1 + np.abs(t1).max())


def test_paper_law_packages_are_unchanged_by_the_option(built):
    """The paper law (the default) has no z, no dz and no force-law gains."""
    _, pkg = built("planar3_wall")
    assert pkg.model.FORCE_LAW == "paper" and "Ki" not in pkg.model.DEFAULT_GAINS
    import inspect
    assert "z" not in inspect.signature(pkg.LagrangeController.step).parameters
    assert "Ki" not in inspect.signature(pkg.LagrangeController).parameters


# ---- the default gains (docs/theory.md section 9.4, 9.6) ---------------------------------

def test_default_ki_from_the_effective_mass_computed_by_pinocchio(integral):
    b, pkg = integral("planar3_wall")
    spec, md = b.spec, pkg.model
    model = to_pinocchio(spec)
    data = model.createData()
    tab = pkg.load_table()
    ticks = np.unique(np.linspace(0, spec.trajectory.n_ticks - 1, fl.DESIGN_SAMPLES + 1).round().astype(int))
    worst = 0.0
    q = md.project(_near(md, tab.q2d[0]))
    for k in ticks:  # Newton continuation along the samples, as the build does
        q = q.copy()
        q[list(md.INDEPENDENT)] = tab.q2d[k]
        q = md.project(q)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        N, _ = md.surface_frames(q)
        J = np.asarray(N).reshape(3, -1).T @ np.asarray(md.contact_jacobian(q))
        worst = max(worst, 1.0 / np.linalg.eigvalsh(J @ np.linalg.solve(M, J.T)).min())
    k_c, zeta, h = spec.contact.stiffness, spec.contact.damping_ratio, spec.trajectory.dt
    omega = np.sqrt(k_c / worst)
    ki = zeta * omega / (2 * (1 + 2 * zeta * omega * h))
    assert md.DEFAULT_GAINS["Ki"][0] == pytest.approx(ki, rel=1e-3)
    assert md.DEFAULT_GAINS["Kf"] == 1.0 and md.DEFAULT_GAINS["lift_off"] == 0.0
    assert md.DEFAULT_GAINS["f_max"][0] == pytest.approx(2 * np.abs(tab.lam_d).max(), rel=1e-3)
    # an explicit Omega: the stiff limit 1/(4h), no lift-off
    _, p3 = integral("planar3")
    assert p3.model.DEFAULT_GAINS["Ki"][0] == pytest.approx(0.25 / p3.model.DT)
    assert "lift_off" not in p3.model.DEFAULT_GAINS


# ---- the rigid closed loop -----------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("name, controller", [("planar3_wall", "lagrange"), ("planar3_wall", "newton-euler"),
                                              ("planar3", "lagrange")])
def test_rigid_plant_integral_law_keeps_v_and_removes_the_force_error(integral, name, controller):
    """Theorems 3.2 / 3.5 for the motion are untouched (V never rises beyond the integration
    tolerance, q2~ -> 0), and the integral action removes the paper law's force error d / Kf."""
    b, pkg = integral(name)
    _, paper = _paper_package(name)
    runs = {}
    for law, p, spec in (("integral", pkg, b.spec), ("paper", paper, load_robot({**EXAMPLES, **SURFACES}[name]))):
        opts = Options(controller=controller, backend="c", duration=6.0)
        runs[law] = simulate(spec, p, opts, progress=False).summary
    s, ref = runs["integral"], runs["paper"]
    assert s["force_law"] == "integral" and ref["force_law"] == "paper"
    assert s["complete"] and not s["V"]["rose"], s["V"]
    # q2~ -> 0 (measured at 6 s: 3.4 % Lagrange, 5.5 % Newton-Euler on the wall; the same
    # under the paper law, whose convergence test_surface_closed_loop checks in detail)
    assert s["q2_err"]["final_over_initial"] < 0.1 and s["V"]["final"] < 0.9 * s["V"]["initial"]
    # the motion does not see the force law: X' J' u = 0 at the sampled state, so only the
    # held torque's O(h) drift over the RK4 stages differs (measured 3e-5 relative)
    assert s["q2_err"]["final"] == pytest.approx(ref["q2_err"]["final"], rel=1e-3)
    assert s["lambda_err"]["steady_rms"] < ref["lambda_err"]["steady_rms"] / 20, (s["lambda_err"], ref["lambda_err"])


_PAPER = {}


def _paper_package(name):
    if name not in _PAPER:
        from ahcgen.simulate.setup import prepare

        _PAPER[name] = prepare({**EXAMPLES, **SURFACES}[name], backend="c")[:2]
    return _PAPER[name]
