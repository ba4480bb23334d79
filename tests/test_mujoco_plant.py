"""ahcgen simulate --plant mujoco: the robot in MuJoCo with its surface and a soft contact.

- the MuJoCo model's M(q), gravity and Coriolis torques equal the generated model's
  M(q), G(q), C(q, dq) dq (planar3_wall, Panda; 1e-9 relative);
- a static press with the generated lambda_from_force gives back the commanded force,
  with the penetration f / k (plane), and the sphere form converts MuJoCo's normal force
  to the multiplier of phi (f = F / |grad phi|);
- closed loop, generated Lagrange controller (C backend), paper's force law: the motion
  tracks and the force settles a few newtons from f_d (issue 12's point; the numbers
  asserted are the measured ones with margin), penetration ~ f / k;
- the force noise is seeded and reproducible, delayed feedback runs;
- bad input exits 2 with one line (a phi that is neither a plane nor a sphere, an omega
  robot, mujoco missing, a bad contact key).
"""
from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from helpers import EXAMPLES, SURFACES, CliResult, cli_env, one_line_error, run_cli, write_variant  # noqa: E402

from ahcgen.description.load import load_robot  # noqa: E402
from ahcgen.simulate import Options, simulate  # noqa: E402
from ahcgen.simulate.mujoco_model import Plane, Sphere, full_mass_matrix  # noqa: E402
from ahcgen.simulate.mujoco_plant import MujocoPlant, start_state, surfaces_of  # noqa: E402
from ahcgen.simulate.setup import prepare  # noqa: E402


@pytest.fixture(scope="module")
def packages():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = prepare(SURFACES[name], backend="c")[:2]
        return cache[name]

    return get


def plant_at_start(spec, md, substeps=10):
    q0, dq0 = start_state(md, md.desired(0.0), 0.0)
    plant = MujocoPlant(spec, md, float(md.DT), substeps, q0)
    return plant, q0


# ---- the model: inertias and surfaces ------------------------------------------------------

@pytest.mark.parametrize("name", ["planar3_wall", "panda"])
def test_mass_matrix_and_bias_equal_the_generated_model(packages, name):
    spec, pkg = packages(name)
    md = pkg.model
    plant, _ = plant_at_start(spec, md)
    model, data = plant.model, plant.data
    assert model.nq == model.nv == spec.n and np.all(model.dof_armature == 0)
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, spec.n)
        dq = rng.uniform(-1, 1, spec.n)
        plant.reset(q, np.zeros(spec.n))
        mujoco.mj_forward(model, data)
        M = np.asarray(md.M(q))
        assert np.abs(full_mass_matrix(model, data) - M).max() <= 1e-9 * np.abs(M).max()
        G = np.asarray(md.G(q))
        assert np.abs(data.qfrc_bias - G).max() <= 1e-9 * max(np.abs(G).max(), 1.0)
        plant.reset(q, dq)
        mujoco.mj_forward(model, data)
        bias = G + np.asarray(md.C(q, dq)) @ dq
        assert np.abs(data.qfrc_bias - bias).max() <= 1e-9 * max(np.abs(bias).max(), 1.0)


def test_surfaces_from_the_robot_yaml(packages):
    (plane,) = surfaces_of(load_robot(SURFACES["planar3_wall"]))
    assert isinstance(plane, Plane) and plane.normal == (-1.0, 0.0, 0.0)  # towards phi > 0
    (table,) = surfaces_of(load_robot(SURFACES["panda"]))
    assert table.normal == (0.0, 0.0, 1.0) and table.offset == pytest.approx(0.45)
    groove = surfaces_of(load_robot(SURFACES["ur6_groove"]))
    assert len(groove) == 2 and all(isinstance(s, Plane) for s in groove)


