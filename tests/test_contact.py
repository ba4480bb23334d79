"""Issue 12's acceptance on MuJoCo's soft contact (docs/contact.md): the paper's force law at
its best stable Kf against the integral law (docs/theory.md section 9), on the Panda's table
and on the planar3 wall written as a surface.

- paper law: a sweep of Kf; the best stable one's steady force error (last 20 % of the run)
  is measured, not assumed;
- integral law (the build's default gains, Kf = 1): steady force error at least 10 times
  smaller than that, |q2~| below 2 % of the initial error at the end of the trajectory, no
  contact lost after the first 0.2 s, from a 0.8 x parameter estimate; the same with 0.5 N
  of Gaussian noise on the measured force;
- the JSON summary carries plant, force_law, lambda_err.steady_rms / steady_max (newtons)
  and contact_lost_s, through the command line a held-out robot would be run with.
"""
from __future__ import annotations

import json

import pytest

pytest.importorskip("mujoco")

from helpers import SURFACES, run_cli  # noqa: E402

from ahcgen.simulate import Options, simulate  # noqa: E402
from ahcgen.simulate.failures import SimulationFailure  # noqa: E402
from ahcgen.simulate.setup import prepare  # noqa: E402

#: the paper law's Kf swept upward until the sampled loop loses the contact (its band is
#: roughly 1 < Kf < 1 + 1/(zeta theta), docs/theory.md 9.2: 2.5 for planar3, 7 for the Panda)
KF_SWEEP = (1.0, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 10.0)
SWEEP_SECONDS = 3.0
#: robot -> the controllers run with the integral law, with gains.  Tracking to 2 % in 10 s
#: needs faster adaptation than robot.yaml's Gamma = 10 on the planar3 wall (7.8 % at 10 s
#: with it, under either force law: the force law does not touch the motion), and a larger rho
#: and a smaller Gamma for the Panda's Newton-Euler controller
CASES = {
    "planar3_wall": {"lagrange": {"Gamma": 1.0}},
    "panda": {"lagrange": {}, "newton-euler": {"Gamma": 1.0, "rho": 20.0}},
}


@pytest.fixture(scope="module")
def packages():
    cache = {}

    def get(name, law):
        if (name, law) not in cache:
            cache[name, law] = prepare(SURFACES[name], backend="c", force_law=law)[:2]
        return cache[name, law]

    return get


def run(packages, name, law, **kw):
    spec, pkg = packages(name, law)
    opts = Options(backend="c", plant="mujoco", **kw)
    return simulate(spec, pkg, opts, progress=False).summary


def best_paper_law(packages, name):
    """(Kf, steady rms) of the paper law's best stable Kf: complete, in contact after 0.2 s.
    The sweep stops at the first Kf that is not (the stable band is an interval)."""
    results = {}
    for kf in KF_SWEEP:
        try:
            s = run(packages, name, "paper", controller="lagrange", duration=SWEEP_SECONDS, kf=kf)
        except SimulationFailure:
            break
        if s["mujoco"]["liftoff_ticks_after_0.2s"] > 0:
            break
        results[kf] = s["lambda_err"]["steady_rms"]
    assert results, f"{name}: no stable Kf in {KF_SWEEP}"
    kf = min(results, key=results.get)
    return kf, results[kf], results


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_integral_law_beats_the_paper_law_tenfold_on_mujoco(packages, name):
    kf, paper_rms, sweep = best_paper_law(packages, name)
    print(f"{name}: paper law steady |f~| rms by Kf {sweep}; best Kf = {kf}: {paper_rms:.4g} N")
    # the paper law's error really is the sampled loop's d / Kf: a few newtons, not rounding
    assert paper_rms > 0.5
    for controller, gains in CASES[name].items():
        for noise in (0.0, 0.5):
            s = run(packages, name, "integral", controller=controller, gains=gains, force_noise=noise)
            e = s["lambda_err"]
            print(f"{name} {controller} integral, noise {noise} N: steady rms {e['steady_rms']:.4g} N, "
                  f"max {e['steady_max']:.4g} N, |q2~| final/initial {s['q2_err']['final_over_initial']:.4f}")
            assert s["complete"] and s["force_law"] == "integral" and s["plant"] == "mujoco"
            assert e["steady_rms"] * 10 < paper_rms, (controller, noise, e, paper_rms)
            assert s["q2_err"]["final_over_initial"] < 0.02, (controller, noise, s["q2_err"])
            assert s["mujoco"]["liftoff_ticks_after_0.2s"] == 0, (controller, noise, s["mujoco"])


@pytest.mark.slow
def test_held_out_command_line_json(tmp_path):
    """What a held-out robot is run with: both laws through the CLI, the summary's keys."""
    out = {}
    for law in ("paper", "integral"):
        proc = run_cli("simulate", SURFACES["planar3_wall"], "--controller", "lagrange", "--backend", "c",
                       "--plant", "mujoco", "--force-law", law, "--duration", "1.0", "--json",
                       env={"AHCGEN_CACHE": str(tmp_path / "cache")}, timeout=900, in_process=False)
        assert proc.returncode == 0, proc.stderr
        out[law] = json.loads(proc.stdout)
    for law, s in out.items():
        assert s["plant"] == "mujoco" and s["force_law"] == law
        assert {"steady_rms", "steady_max"} <= set(s["lambda_err"]) and "contact_lost_s" in s
        assert s["surface"]["force_unit"] == "N"
    assert out["integral"]["Kf"] == 1.0 and out["paper"]["Kf"] == 2.0
    assert out["integral"]["lambda_err"]["steady_rms"] < out["paper"]["lambda_err"]["steady_rms"]
