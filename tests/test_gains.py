"""Gains that work sampled (docs/gains.md): per-controller gains in robot.yaml, the rules of
``gains: auto``, the build's sampled-loop check, and the divergence diagnosis of simulate.

Truth from outside: Mbar is Pinocchio's crba reduced by the generated model's E; the
sampled-loop limit is checked against the closed loop itself (a gain past it diverges, one
inside it does not)."""
from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from helpers import EXAMPLES, SURFACES, run_cli, write_variant

from ahcgen.description.load import load_robot
from ahcgen.errors import InputError

PANDA = SURFACES["panda"]
PLANAR3 = EXAMPLES["planar3"]


def _write(tmp_path, base: Path, gains, name=None) -> Path:
    """A copy of ``base`` in tmp_path with ``gains`` (and the name ``name``)."""
    return write_variant(tmp_path, base, {"gains": gains}, name=name)


def _cli(*args):
    return run_cli(*args, env={"PATH": "/usr/bin:/bin", "OPENBLAS_NUM_THREADS": "1"}, in_process=False)


def _derive(path):
    from ahcgen.derivation import derive

    return derive(load_robot(path))


def _pinocchio_Mbar(spec, pkg, q):
    """X' M(q) X with M from Pinocchio's crba and X = P [E; I] from the generated model."""
    import pinocchio as pin

    from ahcgen.description.pinocchio_model import to_pinocchio

    model = to_pinocchio(spec)
    data = model.createData()
    M = pin.crba(model, data, np.asarray(q, dtype=float))
    M = np.triu(M) + np.triu(M, 1).T
    md = pkg.model
    config = q if md.CONSTRAINT == "surface" else np.asarray(q)[list(md.INDEPENDENT)]
    E = np.atleast_2d(md.E(config))
    X = np.zeros((md.N_JOINTS, md.N_INDEPENDENT))
    X[list(md.DEPENDENT), :] = E
    X[list(md.INDEPENDENT), :] = np.eye(md.N_INDEPENDENT)
    return X.T @ M @ X


# ---- robot.yaml: per-controller gains ------------------------------------------------------

