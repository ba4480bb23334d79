"""Closed loop on the true plant (ahcgen.simulate): the theorems of the paper happen.

Setups per robot (SETUPS): the shipped gains for planar3; for scara4 and ur6 the gains of
the light distal joints are scaled to their reduced inertia, because Kv = 20 I with a
1 ms zero-order hold is unstable on a 1.3e-3 (scara4 q4) or 1.3e-4 kg m^2 (ur6 wrist_3)
joint: Kv h / Mbar_jj = 16 and 150 > 2 (see docs/simulate.md)."""
from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from helpers import EXAMPLES, SHIPPED, run_cli

from ahcgen.simulate import Options, SimulationFailure, simulate
from ahcgen.simulate.plant import Plant

SCARA = {"Kv": [20, 20, 1], "Kp": [100, 100, 5]}
UR6 = {"Kv": [20, 20, 20, 2, 0.1], "Kp": [100, 100, 100, 10, 0.5]}
#: (duration, options) per (robot, controller) that reach 2% of the initial error
SETUPS = {
    ("planar3", "lagrange"): (5.0, dict(initial_error=0.1, param_scale=0.8)),
    ("planar3", "table"): (5.0, dict(initial_error=0.1, param_scale=0.8)),
    ("planar3", "newton-euler"): (3.0, dict(initial_error=0.1, param_scale=0.8, gains={"Gamma": 1})),
    ("scara4", "lagrange"): (5.0, dict(initial_error=0.1, param_scale=0.8, gains=SCARA)),
    ("scara4", "table"): (5.0, dict(initial_error=0.1, param_scale=0.8, gains=SCARA)),
    ("scara4", "newton-euler"): (6.0, dict(initial_error=0.1, param_scale=0.8, gains={"Gamma": 1, "rho": 20})),
    ("ur6", "lagrange"): (6.0, dict(initial_error=0.1, param_scale=0.9, gains=UR6 | {"Gamma": 1})),
    ("ur6", "table"): (6.0, dict(initial_error=0.1, param_scale=0.9, gains=UR6 | {"Gamma": 1})),
    # ur6 Newton-Euler from a wrong estimate: with a scalar Gamma the light wrist links'
    # estimates move too fast for the 1 ms hold (docs/simulate.md); a per-parameter Gamma
    # scaled to the nominal magnitudes, Gamma_ik = 1 / max(|pi_ik|, 1e-3)^2, converges
    ("ur6", "newton-euler"): (8.0, dict(initial_error=0.1, param_scale=0.9, gains={"Gamma": "scaled"})),
}


def scaled_gamma(pkg, gamma=1.0, floor=1e-3):
    """One diagonal Gamma_i per link: each parameter adapts on the scale of its nominal value."""
    pi = np.asarray(pkg.model.PI_NOMINAL).reshape(-1, 10)
    return [np.diag(gamma / np.maximum(np.abs(row), floor) ** 2) for row in pi]


def _options(pkg, controller, duration, kw):
    kw = dict(kw)
    if kw.get("gains", {}).get("Gamma") == "scaled":
        kw["gains"] = kw["gains"] | {"Gamma": scaled_gamma(pkg)}
    return Options(controller=controller, duration=duration, **kw)
FAST = {("planar3", "lagrange"), ("planar3", "newton-euler")}


@pytest.fixture(scope="module")
def runs(built):
    """(robot, controller) -> Result, each simulated once per module."""
    cache = {}

    def get(name, controller):
        if (name, controller) not in cache:
            b, pkg = built(name)
            duration, kw = SETUPS[(name, controller)]
            cache[(name, controller)] = simulate(b.spec, pkg, _options(pkg, controller, duration, kw),
                                                 progress=False)
        return cache[(name, controller)]

    return get


def _params():
    out = []
    for key in SETUPS:
        marks = () if key in FAST else (pytest.mark.slow,)
        out.append(pytest.param(*key, id="-".join(key), marks=marks))
    return out


