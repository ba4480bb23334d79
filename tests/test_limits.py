"""Joint limits (docs/limits.md): read from the URDF and robot.yaml ``joints:``, checked along
the desired trajectory by ``ahcgen build`` (exit 2 or ``--allow-limits``), exposed by the
generated model, and reported by ``ahcgen simulate`` when the closed loop crosses one."""
from __future__ import annotations

import json
import re

import numpy as np
import pytest
import yaml

from helpers import DATA, EXAMPLES, ROOT, SURFACES, run_cli, write_variant

from ahcgen.commands.limits import desired_states, trajectory_crossings
from ahcgen.description.limits import JointLimits, crossings
from ahcgen.description.load import load_robot

PLANAR3 = EXAMPLES["planar3"]
SHIPPED_YAMLS = [EXAMPLES["planar3"], EXAMPLES["scara4"], SURFACES["planar3_wall"], EXAMPLES["ur6"],
                 SURFACES["ur6_plane"], SURFACES["ur6_groove"], SURFACES["panda"], EXAMPLES["chain7"],
                 ROOT / "benchmarks" / "chain12.yaml"]


def planar3_doc(joints=None) -> dict:
    doc = yaml.safe_load(PLANAR3.read_text())
    if joints is not None:
        doc["joints"] = joints
    return doc


def q1_desired(t):
    """planar3.yaml's q2d for q1, written out here (not through ahcgen)."""
    return 0.6 + 0.2 * np.sin(0.5 * t) + 0.05 * np.sin(1.3 * t)


# ---- reading the limits ---------------------------------------------------------------------
def test_urdf_limits_and_yaml_overrides(tmp_path):
    doc = {"name": "branch3", "kinematics": {"urdf": {"file": "branch3.urdf", "root": "base_link", "tip": "tool0"}},
           "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1 + 0.1*j3"}},
           "trajectory": {"q2d": {"j1": "0.5*sin(t)", "j3": "0.05*cos(t)"}, "lambda_d": {"j2": "2"},
                          "duration": 2.0, "dt": 0.01},
           "joints": {"j1": {"upper": 2.5}, "j2": {"effort": 4}}}
    spec = load_robot(write_variant(tmp_path, doc, base=DATA))
    j1, j2, j3 = spec.limits
    assert (j1.lower, j1.upper, j1.velocity, j1.effort) == (-3.0, 2.5, 5.0, 10.0)  # branch3.urdf's, upper from yaml
    assert j1.source("upper") == "robot.yaml" and j1.source("lower") == "URDF"
    # continuous: no position limit (the URDF gives none), effort from robot.yaml
    assert (j2.lower, j2.upper, j2.velocity, j2.effort) == (None, None, None, 4.0)
    assert (j3.lower, j3.upper, j3.velocity) == (-0.2, 0.2, 1.0)


def test_dh_limits_only_from_yaml(tmp_path):
    spec = load_robot(write_variant(tmp_path, planar3_doc({"q2": {"lower": "-pi/2", "velocity": 3}})))
    assert spec.limits[0] == JointLimits()
    assert spec.limits[1].lower == pytest.approx(-np.pi / 2) and spec.limits[1].velocity == 3.0
    assert spec.limits[1].upper is None and spec.limits[1].effort is None


def test_generated_model_exposes_the_limits(built):
    """panda's generated model carries the URDF's limits (read here from the XML directly)."""
    import xml.etree.ElementTree as ET

    _, pkg = built("panda")
    md = pkg.model
    urdf = ET.parse(ROOT / "examples" / "panda" / "panda.urdf").getroot()
    by_name = {j.get("name"): j.find("limit") for j in urdf.iter("joint")}
    for k, name in enumerate(md.JOINT_NAMES):
        lim = by_name[name]
        assert md.POSITION_LIMITS[k] == (float(lim.get("lower")), float(lim.get("upper")))
        assert md.VELOCITY_LIMITS[k] == float(lim.get("velocity"))
        assert md.EFFORT_LIMITS[k] == float(lim.get("effort"))
    assert md.LOCKED == {}


def test_crossings_of_synthetic_series():
    t = np.linspace(0, 1, 11)
    q = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    tau = np.column_stack([np.zeros(11), -np.linspace(0, 5, 11)])
    lims = (JointLimits(upper=0.55, sources=(("upper", "URDF"),)), JointLimits(lower=-1.0, effort=3.0))
    found = crossings(["a", "b"], lims, t, q=q, tau=tau)
    assert [(c["joint"], c["kind"], c["bound"]) for c in found] == [("a", "position", "upper"), ("b", "effort", "abs")]
    a, b = found
    assert a["first_s"] == pytest.approx(0.6) and a["worst"] == 1.0 and a["worst_s"] == 1.0 and a["source"] == "URDF"
    assert b["first_s"] == pytest.approx(0.7) and b["worst"] == -5.0 and b["limit"] == -3.0