def test_per_controller_gains_reach_each_constructor(tmp_path, built):
    """A per-controller key beats the shared one, which beats the default; a per-parameter
    Gamma list reaches its controller only."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically

    _, ref = built("planar3")
    p = ref.model.N_THETA1 + ref.model.N_THETA2
    gamma = [float(1 + i) for i in range(p)]
    ne_gamma = [float(2 + i % 10) for i in range(10 * ref.model.N_JOINTS)]
    path = _write(tmp_path, PLANAR3, {"kr": 4, "Kv": [10, 12], "Kp": 100, "Kf": 2,
                                      "lagrange": {"Kv": [15, 16], "Gamma": gamma},
                                      "newton_euler": {"rho": 7, "kr": 3, "Gamma": ne_gamma},
                                      "table": {"sigma": 0.5}}, name="planar3pc")
    b = build(load_robot(path))
    write_atomically(b.files, tmp_path / "out" / "planar3pc")
    pkg = load(tmp_path / "out" / "planar3pc")
    lag, tab, ne = pkg.LagrangeController(), pkg.TableController(), pkg.NewtonEulerController()
    np.testing.assert_array_equal(np.diag(lag.Kv), [15, 16])
    np.testing.assert_array_equal(np.diag(tab.Kv), [10, 12])
    assert lag.kr == tab.kr == 4 and ne.kr == 3 and ne.rho == 7 and tab.sigma == 0.5
    np.testing.assert_array_equal(lag._gdiag, 1 / np.array(gamma))
    np.testing.assert_array_equal(tab._gdiag, np.full(p, 0.1))  # the default Gamma 10
    np.testing.assert_array_equal(ne._gdiag, 1 / np.array(ne_gamma))
    assert pkg.model.CONTROLLER_GAINS["lagrange"]["Kv"] == (15.0, 16.0)
    # the generated C default (<prefix>_gains_default) is filled with the same numbers
    src = b.files["c/planar3pc_lagrange.c"].decode()
    body = src[src.index("_gains_default"):]
    assert "15.0" in body.split("}")[0] and "16.0" in body.split("}")[0]


@pytest.mark.parametrize("gains, key", [
    ({"lagrang": {"Kv": 3}}, "gains.lagrang"),
    ({"newton_euler": {"Kv": 3}}, "gains.newton_euler.Kv"),
    ({"computed_torque": {"Gamma": 3}}, "gains.computed_torque.Gamma"),
    ({"lagrange": {"Gamma": [1, 2, 3]}}, "gains.lagrange.Gamma"),
    ({"auto": {"bandwidth": -1}}, "gains.auto.bandwidth"),
    ({"auto": {"bandwith": 10}}, "gains.auto.bandwith"),
    ({"kv": 3}, "gains.kv"),
    ({"table": {"Kv": [1, 2, 3]}}, "gains.table.Kv"),
])
def test_bad_gains_exit_2(tmp_path, gains, key):
    path = _write(tmp_path, PLANAR3, gains)
    out = tmp_path / "out"
    r = _cli("build", str(path), "-o", str(out), "-q")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert f"{path}: {key}:" in lines[0], lines[0]
    assert not (out / "planar3").exists()


# ---- the sampled-loop check ------------------------------------------------------------------

def test_sampled_loop_check_names_the_joint(tmp_path):
    """The issue's Panda: Kv = 20 on every joint at 1 kHz breaks joint 7's loop; the build
    exits 2 with one line naming the key, the joint, the time and a Kv that passes, and
    writes nothing."""
    path = _write(tmp_path, PANDA, {"kr": 5, "Kv": 20, "Kp": 100, "Kf": 2, "Gamma": 10})
    out = tmp_path / "out"
    r = _cli("build", str(path), "-o", str(out), "-q")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    line = lines[0]
    assert f"{path}: gains.Kv: lagrange: joint panda_joint7's velocity loop Kv h / Mbar_jj = " in line, line
    assert "exceeds the sampling limit 2" in line and " at t = " in line
    assert not out.exists() or not any(out.iterdir())
    bound = float(line.split("Kv <= ")[1].split()[0])
    ratio = float(line.split("Mbar_jj = ")[1].split()[0])
    t = float(line.split(" at t = ")[1].split()[0])
    # the reported ratio is h Kv / Mbar_77 with Pinocchio's Mbar at the reported time
    from ahcgen.build import check_gains
    from ahcgen.gains.resolve import resolve_gains
    d = _derive(PANDA)
    q = _panda_on_table(d.spec, t)
    M77 = _pinocchio_surface_Mbar(d.spec, q)[5, 5]
    assert ratio == pytest.approx(20 * 0.001 / M77, rel=3e-3)

    # the suggested gain on joint 7 passes the check (the other joints as in the example);
    # 5 % more does not
    def check(kv7):
        s = load_robot(_write(tmp_path, PANDA, {"kr": 5, "Kv": [20, 20, 20, 5, 5, kv7], "Kp": 100, "Kf": 2}))
        check_gains(type(d)(resolve_gains(s, d.model, d.regressors), d.model, d.regressors,
                            d.model_kernels, d.controllers))

    check(bound)
    with pytest.raises(InputError, match="panda_joint7"):
        check(1.05 * bound)


def _contact_height(spec, model, data, q):
    import pinocchio as pin

    pin.forwardKinematics(model, data, q)
    sf = spec.constraint.surface
    return float((data.oMi[sf.joint + 1].act(sf.point_in_joint_frame()))[2])


def _panda_on_table(spec, t):
    """q at the desired q2(t) with the tool on the table z = 0.45: Newton on joint 4 with
    Pinocchio's forward kinematics (finite-difference derivative)."""
    from ahcgen.description.pinocchio_model import to_pinocchio
    from ahcgen.symbolic.trajectory import trajectory_function

    model = to_pinocchio(spec)
    data = model.createData()
    c = spec.constraint
    q = np.zeros(spec.n)
    q[list(c.independent)] = np.asarray(trajectory_function(spec)(t)[0].full()).ravel()
    q[list(c.dependent)] = c.surface.guess
    dep = c.dependent[0]
    for _ in range(50):
        z = _contact_height(spec, model, data, q) - 0.45
        dq = np.zeros(spec.n)
        dq[dep] = 1e-7
        slope = (_contact_height(spec, model, data, q + dq) - _contact_height(spec, model, data, q - dq)) / 2e-7
        q[dep] -= z / slope
        if abs(z) < 1e-13:
            break
    return q


def _pinocchio_surface_Mbar(spec, q):
    """X' M X on the surface: M from Pinocchio's crba, E = -(dz/dq1)^-1 dz/dq2 by central
    differences of Pinocchio's forward kinematics."""
    import pinocchio as pin

    from ahcgen.description.pinocchio_model import to_pinocchio

    model = to_pinocchio(spec)
    data = model.createData()
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    grad = np.zeros(spec.n)
    for i in range(spec.n):
        dq = np.zeros(spec.n)
        dq[i] = 1e-6
        grad[i] = (_contact_height(spec, model, data, q + dq) - _contact_height(spec, model, data, q - dq)) / 2e-6
    c = spec.constraint
    dep, ind = list(c.dependent), list(c.independent)
    E = -grad[ind][None, :] / grad[dep][0]
    X = np.zeros((spec.n, spec.m))
    X[dep, :] = E
    X[ind, :] = np.eye(spec.m)
    return X.T @ M @ X