def press(plant, q0, tau_of, seconds=1.5):
    """Hold tau_of(q) minus a joint damping that takes out the motion (D h / M_jj = 0.3);
    returns the force sensed at the end and the final q."""
    plant.reset(q0, np.zeros(q0.size))
    mujoco.mj_forward(plant.model, plant.data)
    h = plant.timestep * plant.substeps
    D = 0.3 * np.diag(full_mass_matrix(plant.model, plant.data)) / h
    tau = np.zeros(q0.size)
    for _ in range(int(round(seconds / h))):
        q, dq = plant.state()
        plant.sense(tau)
        tau = tau_of(q) - D * dq
        assert plant.advance(tau) is None
    q, dq = plant.state()
    f, touching, _ = plant.sense(tau)
    assert touching and np.abs(dq).max() < 1e-5
    return f, q


@pytest.mark.parametrize("name,f_d", [("planar3_wall", [5.0]), ("panda", [10.0]), ("ur6_groove", [10.0, 15.0])])
def test_static_press_measures_the_commanded_force(packages, name, f_d):
    """tau = G(q) - A'lambda_d, lambda_d = lambda_from_force(q, f_d) (the generated model's
    sign convention: f > 0 when the surface pushes towards phi > 0): MuJoCo's contact
    carries exactly f_d, and the point sits f_d / k inside the surface (the groove: two
    planes, f = (N'N)^-1 N' F component by component)."""
    spec, pkg = packages(name)
    md = pkg.model
    plant, q0 = plant_at_start(spec, md)
    dep, ind = list(md.DEPENDENT), list(md.INDEPENDENT)

    def tau_of(q):
        lam = np.asarray(md.lambda_from_force(q, np.array(f_d)), dtype=float)
        tau = np.array(md.G(q), dtype=float)
        tau[dep] -= lam
        tau[ind] += np.asarray(md.E(q)).T @ lam
        return tau

    f, q = press(plant, q0, tau_of)
    np.testing.assert_allclose(f, f_d, rtol=1e-4)
    np.testing.assert_allclose(-np.asarray(md.phi(q)), np.array(f_d) / spec.contact.stiffness, rtol=0.01)


def sphere_robot(tmp_path, phi: str, stiffness=5e4):
    return load_robot(write_variant(tmp_path, SURFACES["planar3_wall"], {
        "constraint.surface.phi": [phi], "contact": {"stiffness": stiffness, "damping_ratio": 1.0}},
        filename="planar3_ball.yaml"))


@pytest.mark.parametrize("form,grad", [("sqrt((x - 1.25)**2 + (y - Y0)**2 + z**2) - 0.3", 1.0),
                                       ("(x - 1.25)**2 + (y - Y0)**2 + z**2 - 0.09", 0.6)],
                         ids=["distance", "quadratic"])
def test_sphere_surface_press(tmp_path, form, grad):
    """A ball touched from outside by planar3's tip: pushed with F newtons along the
    inward normal, the sensed f is F / |grad phi| (the multiplier of phi)."""
    q0 = np.array([0.6, -0.9, 0.0])
    q0[2] = math.acos((0.95 - 0.5 * math.cos(0.6) - 0.4 * math.cos(-0.3)) / 0.3) - 0.6 + 0.9
    y0 = 0.5 * math.sin(0.6) + 0.4 * math.sin(-0.3) + 0.3 * math.sin(q0.sum())
    spec = sphere_robot(tmp_path, form.replace("Y0", repr(y0)))
    (ball,) = surfaces_of(spec)
    assert isinstance(ball, Sphere) and ball.radius == pytest.approx(0.3)
    plant = MujocoPlant(spec, None, 1e-3, 10, q0)
    assert plant.model.geom_size[plant.model.geom("surface0").id, 0] == pytest.approx(0.3 - 0.005)
    F = 4.0
    jac = np.zeros((3, spec.n))
    bid = plant.model.geom_bodyid[plant.tool]

    def tau_of(q):
        p = plant.data.geom_xpos[plant.tool].copy()
        n = (p - np.array(ball.centre)) / np.linalg.norm(p - np.array(ball.centre))
        mujoco.mj_jac(plant.model, plant.data, jac, None, p, bid)
        return plant.data.qfrc_bias - jac.T @ (F * n)  # qfrc_bias at rest = G(q)

    f, q = press(plant, q0, tau_of, seconds=1.0)
    assert f[0] == pytest.approx(F / grad, rel=1e-3)
    p = plant.data.geom_xpos[plant.tool]
    depth = 0.3 - np.linalg.norm(p - np.array(ball.centre))
    assert depth == pytest.approx(F / 5e4, rel=0.02)


