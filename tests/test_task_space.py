"""Task-space motion (trajectory.task, docs/surfaces.md): the off-line solution against
Pinocchio's own forward kinematics, its derivatives against finite differences, the
generated package's samples, the refusals, dependent: auto, and the closed loop."""
from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml

from helpers import ROOT, SURFACES, edited, run_cli, write_variant

PLANAR_TASK = {
    "name": "planar3_task",
    "gravity": [0, -9.81, 0],
    "kinematics": {"dh": {"convention": "modified", "joints": [
        {"name": "q1", "type": "revolute", "a": 0.0, "alpha": 0.0, "d": 0.0, "offset": 0.0},
        {"name": "q2", "type": "revolute", "a": 0.5, "alpha": 0.0, "d": 0.0, "offset": 0.0},
        {"name": "q3", "type": "revolute", "a": 0.4, "alpha": 0.0, "d": 0.0, "offset": 0.0}]}},
    "links": [
        {"mass": 3.0, "com": [0.25, 0, 0], "inertia": {"xx": 0.002, "yy": 0.0625, "zz": 0.0625}},
        {"mass": 2.0, "com": [0.2, 0, 0], "inertia": {"xx": 0.001, "yy": 0.026667, "zz": 0.026667}},
        {"mass": 1.0, "com": [0.15, 0, 0], "inertia": {"xx": 0.0005, "yy": 0.0075, "zz": 0.0075}}],
    "constraint": {"dependent": ["q3"],
                   "surface": {"frame": "q3", "point": [0.3, 0, 0], "phi": ["0.95 - x"]}},
    "trajectory": {
        "task": {"position": {"x": "0.95", "y": "0.42 + 0.05*sin(t)", "z": "0"},
                 "orientation": {"rpy": [0, 0, "1.0 + 0.1*sin(0.5*t)"]},
                 "posture": {"q1": 0.6, "q2": -0.9, "q3": 1.3}},
        "lambda_d": ["5 + sin(t)"], "duration": 4.0, "dt": 0.001},
    "gains": {"kr": 5, "Kv": 20, "Kp": 100, "Kf": 2, "Gamma": 10, "sigma": 1, "rho": 5},
}


#: ``ahcgen ARGS`` in a subprocess
ahcgen = functools.partial(run_cli, in_process=False)


# ---- the independent reference ---------------------------------------------------------

def rpy_reference(r, p, y) -> np.ndarray:
    """Rz(y) Ry(p) Rx(r) through Pinocchio's rpy convention (the same order)."""
    return pin.rpy.rpyToMatrix(float(r), float(p), float(y))


def fk_pinocchio(model, data, frame: str, q: np.ndarray, point=np.zeros(3)):
    """(positions (N, 3), rotations (N, 3, 3)) of ``frame`` with framesForwardKinematics."""
    fid = model.getFrameId(frame)
    P, R = [], []
    for qk in q:
        pin.framesForwardKinematics(model, data, pin_q(model, qk))
        M = data.oMf[fid]
        P.append(M.translation + M.rotation @ point)
        R.append(M.rotation.copy())
    return np.array(P), np.array(R)