def test_sampled_loop_check_newton_euler(tmp_path):
    path = _write(tmp_path, PLANAR3, {"kr": 5, "Kv": 20, "Kp": 100, "newton_euler": {"rho": 2500}})
    r = _cli("build", str(path), "-o", str(tmp_path / "out"), "-q")
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert "gains.newton_euler.rho: newton_euler: joint " in line and "rho h = 2.5 " in line, line
    assert "rho < 2000 passes" in line


def test_the_limit_is_where_the_closed_loop_diverges(built):
    """Kv at 1.1 x the per-joint limit 2 min_t Mbar_jj / h on the lightest joint diverges in
    simulation, and the failure names that joint and its loop; at 0.9 x the gain the build
    says passes (coupled loop included) the same run stays bounded."""
    from ahcgen.gains import along_trajectory
    from ahcgen.gains.sampled import passing_gain
    from ahcgen.simulate.run import Options, SimulationFailure, simulate

    b, pkg = built("planar3")
    along = along_trajectory(b.spec, b.model)
    h = b.spec.trajectory.dt
    m_min = along.diagonal.min(axis=0)
    j = int(np.argmin(m_min))  # the lightest joint
    name = b.spec.joint_names[b.spec.constraint.independent[j]]

    def run(kv_j):
        kv = [20.0] * b.spec.m
        kv[j] = kv_j
        opts = Options(controller="lagrange", duration=0.3, gains={"Kv": kv})
        return simulate(b.spec, pkg, opts, progress=False, identifiable=False)

    with pytest.raises(SimulationFailure) as exc:
        run(1.1 * 2 * m_min[j] / h)
    msg = str(exc.value)
    assert f"joint {name}'s loop diverged first" in msg, msg
    assert "likely cause: its sampled velocity loop Kv h / Mbar_jj = " in msg, msg
    kv = np.diag([20.0] * b.spec.m)
    bound = passing_gain(kv, j, along.Mbar, h)
    assert bound < 2 * m_min[j] / h  # planar3's joints are coupled: the coupled loop decides
    s = run(0.9 * bound).summary
    assert s["complete"] and s["q2_err"]["max"] <= s["q2_err"]["initial"] * 1.5


def test_oscillation_onsets():
    from ahcgen.simulate.failures import oscillation_onsets

    k = np.arange(60)
    smooth = 0.1 * np.exp(-k / 10.0)
    grow = np.where(k >= 20, 1e-3 * (-1.5) ** np.maximum(k - 20, 0), 0.0)
    later = np.where(k >= 30, 1e-3 * (-1.5) ** np.maximum(k - 30, 0), 0.0)
    onsets = oscillation_onsets(np.stack([smooth, grow + smooth, later], axis=1))
    assert onsets[0] is None
    assert onsets[2] == 30 and 20 <= onsets[1] <= 23, onsets  # the decaying part delays it a little


# ---- gains: auto -----------------------------------------------------------------------------

def test_auto_rules_against_pinocchio(tmp_path, built):
    """kr = omega/2, Kv_jj = 3/2 omega min_t Mbar_jj, Kp_jj = omega^2/4 min_t Mbar_jj with Mbar
    from Pinocchio along the sampled trajectory; Newton-Euler rho = omega, kr = omega/4; Gamma_i
    r_i^2 the same for every parameter; and the build's own check passes."""
    from ahcgen.gains.along import sample_ticks
    from ahcgen.gains.auto import base_reference

    omega = 12.0
    path = _write(tmp_path, PLANAR3, {"auto": {"bandwidth": omega}, "Kf": 2})
    d = _derive(path)
    _, pkg = built("planar3")
    md = pkg.model
    tr = d.spec.trajectory
    t = sample_ticks(tr.n_ticks) * tr.dt
    diag = []
    for tk in t:
        q2 = md.desired(tk)[0]
        q = np.zeros(md.N_JOINTS)
        q[list(md.INDEPENDENT)] = q2
        q[list(md.DEPENDENT)] = md.omega(q2)
        diag.append(np.diag(_pinocchio_Mbar(d.spec, pkg, q)))
    m_min = np.min(diag, axis=0)
    g = d.spec.gains.for_controller("lagrange")
    assert g.kr == pytest.approx(omega / 2)
    np.testing.assert_allclose(g.Kv, 1.5 * omega * m_min, rtol=1e-5)
    np.testing.assert_allclose(g.Kp, 0.25 * omega ** 2 * m_min, rtol=1e-5)
    assert d.spec.gains.for_controller("table").Kv == g.Kv
    ne = d.spec.gains.for_controller("newton_euler")
    assert ne.rho == pytest.approx(omega) and ne.kr == pytest.approx(omega / 4)
    assert d.spec.gains.for_controller("lagrange").Kf == 2.0
    ref = base_reference(np.vstack([d.regressors.base1.T, d.regressors.base2.T]), d.spec.pi_nominal())
    c = np.asarray(g.Gamma) * ref ** 2
    np.testing.assert_allclose(c, c[0], rtol=1e-4)
    from ahcgen.build import check_gains

    check_gains(d)