# ---- closed loop -------------------------------------------------------------------------

def run(packages, name, **kw):
    spec, pkg = packages(name)
    opts = Options(controller=kw.pop("controller", "lagrange"), backend="c", plant="mujoco", **kw)
    return simulate(spec, pkg, opts, progress=False, identifiable=False)


#: measured (issue 12): the paper's law at the examples' Kf = 2 on a 1e5 N/m contact
#: leaves 2.9 N (planar3_wall) and 4.3 N (Panda) of steady force error after 4 s
CLOSED_LOOP = {"planar3_wall": dict(q2=0.05, force=(1.5, 4.5)),
               "panda": dict(q2=0.04, force=(2.5, 6.0))}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CLOSED_LOOP))
def test_closed_loop_tracks_and_presses(packages, name):
    r = run(packages, name, duration=4.0)
    s = r.summary
    want = CLOSED_LOOP[name]
    assert s["complete"] and s["plant"] == "mujoco" and s["force_feedback"] == "sampled"
    assert s["q2_err"]["final_over_initial"] < want["q2"], s["q2_err"]
    low, high = want["force"]
    assert low < s["lambda_err"]["steady_rms"] < high, s["lambda_err"]
    mj = s["mujoco"]
    assert mj["liftoff_ticks_after_0.2s"] == 0 and mj["contact_lost_s"] < 0.02
    # the soft contact: q leaves phi = 0 by f / k (unit gradient), not by rounding
    assert mj["penetration_steady_mean"] == pytest.approx(mj["penetration_f_over_k"], rel=0.03)
    assert 1e-5 < s["surface"]["max_abs_phi"] < 1e-3
    assert "residual_2_3" not in s and not s["V"]["claimed_non_increasing"]
    # the recorded force is MuJoCo's; the controller got the same without noise/delay
    assert mj["force_measurement_error_max"] == 0.0
    assert np.all(r.series["lam"] >= 0)


def test_force_noise_is_seeded_and_delay_runs(packages):
    a = run(packages, "planar3_wall", duration=0.3, force_noise=0.5, seed=7)
    b = run(packages, "planar3_wall", duration=0.3, force_noise=0.5, seed=7)
    c = run(packages, "planar3_wall", duration=0.3, force_noise=0.5, seed=8)
    np.testing.assert_array_equal(a.series["tau"], b.series["tau"])
    assert np.abs(a.series["tau"] - c.series["tau"]).max() > 0
    noise = a.series["lam_fed"] - a.series["lam"]
    assert 0.4 < noise.std() < 0.6 and a.summary["mujoco"]["force_noise"] == 0.5
    d = run(packages, "planar3_wall", duration=0.3, force_feedback="delayed")
    assert d.summary["force_feedback"] == "delayed" and d.summary["complete"]
    np.testing.assert_array_equal(d.series["lam_fed"][1:], d.series["lam"][:-1])


# ---- bad input ---------------------------------------------------------------------------

def _cli(*args):
    return run_cli(*args, in_process=False, timeout=120)


def _cli_without_mujoco(*args):
    """``ahcgen ARGS`` in a subprocess that cannot import mujoco."""
    code = ("import sys; sys.modules['mujoco'] = None; from ahcgen.cli import main; "
            "sys.argv = ['ahcgen', *sys.argv[1:]]; main()")
    r = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True, text=True,
                       env=cli_env(), timeout=120)
    return CliResult(r.returncode, r.stdout, r.stderr, r.stdout + r.stderr)


def _variant(tmp_path, edit, name="variant"):
    return write_variant(tmp_path, SURFACES["planar3_wall"], edit, filename=f"{name}.yaml")