# ---- the desired torque of the check -------------------------------------------------------------
@pytest.mark.parametrize("name", ["planar3", "panda"])
def test_desired_torque_drives_the_plant_along_the_trajectory(built, name):
    """tau_d of the check, applied to the true plant (crba + nonLinearEffects, a different
    Pinocchio path from rnea) at the desired state, gives the desired ddq2 and force."""
    from ahcgen.simulate.plant import Plant

    b, pkg = built(name)
    spec = b.spec
    d = desired_states(spec)
    plant = Plant(spec, pkg.model)
    ind = list(spec.constraint.independent)
    for k in np.linspace(0, len(d.t) - 1, 7).astype(int):
        q2d, dq2d, ddq2d, lam_d = pkg.model.desired(d.t[k])
        np.testing.assert_allclose(d.q[k, ind], q2d, atol=1e-12)
        if name == "panda":
            plant._q1 = d.q[k, list(spec.constraint.dependent)]
        st = plant.evaluate(q2d, dq2d, d.tau[k])
        np.testing.assert_allclose(st.q, d.q[k], atol=1e-9)
        np.testing.assert_allclose(st.dq, d.dq[k], atol=1e-9)
        np.testing.assert_allclose(st.ddq2, ddq2d, atol=1e-7)
        np.testing.assert_allclose(st.lam, lam_d, atol=1e-7)


def test_shipped_examples_cross_no_limit():
    """Every example and benchmark builds without --allow-limits."""
    for path in SHIPPED_YAMLS:
        assert trajectory_crossings(load_robot(path)) == [], path


# ---- ahcgen build: exit 2 naming joint, time, value and limit; --allow-limits -------------------------
def test_build_refuses_a_trajectory_beyond_a_position_limit(tmp_path):
    path = write_variant(tmp_path, planar3_doc({"q1": {"upper": 0.7}}))
    out = tmp_path / "out"
    r = run_cli("build", path, "-o", out)
    assert r.returncode == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1, r.output
    line = lines[0]
    assert f"{path}: trajectory: q1 reaches" in line and "above its upper limit 0.7 rad (robot.yaml" in line
    assert "--allow-limits" in line
    t = np.arange(10001) * 1e-3
    x = q1_desired(t)
    worst, t_worst, t_first = x.max(), t[np.argmax(x)], t[np.argmax(x > 0.7)]
    got = re.search(r"reaches ([-\d.e]+) rad at t = ([\d.e]+) s.*first crossed at t = ([\d.e]+) s", line)
    assert got, line
    assert float(got[1]) == pytest.approx(worst, abs=1e-5)
    assert float(got[2]) == pytest.approx(t_worst, abs=1e-9)
    assert float(got[3]) == pytest.approx(t_first, abs=1e-9)
    assert not out.exists() or not any(out.iterdir())


def test_build_refuses_an_effort_limit_and_names_the_joint(tmp_path):
    spec = load_robot(PLANAR3)
    tau_max = np.abs(desired_states(spec).tau).max(axis=0)
    path = write_variant(tmp_path, planar3_doc({"q3": {"effort": float(0.9 * tau_max[2])}}))
    r = run_cli("build", path, "-o", tmp_path / "out")
    assert r.returncode == 2 and r.output.count("\n") == 1, r.output
    assert "q3 reaches torque" in r.output and "beyond its effort limit" in r.output and "N m" in r.output
    assert not (tmp_path / "out" / "planar3").exists()


def test_build_refuses_a_velocity_limit(tmp_path):
    path = write_variant(tmp_path, planar3_doc({"q2": {"velocity": 0.2}}))
    r = run_cli("build", path, "-o", tmp_path / "out")
    assert r.returncode == 2 and r.output.count("\n") == 1, r.output
    assert "q2 reaches velocity" in r.output and "rad/s" in r.output


@pytest.mark.slow
def test_allow_limits_builds_with_a_warning(tmp_path):
    path = write_variant(tmp_path, planar3_doc({"q1": {"upper": 0.7}}))
    out = tmp_path / "out"
    r = run_cli("build", path, "-o", out, "-q", "--allow-limits")
    assert r.returncode == 0, r.output
    assert "warning" in r.output and "q1 reaches" in r.output and "--allow-limits" in r.output
    from ahcgen import load

    md = load(out / "planar3").model
    assert md.POSITION_LIMITS == ((None, 0.7), (None, None), (None, None))