def test_auto_lowers_the_bandwidth_to_the_sampling_target(tmp_path):
    """A bandwidth far beyond 1/h: the automatic gains keep the coupled loop at 0.5."""
    from ahcgen.gains import along_trajectory, loop_ratios

    from ahcgen.derivation import derive

    path = _write(tmp_path, PLANAR3, {"auto": {"bandwidth": 5000}})
    printed: list[str] = []
    d = derive(load_robot(path), progress=printed.append)
    along = along_trajectory(d.spec, d.model)
    g = d.spec.gains.for_controller("lagrange")
    _, coupled = loop_ratios(np.diag(g.Kv), along.Mbar, d.spec.trajectory.dt)
    assert coupled.max() == pytest.approx(0.5, rel=1e-4)
    assert d.spec.gains.for_controller("newton_euler").rho * d.spec.trajectory.dt == pytest.approx(0.5)
    # what the build prints: the bandwidths used, read back from the gains themselves
    # (kr = omega / 2 for the Lagrange-type laws, rho = omega for Newton-Euler)
    (line,) = [s for s in printed if "automatic gains designed for" in s]
    w_lg, w_ne = 2 * g.kr, d.spec.gains.for_controller("newton_euler").rho
    assert f"computed torque at {w_lg:.4g} rad/s (lowered from 5000" in line, line
    assert f"Newton-Euler at {w_ne:.4g} rad/s (lowered from 5000" in line, line


def test_no_auto_no_change():
    """Without auto or sections the resolved gains are robot.yaml's (goldens unchanged)."""
    d = _derive(PLANAR3)
    assert d.spec.gains.resolved == ()
    assert d.spec.gains.for_controller("newton_euler") is d.spec.gains


@pytest.fixture(scope="module")
def panda_auto():
    from ahcgen.simulate.setup import prepare

    return prepare(PANDA, backend="c")


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["lagrange", "table", "newton-euler"])
def test_panda_auto_gains_converge_at_1khz(panda_auto, controller):
    """The shipped Panda (gains: auto) at 1 kHz from a 0.8 x estimate: |q2~| ends below 2 %
    of the initial error with each adaptive controller."""
    from ahcgen.simulate.run import Options, simulate

    spec, pkg, _ = panda_auto
    assert spec.gains.auto is not None and spec.trajectory.dt == 0.001
    s = simulate(spec, pkg, Options(controller=controller, backend="c", param_scale=0.8),
                 progress=False, identifiable=False).summary
    assert s["complete"]
    assert s["q2_err"]["final"] < 0.02 * s["q2_err"]["initial"], s["q2_err"]


@pytest.mark.slow
def test_panda_one_kv_diverges_at_joint_7(panda_auto):
    """The issue's run: one Kv = 20 for every Panda joint at 1 kHz (passed at run time, past
    the build's check) diverges within a few ticks; the failure names joint 7's loop and
    its ratio, and the Kv it suggests for joint 7 (with auto's Kv elsewhere) runs stably."""
    from ahcgen.simulate.run import Options, SimulationFailure, simulate

    spec, pkg, _ = panda_auto
    with pytest.raises(SimulationFailure) as exc:
        simulate(spec, pkg, Options(controller="lagrange", duration=0.1, gains={"Kv": 20.0}),
                 progress=False, identifiable=False)
    msg = str(exc.value)
    assert "joint panda_joint7's loop diverged first" in msg, msg
    assert "likely cause: its sampled velocity loop Kv h / Mbar_jj = " in msg, msg
    kv7 = float(msg.split("Kv <= ")[1].split()[0])
    kv = list(pkg.model.CONTROLLER_GAINS["lagrange"]["Kv"])
    kv[-1] = 0.9 * kv7
    s = simulate(spec, pkg, Options(controller="lagrange", duration=0.1, gains={"Kv": kv}),
                 progress=False, identifiable=False).summary
    assert s["complete"] and s["dq2_err"]["max"] < 10.0