def test_cli_refuses_other_surfaces_and_omega(tmp_path):
    cylinder = _variant(tmp_path, lambda d: d["constraint"]["surface"].update(phi=["sqrt((x - 1.25)**2 + y**2) - 0.3"]))
    procs = {
        "cylinder": _cli("simulate", cylinder, "--controller", "lagrange", "--plant", "mujoco"),
        "omega": _cli("simulate", EXAMPLES["planar3"], "--controller", "lagrange", "--plant", "mujoco"),
        "missing": _cli_without_mujoco("simulate", SURFACES["planar3_wall"], "--controller", "lagrange",
                                       "--plant", "mujoco"),
        "noise on rigid": _cli("simulate", SURFACES["planar3_wall"], "--controller", "lagrange",
                               "--force-noise", "0.5"),
        "negative seed": _cli("simulate", SURFACES["planar3_wall"], "--controller", "lagrange", "--plant", "mujoco",
                              "--seed", "-1"),
        "contact key": _cli("simulate", _variant(tmp_path, lambda d: d.update(contact={"stifness": 1e5}), "typo"),
                            "--controller", "lagrange", "--plant", "mujoco"),
    }
    one_line_error(procs["cylinder"], "constraint.surface.phi[0]", "plane", "sphere")
    one_line_error(procs["omega"], "constraint.omega", "--plant mujoco")
    one_line_error(procs["missing"], "pip install 'ahcgen[mujoco]'")
    one_line_error(procs["noise on rigid"], "--force-noise", "--plant mujoco")
    one_line_error(procs["contact key"], "contact.stifness", "unknown key")
    one_line_error(procs["negative seed"], "--seed")


@pytest.mark.parametrize("contact,key", [({"stiffness": 0}, "contact.stiffness"),
                                         ({"stiffness": 1e12}, "contact.stiffness"),
                                         ({"damping_ratio": -1}, "contact.damping_ratio"),
                                         ({"friction": "inf"}, "contact.friction"),
                                         ({"friction": 20}, "contact.friction"),
                                         ([1, 2], "contact")])
def test_contact_key_validation(tmp_path, contact, key):
    from ahcgen.errors import InputError

    path = _variant(tmp_path, lambda d: d.update(contact=contact))
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert info.value.key == key and "\n" not in str(info.value)


def test_contact_defaults_and_values(tmp_path):
    spec = load_robot(SURFACES["planar3_wall"])
    assert (spec.contact.stiffness, spec.contact.damping_ratio, spec.contact.friction) == (1e5, 1.0, 0.0)
    spec = load_robot(_variant(tmp_path, lambda d: d.update(contact={"stiffness": "2e4", "friction": 0.3})))
    assert (spec.contact.stiffness, spec.contact.damping_ratio, spec.contact.friction) == (2e4, 1.0, 0.3)
    plant = MujocoPlant(spec, None, 1e-3, 10, np.array([0.6, -0.9, 1.3]))
    tool = plant.tool
    assert plant.model.geom_condim[tool] == 3 and plant.model.geom_friction[tool, 0] == pytest.approx(0.3)


def test_unstable_run_stops_with_a_reason(packages, tmp_path, monkeypatch):
    """The groove at Kf = 1.8 (outside the paper law's band on this contact) stops within
    a few ticks with SimulationFailure and its partial result; MuJoCo's own warning goes
    into the reason, not into MUJOCO_LOG.TXT in the working directory."""
    from ahcgen.simulate.failures import SimulationFailure

    monkeypatch.chdir(tmp_path)
    with pytest.raises(SimulationFailure) as info:
        run(packages, "ur6_groove", kf=1.8, gains={"Gamma": 1}, duration=0.2)
    exc = info.value
    assert exc.t < 0.1 and exc.result.summary["plant"] == "mujoco" and not exc.result.summary["complete"]
    assert exc.where.startswith(("MuJoCo", "dq2[", "tau[")), exc
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert mujoco.get_mju_user_warning() is None  # the handler is restored