# ---- bad joints: entries -------------------------------------------------------------------------
@pytest.mark.parametrize("joints, needles", [
    ({"q9": {"upper": 1}}, ["joints.q9", "unknown joint"]),
    ({"q1": {"stiffness": 1}}, ["joints.q1.stiffness", "unknown key"]),
    ({"q1": {"lower": 1, "upper": 0.5}}, ["joints.q1.upper", "not below"]),
    ({"q1": {"velocity": -2}}, ["joints.q1.velocity", "> 0"]),
    ({"q1": {"effort": "a lot"}}, ["joints.q1.effort"]),
    ({"q1": [1, 2]}, ["joints.q1", "mapping"]),
    (["q1"], ["joints:", "mapping"]),
])
def test_bad_joint_limits(tmp_path, joints, needles):
    path = write_variant(tmp_path, planar3_doc(joints))
    r = run_cli("build", path, "-o", tmp_path / "out")
    assert r.returncode == 2, r.output
    assert r.output.count("\n") == 1, r.output
    for needle in needles:
        assert needle in r.output, r.output
    assert not (tmp_path / "out" / "planar3").exists()


def test_limits_of_a_locked_joint_are_refused(tmp_path):
    doc = yaml.safe_load(EXAMPLES["scara4"].read_text())
    doc["lock"] = {"q4": 0.2}
    doc["trajectory"]["q2d"].pop("q4")
    doc["gains"] |= {"Kv": 5, "Kp": 25}
    doc["joints"] = {"q4": {"upper": 1}}
    r = run_cli("build", write_variant(tmp_path, doc), "-o", tmp_path / "out")
    assert r.returncode == 2 and "joints.q4" in r.output and "locked" in r.output, r.output


def test_bad_urdf_limit_attribute(tmp_path):
    text = (DATA / "branch3.urdf").read_text().replace('effort="10" velocity="1"', 'effort="10" velocity="fast"')
    (tmp_path / "branch3.urdf").write_text(text)
    doc = {"name": "branch3", "kinematics": {"urdf": {"file": "branch3.urdf", "root": "base_link", "tip": "tool0"}},
           "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1 + 0.1*j3"}},
           "trajectory": {"q2d": {"j1": "0.5*sin(t)", "j3": "0.05*cos(t)"}, "lambda_d": {"j2": "2"},
                          "duration": 2.0, "dt": 0.01}}
    r = run_cli("build", write_variant(tmp_path, doc), "-o", tmp_path / "out")
    assert r.returncode == 2 and r.output.count("\n") == 1, r.output
    assert "kinematics.urdf.file" in r.output and "j3" in r.output and "velocity" in r.output


# ---- ahcgen simulate: the closed loop's crossings ------------------------------------------------------
def test_simulate_reports_a_closed_loop_crossing(tmp_path, monkeypatch):
    """planar3 with |dq1| <= 0.2 rad/s: the desired trajectory stays below (|dq1d| <= 0.165),
    the closed loop recovering from the initial error does not; the report matches the
    recorded rates."""
    from ahcgen.simulate.run import Options, format_summary, prepare, simulate

    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path / "cache"))
    path = write_variant(tmp_path, planar3_doc({"q1": {"velocity": 0.2}, "q2": {"effort": 1e3}}))
    spec = load_robot(path)
    assert trajectory_crossings(spec) == []
    spec, pkg, _ = prepare(path)
    result = simulate(spec, pkg, Options(controller="lagrange", duration=1.0), progress=False, identifiable=False)
    report = result.summary["limits"]
    assert [(c["joint"], c["kind"]) for c in report] == [("q1", "velocity")]
    c = report[0]
    dq1 = np.asarray(result.series["dq"])[:, 0]
    t = np.asarray(result.series["t"])
    over = np.abs(dq1) > 0.2
    assert over.any()
    assert c["first_s"] == pytest.approx(t[np.argmax(over)])
    assert abs(c["worst"]) == pytest.approx(np.abs(dq1).max()) and c["limit"] == pytest.approx(np.copysign(0.2, c["worst"]))
    assert c["source"] == "robot.yaml" and c["unit"] == "rad/s"
    text = format_summary(result.summary)
    assert "joint limits CROSSED (1)" in text and "q1 velocity" in text
    json.dumps(result.summary)  # the JSON summary carries it


def test_simulate_reports_no_crossing_as_an_empty_list(built):
    from ahcgen.simulate.run import Options, simulate

    b, pkg = built("planar3")
    result = simulate(b.spec, pkg, Options(controller="lagrange", duration=0.05), progress=False, identifiable=False)
    assert result.summary["limits"] == []
    assert "joint limits" not in __import__("ahcgen.simulate.summary", fromlist=["x"]).format_summary(result.summary)