@pytest.mark.parametrize("name, controller", _params())
def test_position_error_below_two_percent(runs, name, controller):
    s = runs(name, controller).summary
    assert s["complete"]
    assert s["q2_err"]["final"] < 0.02 * s["q2_err"]["initial"], s["q2_err"]


@pytest.mark.parametrize("name, controller", [p for p in _params() if p.values[1] != "table"])
def test_lyapunov_non_increasing(runs, name, controller):
    """Theorems 3.2 and 3.5: V never rises beyond the per-tick sample-and-hold tolerance."""
    V = runs(name, controller).summary["V"]
    assert not V["rose"], V
    assert V["final"] < V["initial"]


@pytest.mark.parametrize("name, controller", _params())
def test_constraint_residual_at_rounding(runs, name, controller):
    s = runs(name, controller).summary
    assert s["residual_2_3"]["relative"] < 1e-12, s["residual_2_3"]
    assert s["force_loop_mismatch"] < 1e-9


def test_force_error_scales_as_one_over_kf(built):
    b, pkg = built("planar3")
    err = {}
    for kf in (0.5, 5.0):
        r = simulate(b.spec, pkg, Options(controller="lagrange", duration=1.5, kf=kf, initial_error=0.1),
                     progress=False, identifiable=False)
        err[kf] = r.summary["lambda_err"]["steady_max"]
    ratio = err[0.5] / err[5.0]
    assert 7 <= ratio <= 13, (err, ratio)


def test_delayed_force_feedback_diverges_beyond_two(built):
    b, pkg = built("planar3")
    r = simulate(b.spec, pkg, Options(controller="lagrange", duration=0.5, kf=1.5, force_feedback="delayed"),
                 progress=False, identifiable=False)
    assert r.summary["lambda_err"]["final"] < 5
    with pytest.raises(SimulationFailure) as exc:
        simulate(b.spec, pkg, Options(controller="lagrange", duration=0.5, kf=2.5, force_feedback="delayed"),
                 progress=False, identifiable=False)
    assert "lambda~" in exc.value.where and "diverged" in exc.value.why
    assert exc.value.tick < 200  # |1 - Kf| = 1.5 per tick


PE_YAML = """\
name: planar3pe
gravity: [0, -9.81, 0]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q2, type: revolute, a: 0.5, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q3, type: revolute, a: 0.4, alpha: 0.0, d: 0.0, offset: 0.0}
links:
  - {mass: 3.0, com: [0.25, 0, 0], inertia: {xx: 0.002, yy: 0.0625, zz: 0.0625, xy: 0, xz: 0, yz: 0}}
  - {mass: 2.0, com: [0.2, 0, 0], inertia: {xx: 0.001, yy: 0.026667, zz: 0.026667, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0.15, 0, 0], inertia: {xx: 0.0005, yy: 0.0075, zz: 0.0075, xy: 0, xz: 0, yz: 0}}
constraint:
  dependent: [q3]
  omega: {q3: "acos((0.95 - 0.5*cos(q1) - 0.4*cos(q1 + q2))/0.3) - q1 - q2"}
trajectory:
  q2d:
    q1: "0.6 + 0.12*sin(1.1*t) + 0.06*sin(2.9*t) + 0.03*sin(4.7*sqrt(2)*t)"
    q2: "-0.9 + 0.15*sin(1.7*t + 0.5) + 0.06*cos(3.3*t) + 0.03*sin(sqrt(3)*3*t)"
  lambda_d: {q3: "5 + sin(t)"}
  duration: 20.0
  dt: 0.001
gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 0.02, sigma: 1, rho: 5}
"""