def pin_q(model, q):
    """ahcgen's joint angles -> Pinocchio's configuration (continuous joints: cos, sin)."""
    out = []
    for j, x in zip(list(model.joints)[1:], q):
        out += [np.cos(x), np.sin(x)] if j.nq == 2 else [x]
    return np.array(out)


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    """The planar task built once: (Build, package)."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot

    out = tmp_path_factory.mktemp("task")
    spec = load_robot(write_variant(out, PLANAR_TASK))
    b = build(spec, table_dir=out)
    write_atomically(b.files, out / spec.name)
    return b, load(out / spec.name)


def planar_pinocchio(spec):
    """A Pinocchio model of the planar arm from its DH rows (written here, not ahcgen's) with
    a frame at the contact point."""
    model = pin.Model()
    parent = 0
    placements = [(0.0, 0.0), (0.5, 0.0), (0.4, 0.0)]
    for i, (a, _) in enumerate(placements):
        M = pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), M, f"q{i + 1}")
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("contact", parent, 0, pin.SE3(np.eye(3), np.array([0.3, 0, 0])),
                             pin.FrameType.OP_FRAME))
    return model


def test_planar_task_matches_pinocchio(planar):
    b, _ = planar
    sol = b.spec.motion.solution
    t = sol.t
    model = planar_pinocchio(b.spec)
    data = model.createData()
    p, R = fk_pinocchio(model, data, "contact", sol.q)
    want = np.c_[np.full_like(t, 0.95), 0.42 + 0.05 * np.sin(t), np.zeros_like(t)]
    assert np.abs(p - want).max() <= 1e-9
    yaw = 1.0 + 0.1 * np.sin(0.5 * t)
    err = [np.linalg.norm(pin.log3(rpy_reference(0, 0, y).T @ Rk)) for y, Rk in zip(yaw, R)]
    assert max(err) <= 1e-9


def central(x, dt):
    return (x[2:] - x[:-2]) / (2 * dt)


def five_point(x, dt):
    """The fourth-order central difference at ticks 2..N-3.  Its own truncation error
    (dt^4/30 times the fifth derivative) stays far below 1e-6 where the three-point one's
    (dt^2/6 times the third) does not, as on the waypoints' rest-to-rest segments of about
    a second."""
    return (-x[4:] + 8 * x[3:-1] - 8 * x[1:-3] + x[:-4]) / (12 * dt)


def test_derivatives_are_those_of_the_positions(planar):
    b, _ = planar
    sol = b.spec.motion.solution
    dt = b.spec.trajectory.dt
    for x, dx in ((sol.q, sol.dq), (sol.dq, sol.ddq)):
        err = np.abs(central(x, dt) - dx[1:-1]).max()
        assert err <= 1e-6 * np.abs(dx).max(), err


def test_jacobian_times_dq_is_the_path_velocity(planar):
    b, _ = planar
    sol = b.spec.motion.solution
    model = planar_pinocchio(b.spec)
    data = model.createData()
    fid = model.getFrameId("contact")
    t = sol.t
    v_path = np.c_[np.zeros_like(t), 0.05 * np.cos(t), np.zeros_like(t)]
    worst = 0.0
    for k in range(0, len(t), 97):
        J = pin.computeFrameJacobian(model, data, sol.q[k], fid, pin.LOCAL_WORLD_ALIGNED)
        worst = max(worst, np.abs(J[:3] @ sol.dq[k] - v_path[k]).max())
        w = J[3:] @ sol.dq[k]  # and the yaw rate
        worst = max(worst, abs(w[2] - 0.05 * np.cos(0.5 * t[k])))
    assert worst <= 1e-9


def test_generated_package_reads_the_solution(planar):
    b, pkg = planar
    sol = b.spec.motion.solution
    md = pkg.model
    table = pkg.load_table()
    ind = list(md.INDEPENDENT)
    assert md.TASK
    np.testing.assert_array_equal(table.q2d, sol.q[:, ind])
    np.testing.assert_array_equal(table.dq2d, sol.dq[:, ind])
    np.testing.assert_array_equal(table.ddq2d, sol.ddq[:, ind])
    for k in (0, 1, 1234, len(sol.t) - 1):
        q2d, dq2d, ddq2d, lam_d = md.desired(k * md.DT)
        np.testing.assert_array_equal(q2d, table.q2d[k])
        np.testing.assert_array_equal(dq2d, table.dq2d[k])
        np.testing.assert_array_equal(ddq2d, table.ddq2d[k])
        np.testing.assert_allclose(lam_d, [5 + np.sin(k * md.DT)], rtol=0, atol=1e-12)
        q, dq, ddq = md.desired_q(k * md.DT)
        np.testing.assert_array_equal(q, sol.q[k])
        np.testing.assert_array_equal(dq, sol.dq[k])
        # the dependent joint's rates are those of the constraint: dq = X dq2
        np.testing.assert_allclose(dq[list(md.DEPENDENT)], md.E(q) @ dq2d, atol=1e-9)
        assert abs(md.phi(q)).max() <= 1e-9
    # between ticks: interpolated, between the neighbours
    q_mid = md.desired_q(10.5 * md.DT)[0]
    assert np.abs(q_mid - 0.5 * (sol.q[10] + sol.q[11])).max() < 1e-6


def test_build_reports_the_task(planar, tmp_path):
    r = ahcgen("build", write_variant(tmp_path, PLANAR_TASK), "-o", tmp_path / "out")
    assert r.returncode == 0, r.stderr
    assert "largest error of the solved path" in r.stderr
    assert "closest approach to a joint limit" in r.stderr or "J1 = dphi/dq1" in r.stderr
    assert "smallest singular value" in r.stderr
    assert (tmp_path / "out" / "planar3_task" / "motion.npy").is_file()


def test_waypoints_time_law(tmp_path):
    from ahcgen.description.load import load_robot

    pts = [[0.95, 0.40, 0.0], [0.95, 0.46, 0.0], [0.95, 0.38, 0.0]]
    doc = edited(PLANAR_TASK, {"trajectory.task.position": None, "trajectory.duration": None})
    doc["trajectory"]["task"] |= {"waypoints": pts, "speed": 0.05, "accel": 0.3}
    spec = load_robot(write_variant(tmp_path, doc))
    tg = spec.motion.solution.target
    dt = spec.trajectory.dt
    assert np.allclose(tg.p[0], pts[0], atol=0, rtol=0) and np.abs(tg.p[-1] - pts[-1]).max() < 1e-12
    v = np.linalg.norm(central(tg.p, dt), axis=1)
    a = np.linalg.norm(central(central(tg.p, dt), dt), axis=1)
    assert v.max() <= 0.05 * (1 + 1e-4) and a.max() <= 0.3 * (1 + 1e-3)
    assert np.abs(tg.dp[[0, -1]]).max() < 1e-12 and np.abs(tg.ddp[[0, -1]]).max() < 1e-9  # at rest
    # passes through the middle waypoint at rest
    k = int(np.argmin(np.linalg.norm(tg.p - pts[1], axis=1)))
    assert np.linalg.norm(tg.p[k] - pts[1]) < 1e-6 and np.linalg.norm(tg.dp[k]) < 1e-3


def test_csv_file(tmp_path):
    from ahcgen.description.load import load_robot

    t = np.arange(0, 2.01, 0.02)
    rows = ["t,x,y,z"] + [f"{x:.2f},0.95,{0.42 + 0.03 * np.sin(x):.12f},0" for x in t]
    (tmp_path / "path.csv").write_text("\n".join(rows) + "\n")
    doc = edited(PLANAR_TASK, {"trajectory.task.position": None, "trajectory.duration": None})
    doc["trajectory"]["task"]["file"] = "path.csv"
    spec = load_robot(write_variant(tmp_path, doc))
    sol = spec.motion.solution
    assert spec.trajectory.duration == pytest.approx(2.0)
    assert np.abs(sol.target.p[::20, 1] - (0.42 + 0.03 * np.sin(sol.t[::20]))).max() < 1e-9


@pytest.mark.parametrize("edit, key, word", [
    ({"trajectory.task.position.x": "0.95 + 0.001*t"}, "trajectory.task", "off the surface"),
    ({"trajectory.task.waypoints": [[0.95, 0.4, 0], [0.95, 0.5, 0]]}, "trajectory.task", "exactly one of"),
    ({"trajectory.task.speed": 0.1}, "trajectory.task.speed", "only with waypoints"),
    ({"trajectory.task.orientation": {"rpy": [0, 0]}}, "trajectory.task.orientation.rpy", "3 entries"),
    ({"trajectory.task.orientation": {"rpy": [0, 0, "__import__('os')"]}}, "trajectory.task.orientation.rpy[2]", ""),
    ({"trajectory.task.posture": {"q9": 0}}, "trajectory.task.posture.q9", "unknown joint"),
    ({"trajectory.task.position.y": "0.42 + 0.05*sin(t) + q1"}, "trajectory.task.position.y", "t only"),
    ({"trajectory.lambda_d": ["1", "2"]}, "trajectory.lambda_d", "one per phi"),
    ({"trajectory.task.position.y": "3 + t"}, "trajectory.task", "t = 0"),
    ({"trajectory.task.position.y": "0.42 + 0.3*t"}, "trajectory.task", "out of reach"),
    ({"constraint.surface.phi": ["x - 0.95"]}, "constraint.surface.phi[0]", "-(x - 0.95)"),
    ({"constraint.min_conditioning": 0.99}, "constraint.dependent", "min_conditioning"),
    ({"constraint.dependent": "auto", "trajectory.lambda_d": {"q3": "5"}}, "trajectory.lambda_d", "list"),
    ({"trajectory.q2d": {"q1": "0", "q2": "0"}}, "trajectory", ""),
])
def test_refusals_are_one_line_exit_2(tmp_path, edit, key, word):
    r = ahcgen("build", "-q", write_variant(tmp_path, PLANAR_TASK, edit), "-o", tmp_path / "out")
    assert r.returncode == 2, r.stderr[-2000:]
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error: "), r.stderr[-2000:]
    assert f": {key}: " in lines[0] or key == "trajectory" and ": trajectory" in lines[0], lines[0]
    assert word in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_off_surface_names_time_and_distance(tmp_path):
    path = write_variant(tmp_path, PLANAR_TASK, {"trajectory.task.position.x": "0.95 + 0.001*t"})
    r = ahcgen("build", "-q", path, "-o", tmp_path / "out")
    line = r.stderr.strip()
    assert "t = 0.001 s" in line and "1e-06 m off the surface" in line, line


@pytest.mark.parametrize("threshold, ok", [(0.3, True), (0.33, False)])
def test_conditioning_threshold_on_the_explicit_form(tmp_path, threshold, ok):
    """planar3 (explicit Omega): sigma_min(J1)/sigma_max(J) = 1/sqrt(1 + sigma_max(E)^2),
    computed here from model.E along the trajectory; the build passes above it only."""
    from ahcgen.description.load import load_robot
    from ahcgen.derivation import check_conditioning
    from ahcgen.errors import InputError
    from ahcgen.gains.along import desired_path
    from ahcgen.symbolic.constraint import constraint_form
    import dataclasses

    spec = load_robot(ROOT / "examples" / "planar3.yaml")
    spec = dataclasses.replace(spec, constraint=dataclasses.replace(spec.constraint, min_conditioning=threshold))
    form = constraint_form(spec)
    path = desired_path(form)
    # the measure, independently: from E = dOmega/dq2 by central differences of Omega
    import casadi as ca

    f = ca.Function("om", [form.config], [form.omega])
    worst = np.inf
    for k in range(0, len(path.config), 50):
        q2 = np.asarray(path.config[k], dtype=float)
        E = np.array([(np.asarray(f(q2 + h).full()) - np.asarray(f(q2 - h).full())).ravel() / 2e-6
                      for h in np.eye(2) * 1e-6]).T
        worst = min(worst, 1 / np.sqrt(1 + np.linalg.svd(E, compute_uv=False).max() ** 2))
    assert 0.3 < worst < 0.33  # what the thresholds above straddle
    if ok:
        check_conditioning(spec, form, path)
    else:
        with pytest.raises(InputError, match="min_conditioning"):
            check_conditioning(spec, form, path)


def test_dependent_auto_picks_the_best_conditioned_joint(tmp_path):
    from ahcgen.description.load import load_robot

    doc = edited(PLANAR_TASK, {"constraint.dependent": "auto"})
    spec = load_robot(write_variant(tmp_path, doc))
    sol = spec.motion.solution
    # independently: |dx/dq_j| of the contact point along the path (phi = 0.95 - x)
    model = planar_pinocchio(spec)
    data = model.createData()
    fid = model.getFrameId("contact")
    worst = np.full(3, np.inf)
    for k in range(0, len(sol.t), 20):
        J = pin.computeFrameJacobian(model, data, sol.q[k], fid, pin.LOCAL_WORLD_ALIGNED)
        worst = np.minimum(worst, np.abs(J[0]) / np.linalg.norm(J[0]))
    assert spec.constraint.dependent == (int(np.argmax(worst)),)
    ranked = [names for names, _ in spec.motion.ranking]
    assert ranked == [f"q{j + 1}" for j in np.argsort(-worst, kind="stable")]


def kinova_yaml() -> Path:
    return ROOT / "examples" / "kinova" / "kinova_whiteboard.yaml"


#: the examples' requested orientations (roll, pitch, yaw), computed here
RPY = {"panda/panda_circle.yaml": (np.pi, 0, 0), "panda/panda_draw.yaml": (np.pi, 0, 0),
       "ur6/ur6_grind.yaml": (np.arctan2(-0.1, -np.sqrt(1.0225)), np.arctan(0.15), 0),
       "kinova/kinova_whiteboard.yaml": (0, 0, 0)}


@pytest.mark.slow
@pytest.mark.parametrize("example, frame", [
    ("panda/panda_circle.yaml", "tool"), ("ur6/ur6_grind.yaml", "tool0"),
    ("kinova/kinova_whiteboard.yaml", "j2s6s200_end_effector"), ("panda/panda_draw.yaml", "tool")])
def test_examples_match_pinocchio(example, frame):
    """FK of the solved q(t) from the URDF itself (Pinocchio's parser) against the request."""
    from ahcgen.description.load import load_robot
    from ahcgen.description.task import FILE

    path = ROOT / "examples" / example
    spec = load_robot(path)
    doc = yaml.safe_load(path.read_text())
    urdf = path.parent / doc["kinematics"]["urdf"]["file"]
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    sol = spec.motion.solution
    ticks = np.unique(np.r_[np.arange(0, len(sol.t), 37), len(sol.t) - 1])
    p, R = fk_pinocchio(model, data, frame, sol.q[ticks])
    task = spec.trajectory.task
    if task.kind == FILE:  # at the file's own samples the spline is the data
        rows = np.asarray(task.samples)
        k = np.rint(rows[:, 0] / spec.trajectory.dt).astype(int)
        pk, _ = fk_pinocchio(model, data, frame, sol.q[k])
        assert np.abs(pk - rows[:, 1:4]).max() <= 1e-9
    else:
        assert np.abs(p - sol.target.p[ticks]).max() <= 1e-9
    Rd = rpy_reference(*RPY[example])
    assert max(np.linalg.norm(pin.log3(Rd.T @ Rk)) for Rk in R) <= 1e-9
    dt = spec.trajectory.dt
    # the file's spline through stop-and-go strokes sampled at 100 Hz rings in its high
    # derivatives at the strokes' ends: its own dq, ddq agree to 2e-4 there, not 1e-6
    tol = 2e-4 if task.kind == FILE else 1e-6
    for x, dx in ((sol.q, sol.dq), (sol.dq, sol.ddq)):
        assert np.abs(five_point(x, dt) - dx[2:-2]).max() <= tol * np.abs(dx).max()


@pytest.mark.slow
def test_kinova_whiteboard_auto_and_closed_loop(tmp_path):
    """dependent: auto on the Kinova, then the MuJoCo closed loop from 0.05 rad: the contact
    point follows the figure-8 to 0.5 mm (steady rms)."""
    r = ahcgen("simulate", kinova_yaml(), "--controller", "lagrange", "--plant", "mujoco",
               "--force-law", "integral", "--initial-error", "0.05", "--json")
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(r.stdout)
    assert "dependent: auto" in r.stderr
    assert s["path_err"]["steady_rms"] <= 0.5e-3, s["path_err"]
    assert s["path_err"]["initial"] > 1e-3  # the run did start off the path
    assert s["orientation_err"]["steady_rms"] < 0.01


@pytest.mark.slow
def test_panda_circle_closed_loop():
    r = ahcgen("simulate", ROOT / "examples" / "panda" / "panda_circle.yaml", "--controller", "lagrange",
               "--plant", "mujoco", "--force-law", "integral", "--initial-error", "0.05", "--json")
    assert r.returncode == 0, r.stderr[-3000:]
    s = json.loads(r.stdout)
    assert s["path_err"]["steady_rms"] <= 0.5e-3, s["path_err"]
    assert set(s["path_err"]) == {"initial", "final", "steady_rms", "max"}
    assert s["orientation_err"]["final"] < 0.01
    assert s["lambda_err"]["steady_rms"] < 0.1


def test_redundancy_nearest_the_posture(tmp_path):
    """Orientation free: 2 task equations (x, y) for 3 joints and a posture on two joints:
    the nearest-posture solution (optimality conditions).  Checked independently: the
    task holds, the gradient of the posture cost is orthogonal to the task's null space
    (first-order optimality, from Pinocchio's Jacobian), and the derivatives are those of
    the positions."""
    from ahcgen.description.load import load_robot
    from ahcgen.motion.task_solve import POSTURE_WEAK

    doc = edited(PLANAR_TASK, {"trajectory.task.orientation": None,
                               "trajectory.task.posture": {"q1": 0.6, "q2": -0.9}})
    spec = load_robot(write_variant(tmp_path, doc))
    sol = spec.motion.solution
    model = planar_pinocchio(spec)
    data = model.createData()
    fid = model.getFrameId("contact")
    q0 = np.array([0.6, -0.9, 0.0])  # the posture; q3: no guess, no limits -> 0 (docs/surfaces.md)
    w = np.array([1.0, 1.0, POSTURE_WEAK])
    for k in range(0, len(sol.t), 211):
        J = pin.computeFrameJacobian(model, data, sol.q[k], fid, pin.LOCAL_WORLD_ALIGNED)[:2]
        null = np.linalg.svd(J)[2][-1]  # the task's null direction
        assert abs(null @ (w * (sol.q[k] - q0))) <= 1e-9
        p, _ = fk_pinocchio(model, data, "contact", sol.q[k:k + 1])
        assert abs(p[0, 1] - (0.42 + 0.05 * np.sin(sol.t[k]))) <= 1e-9
    dt = spec.trajectory.dt
    for x, dx in ((sol.q, sol.dq), (sol.dq, sol.ddq)):
        assert np.abs(central(x, dt) - dx[1:-1]).max() <= 1e-6 * np.abs(dx).max()


def test_same_task_gives_the_same_files(planar, tmp_path):
    """Solved again from a fresh load: byte-identical files, motion.npy and table.bin too."""
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    b0, _ = planar
    b1 = build(load_robot(write_variant(tmp_path, PLANAR_TASK)), table_dir=tmp_path)
    assert b1.files.sha256() == b0.files.sha256()
    assert "motion.npy" in b1.files.sha256() and "table.bin" in b1.files.sha256()


def test_path_err_of_a_run(planar):
    """simulate's path_err/orientation_err on series made here: the solution itself gives
    zero; a q shifted by 0.01 rad on q1 gives Pinocchio's distance of the contact point."""
    from ahcgen.simulate.task_space import format_task, task_errors

    b, _ = planar
    sol = b.spec.motion.solution
    a = {"t": sol.t.copy(), "q": sol.q.copy()}
    e = task_errors(a, b.spec)
    assert set(e["path_err"]) == {"initial", "final", "steady_rms", "max"}
    assert e["path_err"]["max"] <= 1e-9 and e["orientation_err"]["max"] <= 1e-9
    q = sol.q.copy()
    q[:, 0] += 0.01
    e = task_errors({"t": sol.t.copy(), "q": q}, b.spec)
    model = planar_pinocchio(b.spec)
    p, _ = fk_pinocchio(model, model.createData(), "contact", q[[0, -1]])
    p0, _ = fk_pinocchio(model, model.createData(), "contact", sol.q[[0, -1]])
    want = np.linalg.norm(p - p0, axis=1)
    assert e["path_err"]["initial"] == pytest.approx(want[0], abs=1e-9)
    assert e["path_err"]["final"] == pytest.approx(want[-1], abs=1e-9)
    assert e["orientation_err"]["max"] == pytest.approx(0.01, abs=1e-9)  # a planar rotation by 0.01
    assert "path (contact point - requested, m)" in "\n".join(format_task(e))


@pytest.mark.slow
@pytest.mark.parametrize("example", ["panda/panda_circle.yaml", "ur6/ur6_grind.yaml",
                                     "kinova/kinova_whiteboard.yaml", "panda/panda_draw.yaml"])
def test_task_examples_build(tmp_path, example):
    r = ahcgen("build", ROOT / "examples" / example, "-o", tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "largest error of the solved path" in r.stderr


def test_lambda_d_as_a_list_on_a_joint_space_surface(tmp_path):
    """lambda_d per surface equation (a list) with q2d too: the same as the mapping."""
    from ahcgen.description.load import load_robot

    src = SURFACES["planar3_wall"]
    doc = yaml.safe_load(src.read_text())
    doc["trajectory"]["lambda_d"] = ["5 + sin(t)"]
    a = load_robot(src)
    b = load_robot(write_variant(tmp_path, doc))
    assert a.trajectory.lambda_d == b.trajectory.lambda_d
    doc["trajectory"]["lambda_d"] = ["5", "6"]
    r = ahcgen("build", "-q", write_variant(tmp_path, doc), "-o", tmp_path / "out")
    assert r.returncode == 2 and "trajectory.lambda_d" in r.stderr and len(r.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_a_task_costs_nothing_per_tick(tmp_path):
    """Issue 25's task-space goal: the controllers of a task build are the same code as those
    of a joint-space trajectory on the same surface (the task is solved off line into the
    desired samples and the table; no tick reads it), byte for byte with the robot's name
    taken out, so a task costs nothing per tick beyond the table row."""
    from ahcgen.codegen.controllers import c_prefix, controller_files
    from ahcgen.derivation import derive
    from ahcgen.description.load import load_robot

    joint = edited(PLANAR_TASK, {"name": "planar3_joint", "trajectory": {
        "q2d": {"q1": "0.6 + 0.05*sin(t)", "q2": "-0.9 + 0.05*sin(0.5*t)"}, "lambda_d": {"q3": "5 + sin(t)"},
        "duration": 4.0, "dt": 0.001}, "constraint.surface.guess": {"q3": 1.3}})
    texts = []
    for doc in (PLANAR_TASK, joint):
        spec = load_robot(write_variant(tmp_path / doc["name"], doc))
        d = derive(spec)
        files = controller_files(spec, d.regressors, d.controllers, d.force)
        texts.append({c: files[f"c/{c_prefix(spec, d.controllers[c])}.c"].decode()
                      .replace(spec.name.upper(), "R").replace(spec.name, "r") for c in d.controllers})
    task, plain = texts
    assert set(task) == set(plain) == {"lagrange", "table", "newton_euler", "computed_torque"}
    for c in task:
        assert task[c] == plain[c], c