@pytest.mark.slow
def test_persistent_excitation_identifies_the_parameters(tmp_path):
    """Theorem 3.2 (PE): the parameter error shrinks in the directions the desired path
    excites.  The Gram matrix of the desired regressor, int Wd' Wd dt over the 20 s, is
    full rank (PE) but badly conditioned (~5e4), so the well-excited directions (eigenvalue
    > 1 % of the largest) converge within the run and the weak ones much more slowly."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot

    path = tmp_path / "planar3pe.yaml"
    path.write_text(PE_YAML)
    spec = load_robot(path)
    write_atomically(build(spec).files, tmp_path / "gen" / spec.name)
    pkg = load(tmp_path / "gen" / spec.name)
    r = simulate(spec, pkg, Options(controller="lagrange", duration=20.0, initial_error=0.05, param_scale=0.5),
                 progress=False)
    Wd = pkg.load_table().Wd
    ev, U = np.linalg.eigh(np.einsum("kij,kil->jl", Wd, Wd) * pkg.model.DT)
    assert ev[0] > 0  # persistently exciting over the run
    B = U[:, ev > 1e-2 * ev[-1]]
    err = np.linalg.norm((r.series["est"] - np.array(r.names["true_parameters"])) @ B, axis=1)
    p = r.summary["param_err"]
    print("\nPE: |theta~| in the %d best-excited directions %.4g -> %.4g over 20 s; identifiable (%d of %d) "
          "%.4g -> %.4g; Gram eigenvalues %.3g .. %.3g"
          % (B.shape[1], err[0], err[-1], p["identifiable_dimension"], p["dimension"], p["identifiable_initial"],
             p["identifiable_final"], ev[0], ev[-1]))
    assert err[-1] < 0.5 * err[0]
    assert not r.summary["V"]["rose"]
    assert r.summary["V"]["final"] < 0.1 * r.summary["V"]["initial"]


def _c_available(pkg):
    try:
        pkg.LagrangeController(backend="c")
    except Exception:
        return False
    return True


@pytest.mark.parametrize("name", SHIPPED)
@pytest.mark.parametrize("controller", ["lagrange", "table", "newton-euler"])
def test_c_and_python_backends_agree(built, name, controller):
    b, pkg = built(name)
    if not _c_available(pkg):
        pytest.skip("the C backend is not available in this build")
    duration, kw = SETUPS[(name, controller)]
    out = {}
    for backend in ("python", "c"):
        out[backend] = simulate(b.spec, pkg, _options(pkg, controller, 0.3, kw | {"backend": backend}),
                                progress=False, identifiable=False).series
    for key in ("q2t", "dq2t", "lam", "tau", "est"):
        a, c = out["python"][key], out["c"][key]
        assert np.abs(a - c).max() <= 1e-9 * max(1.0, np.abs(a).max()), key


def test_plant_residual_and_force_against_pinocchio(built):
    """The plant's ddq, lambda satisfy (2.3) with Pinocchio's rnea, at random states."""
    b, pkg = built("scara4")
    plant = Plant(b.spec, pkg.model)
    rng = np.random.default_rng(3)
    md = pkg.model
    for _ in range(10):
        q2 = md.desired(rng.uniform(0, 10))[0] + rng.normal(scale=0.05, size=md.N_INDEPENDENT)
        dq2 = rng.normal(size=md.N_INDEPENDENT)
        tau = rng.normal(scale=5, size=md.N_JOINTS)
        st = plant.evaluate(q2, dq2, tau, check_condition=True)
        assert np.abs(plant.residual(st, tau, st.lam)).max() < 1e-11
        # the constraint holds to second order: ddq1 = E ddq2 + F dq2
        assert np.allclose(st.ddq[plant.dep], st.E @ st.ddq2 + md.F(q2, dq2) @ dq2)


# ---- the command line -------------------------------------------------------------------------

def _cli(args, tmp_path, monkeypatch):
    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path / "cache"))
    return run_cli(*args)


def test_cli_summary_json_csv_plot(tmp_path, monkeypatch):
    out_csv, out_png = tmp_path / "run.csv", tmp_path / "run.png"
    res = _cli(["simulate", str(EXAMPLES["planar3"]), "--controller", "newton-euler", "--duration", "0.3",
                "--json", "--csv", str(out_csv), "--plot", str(out_png)], tmp_path, monkeypatch)
    assert res.returncode == 0, res.output
    s = json.loads(res.stdout)
    assert s["ticks"] == 301 and s["controller"] == "newton-euler"
    rows = list(csv.reader(out_csv.open()))
    assert len(rows) == 302 and rows[0][:2] == ["t", "tick"]
    _assert_figure(out_png, (1045, 1210))  # 11 x 9.5 in at 110 dpi (plots.plot_result)
    res = _cli(["simulate", str(EXAMPLES["planar3"]), "--controller", "lagrange", "--duration", "0.05"],
               tmp_path, monkeypatch)
    assert res.returncode == 0 and "|q2~|" in res.stdout and "residual of (2.3)" in res.stdout


def _assert_figure(path, shape):
    """A PNG of ``shape`` (rows, columns) pixels with drawn content: not one flat colour,
    and a real share of non-white pixels (axes, curves, text)."""
    import matplotlib.image

    img = matplotlib.image.imread(path)
    assert img.shape[:2] == shape, img.shape
    rgb = img[..., :3]
    assert rgb.std() > 0.05
    assert (rgb.min(axis=2) < 0.9).mean() > 0.02


@pytest.mark.parametrize("args, key", [
    (["--duration", "-1"], "--duration"),
    (["--param-scale", "0"], "--param-scale"),
    (["--kf", "-2"], "--kf"),
    (["--gain", "Kq=3"], "--gain"),
    (["--controller", "table", "--duration", "50"], "--duration"),
])
def test_cli_bad_options_exit_2(tmp_path, monkeypatch, args, key):
    base = ["simulate", str(EXAMPLES["planar3"])]
    if "--controller" not in args:
        base += ["--controller", "lagrange"]
    res = _cli(base + args, tmp_path, monkeypatch)
    assert res.returncode == 2, res.output
    assert key in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_cli_bad_yaml_exit_2(tmp_path, monkeypatch):
    bad = tmp_path / "bad.yaml"
    bad.write_text(EXAMPLES["planar3"].read_text().replace("Kv: 20", "Kv: -20"))
    res = _cli(["simulate", str(bad), "--controller", "lagrange"], tmp_path, monkeypatch)
    assert res.returncode == 2 and "gains" in res.stderr


def _failing_run(tmp_path, monkeypatch, args, yaml_text=None):
    path = EXAMPLES["planar3"]
    if yaml_text is not None:
        path = tmp_path / "variant.yaml"
        path.write_text(yaml_text)
    out_csv = tmp_path / "partial.csv"
    res = _cli(["simulate", str(path), "--csv", str(out_csv)] + args, tmp_path, monkeypatch)
    rows = list(csv.reader(out_csv.open())) if out_csv.exists() else []
    return res, rows


def test_cli_leaving_the_constraint_region_exits_1(tmp_path, monkeypatch):
    """The desired path drives the wrist past the wall's reach, so the acos argument of
    Omega leaves [-1, 1] mid-run.  (A robot.yaml with such a path is refused by the build,
    whose tables check the domain, so the path is substituted in the loop.)"""
    from ahcgen.simulate.adapter import ControllerAdapter

    real = ControllerAdapter.desired

    def runaway(self, k):
        q2d, dq2d, ddq2d, lam_d = real(self, k)
        t = k * self.dt
        return q2d + np.array([0.8 * t, 0.0]), dq2d + np.array([0.8, 0.0]), ddq2d, lam_d

    monkeypatch.setattr(ControllerAdapter, "desired", runaway)
    res, rows = _failing_run(tmp_path, monkeypatch, ["--controller", "lagrange", "--duration", "3"])
    assert res.returncode == 1, res.output
    msg = res.stderr
    assert "simulation stopped at t = " in msg and "(tick " in msg
    # near the edge E, hence the force, grow without bound; whichever trips first, the
    # message names the acos of Omega and the region
    assert "constraint's valid region" in msg and "acos" in msg and "Omega[q3]" in msg
    assert len(rows) > 10  # the partial time series is kept
    assert float(rows[-1][0]) < 3.0


def test_cli_divergence_exits_1(tmp_path, monkeypatch):
    res, rows = _failing_run(tmp_path, monkeypatch, ["--controller", "lagrange", "--duration", "1", "--kf", "2.5",
                                                     "--force-feedback", "delayed"])
    assert res.returncode == 1, res.output
    assert "diverged" in res.stderr and "lambda~[q3]" in res.stderr and "tick" in res.stderr
    assert len(rows) > 2


def test_cli_singular_mbar_exits_1(tmp_path, monkeypatch):
    """A plant whose inertia degenerates mid-run (forced: the physical inputs keep M > 0)."""
    from ahcgen.simulate import plant as plant_mod

    real = plant_mod.Plant.mass_matrix
    calls = {"n": 0}

    def degenerate(self, q):
        calls["n"] += 1
        M = real(self, q)
        return np.outer(M[:, 0], M[:, 0]) / M[0, 0] if calls["n"] > 200 else M  # rank one

    monkeypatch.setattr(plant_mod.Plant, "mass_matrix", degenerate)
    res, rows = _failing_run(tmp_path, monkeypatch, ["--controller", "lagrange", "--duration", "1"])
    assert res.returncode == 1, res.output
    assert "Mbar" in res.stderr and "tick" in res.stderr
    assert len(rows) > 10


def test_cli_nan_exits_1(tmp_path, monkeypatch):
    from ahcgen.simulate import plant as plant_mod

    real = plant_mod.Plant.evaluate
    calls = {"n": 0}

    def poisoned(self, q2, dq2, tau, check_condition=False, con=None):
        calls["n"] += 1
        st = real(self, q2, dq2, tau, check_condition, con)
        if calls["n"] > 120:
            st.ddq2 = st.ddq2 * math.nan
        return st

    monkeypatch.setattr(plant_mod.Plant, "evaluate", poisoned)
    res, rows = _failing_run(tmp_path, monkeypatch, ["--controller", "table", "--duration", "1"])
    assert res.returncode == 1, res.output
    assert ("not a number" in res.stderr or "not finite" in res.stderr) and "tick" in res.stderr
    assert len(rows) > 10


@pytest.mark.parametrize("name, controller", _params())
def test_the_summary_warns_when_the_force_or_the_motion_has_not_settled(runs, name, controller):
    """steady_desired_rms is the rms of |lambda_d| over the last 20 % (recomputed here from
    the run's series), and the summary warns exactly when the steady force error exceeds
    STEADY_FORCE_WARNING of it: on the run's own summary as its numbers say, and on the same
    summary with the error set below and above that fraction."""
    from ahcgen.simulate.summary import STEADY_FORCE_WARNING, format_summary

    r = runs(name, controller)
    s, a = r.summary, r.series
    tail = a["t"] >= 0.8 * a["t"][-1]
    lam_d = np.linalg.norm(np.asarray(a["lam_d"]).reshape(len(a["t"]), -1), axis=1)[tail]
    assert s["lambda_err"]["steady_desired_rms"] == pytest.approx(np.sqrt(np.mean(lam_d ** 2)), rel=1e-12)
    lm = s["lambda_err"]
    warned = lm["steady_rms"] > STEADY_FORCE_WARNING * lm["steady_desired_rms"]
    assert ("warning: the force has not settled" in format_summary(s)) == warned, lm
    for factor, expected in ((0.8, False), (1.2, True)):
        edited = {**s, "lambda_err": {**lm, "steady_rms": factor * STEADY_FORCE_WARNING * lm["steady_desired_rms"]}}
        assert ("warning: the force has not settled" in format_summary(edited)) == expected, factor
    # the motion's warning the same way: final |q2~| over POSITION_WARNING of the initial
    from ahcgen.simulate.summary import POSITION_WARNING

    q = s["q2_err"]
    assert ("warning: the motion has not converged" in format_summary(s)) == (q["final_over_initial"] > POSITION_WARNING)
    for ratio, expected in ((0.9 * POSITION_WARNING, False), (1.1 * POSITION_WARNING, True)):
        edited = {**s, "q2_err": {**q, "final_over_initial": ratio}}
        assert ("warning: the motion has not converged" in format_summary(edited)) == expected, ratio
