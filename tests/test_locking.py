"""robot.yaml ``lock:`` (docs/limits.md, "Locking") and ``urdf: {root, tip}`` anywhere along the
chain: the locked model's dynamics against Pinocchio's own reduced model
(``pin.buildReducedModel`` of the unlocked model), and the bad inputs through the CLI."""
from __future__ import annotations

import shutil

import numpy as np
import pinocchio as pin
import pytest
import yaml

from helpers import DATA, EXAMPLES, ROOT, SURFACES, run_cli, write_variant

from ahcgen.description.load import load_robot
from ahcgen.description.pinocchio_model import to_pinocchio

UR6 = ROOT / "examples" / "ur6"


def _sym(m):
    return np.triu(m) + np.triu(m, 1).T


def scara_doc(lock=None) -> dict:
    """scara4.yaml (4-joint DH, q3 dependent) with ``lock``; Omega then uses only the first
    joint that still moves, and the locked joints leave the trajectory."""
    doc = yaml.safe_load(EXAMPLES["scara4"].read_text())
    if lock is not None:
        doc["lock"] = lock
        # one per independent joint otherwise; Kv = 1 keeps the light tool roll q4's sampled
        # velocity loop (Kv h / Mbar_44 < 2, docs/gains.md) as in scara4.yaml
        doc["gains"] |= {"Kv": 1, "Kp": 5}
        if isinstance(lock, dict):
            free = [n for n in ("q1", "q2", "q4") if n not in lock]
            if free:
                doc["constraint"]["omega"] = {"q3": f"0.2 - 0.03*cos({free[0]})"}
            for name in lock:
                doc["trajectory"]["q2d"].pop(name, None)
    return doc


def ur6_doc(tmp_path, lock=None, plane=False) -> dict:
    shutil.copy(UR6 / "ur6.urdf", tmp_path / "ur6.urdf")
    doc = yaml.safe_load((UR6 / ("ur6_plane.yaml" if plane else "ur6.yaml")).read_text())
    if lock:
        doc["lock"] = lock
        doc["gains"] |= {"Kv": 5, "Kp": 25}
        for name in lock:
            doc["trajectory"]["q2d"].pop(name, None)
    return doc


def reduced_reference(full: pin.Model, locked: dict[str, float]) -> pin.Model:
    """Pinocchio's own reduction of ``full`` with ``locked`` held at their values
    (buildReducedModel needs the joints' frames, which a model built joint by joint lacks)."""
    if full.nframes < full.njoints:
        full = full.copy()
        for j in range(1, full.njoints):
            frame = full.addJointFrame(j, -1)
            full.addBodyFrame(f"{full.names[j]}_body", j, pin.SE3.Identity(), frame)
    q_ref = pin.neutral(full)
    ids = []
    for name, value in locked.items():
        jid = full.getJointId(name)
        q_ref[full.joints[jid].idx_q] = value
        ids.append(jid)
    return pin.buildReducedModel(full, ids, q_ref)


def assert_same_dynamics(ours: pin.Model, reference: pin.Model, seed=3, count=6):
    """crba, generalized gravity and rnea of two one-DOF-per-joint models at random states."""
    assert ours.nq == reference.nq
    d1, d2 = ours.createData(), reference.createData()
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q, v, a = (rng.uniform(-1, 1, ours.nq) for _ in range(3))
        np.testing.assert_allclose(_sym(pin.crba(ours, d1, q)), _sym(pin.crba(reference, d2, q)), atol=1e-12)
        np.testing.assert_allclose(pin.computeGeneralizedGravity(ours, d1, q),
                                   pin.computeGeneralizedGravity(reference, d2, q), atol=1e-11)
        np.testing.assert_allclose(pin.rnea(ours, d1, q, v, a), pin.rnea(reference, d2, q, v, a), atol=1e-11)


# ---- DH: the locked joint folded into constants ---------------------------------------------
@pytest.mark.parametrize("locked", [{"q2": 0.7}, {"q4": -0.5}, {"q1": 0.4}, {"q1": 0.4, "q2": -1.1}])
def test_dh_lock_matches_pinocchio_reduced_model(tmp_path, locked):
    """scara4 (standard DH) with joints locked: the folded chain == buildReducedModel of the
    unlocked one."""
    spec = load_robot(write_variant(tmp_path, scara_doc(locked)))
    full = to_pinocchio(load_robot(EXAMPLES["scara4"]))
    assert spec.joint_names == tuple(n for n in full.names[1:] if n not in locked)
    assert dict(spec.locked) == pytest.approx(locked)
    assert_same_dynamics(to_pinocchio(spec), reduced_reference(full, locked))


def test_dh_lock_frames_ride_on_the_previous_joint(tmp_path):
    """A surface frame on a locked DH joint's link: the contact point of the locked model is
    the full model's at the lock value (forward kinematics of both in Pinocchio)."""
    doc = yaml.safe_load(SURFACES["planar3_wall"].read_text())
    doc["constraint"]["surface"]["frame"] = "q2"  # the link of q2, which is locked below
    spec_full = load_robot(write_variant(tmp_path, doc, filename="full.yaml"))
    name = "q2"
    doc["lock"] = {name: 0.3}
    doc["trajectory"]["q2d"].pop(name)
    doc.pop("gains", None)
    spec = load_robot(write_variant(tmp_path, doc))
    from ahcgen.symbolic.constraint import constraint_form
    import casadi as ca

    full_form, form = constraint_form(spec_full), constraint_form(spec)
    p_full = ca.Function("p", [full_form.config], [full_form.point])
    p = ca.Function("p", [form.config], [form.point])
    rng = np.random.default_rng(0)
    k = spec_full.joint_names.index(name)
    for _ in range(5):
        q = rng.uniform(-1, 1, spec.n)
        q_full = np.insert(q, k, 0.3)
        np.testing.assert_allclose(np.asarray(p(q)).ravel(), np.asarray(p_full(q_full)).ravel(), atol=1e-12)


# ---- URDF: pin.buildReducedModel with the lock values ------------------------------------------
def test_urdf_lock_on_the_chain_matches_pinocchio(tmp_path):
    locked = {"wrist_3": 0.4, "shoulder_pan": -0.2}
    spec = load_robot(write_variant(tmp_path, ur6_doc(tmp_path, locked)))
    assert spec.joint_names == ("shoulder_lift", "elbow", "wrist_1", "wrist_2")
    full = pin.buildModelFromUrdf(str(UR6 / "ur6.urdf"))
    full.gravity.linear = np.array([0, 0, -9.81])
    assert_same_dynamics(to_pinocchio(spec), reduced_reference(full, locked))


def test_urdf_lock_of_a_surface_frame_joint(tmp_path):
    """ur6_plane with wrist_3 locked: tool0 rides on wrist_2; the contact point equals the
    full URDF model's tool0 at wrist_3 = 0.4."""
    import casadi as ca

    from ahcgen.symbolic.constraint import constraint_form

    spec = load_robot(write_variant(tmp_path, ur6_doc(tmp_path, {"wrist_3": 0.4}, plane=True)))
    full = pin.buildModelFromUrdf(str(UR6 / "ur6.urdf"))
    data = full.createData()
    form = constraint_form(spec)
    p = ca.Function("p", [form.config], [form.point])
    rng = np.random.default_rng(1)
    for _ in range(5):
        q = rng.uniform(-1, 1, spec.n)
        q_full = np.append(q, 0.4)
        pin.framesForwardKinematics(full, data, q_full)
        np.testing.assert_allclose(np.asarray(p(q)).ravel(),
                                   data.oMf[full.getFrameId("tool0")].translation, atol=1e-12)


def branch3_doc(root="base_link", tip="tool0", lock=None) -> dict:
    doc = {"name": "branch3", "kinematics": {"urdf": {"file": "branch3.urdf", "root": root, "tip": tip}},
           "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1 + 0.1*j3"}},
           "trajectory": {"q2d": {"j1": "0.5*sin(t)", "j3": "0.05*cos(t)"},
                          "lambda_d": {"j2": "2"}, "duration": 2.0, "dt": 0.01}}
    if lock:
        doc["lock"] = lock
    return doc


@pytest.mark.parametrize("locked", [{"branch_joint": 0.7}, {"j2": 0.5}, {"j2": -2.0, "branch_joint": -0.3}])
def test_urdf_lock_off_the_chain_and_continuous(tmp_path, locked):
    """branch3.urdf with the branch joint off the chain held at a value instead of 0, and/or
    the continuous j2 on the chain locked: dynamics of the full URDF model at those values
    (a continuous joint as (cos, sin)), restricted to the joints that move."""
    doc = branch3_doc(lock=locked)
    if "j2" in locked:
        doc["constraint"] = {"dependent": ["j3"], "omega": {"j3": "0.05*sin(j1)"}}
        doc["trajectory"] = {"q2d": {"j1": "0.5*sin(t)"}, "lambda_d": {"j3": "2"}, "duration": 1.0, "dt": 0.01}
    spec = load_robot(write_variant(tmp_path, doc, base=DATA))
    assert spec.joint_names == tuple(n for n in ("j1", "j2", "j3") if n not in locked)
    full = pin.buildModelFromUrdf(str(DATA / "branch3.urdf"))
    ours = to_pinocchio(spec)
    ours.gravity.linear = full.gravity.linear
    d1, d2 = ours.createData(), full.createData()
    rng = np.random.default_rng(5)
    n = spec.n

    def put(qf, name, value):
        jm = full.joints[full.getJointId(name)]
        if jm.nq == 2:
            qf[jm.idx_q:jm.idx_q + 2] = np.cos(value), np.sin(value)
        else:
            qf[jm.idx_q] = value
        return jm

    for _ in range(5):
        q, v, a = (rng.uniform(-1, 1, n) for _ in range(3))
        qf, vf, af = pin.neutral(full), np.zeros(full.nv), np.zeros(full.nv)
        for name, value in locked.items():
            put(qf, name, value)
        cols = []
        for k, name in enumerate(spec.joint_names):
            jm = put(qf, name, q[k])
            vf[jm.idx_v], af[jm.idx_v] = v[k], a[k]
            cols.append(jm.idx_v)
        np.testing.assert_allclose(_sym(pin.crba(ours, d1, q)), _sym(pin.crba(full, d2, qf))[np.ix_(cols, cols)],
                                   atol=1e-12)
        np.testing.assert_allclose(pin.rnea(ours, d1, q, v, a), pin.rnea(full, d2, qf, vf, af)[cols], atol=1e-12)


def test_urdf_root_in_the_middle_of_the_chain(tmp_path):
    """root = link2 (below j1, j2): the chain is j3 alone, expressed in link2's frame, with j1
    and j2 held at 0; compared with the full model's j3 column at j1 = j2 = 0, gravity
    rotated into link2's frame."""
    doc = {"name": "branch3", "gravity": [0, 0, 0],
           "kinematics": {"urdf": {"file": "branch3.urdf", "root": "link1b", "tip": "tool0"}},
           "constraint": {"dependent": ["j3"], "omega": {"j3": "0.1*sin(j2)"}},
           "trajectory": {"q2d": {"j2": "0.5*sin(t)"}, "lambda_d": {"j3": "1"}, "duration": 1.0, "dt": 0.01}}
    full = pin.buildModelFromUrdf(str(DATA / "branch3.urdf"))
    fdata = full.createData()
    q0 = pin.neutral(full)
    pin.framesForwardKinematics(full, fdata, q0)
    R = fdata.oMf[full.getFrameId("link1b", pin.BODY)].rotation
    g_base = np.array([0.0, 0.0, -9.81])
    doc["gravity"] = [float(x) for x in R.T @ g_base]
    spec = load_robot(write_variant(tmp_path, doc, base=DATA))
    assert spec.joint_names == ("j2", "j3")
    ours = to_pinocchio(spec)
    d1 = ours.createData()
    j2, j3 = (full.joints[full.getJointId(n)] for n in ("j2", "j3"))
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, v, a = (rng.uniform(-1, 1, 2) for _ in range(3))
        qf, vf, af = q0.copy(), np.zeros(full.nv), np.zeros(full.nv)
        qf[j2.idx_q:j2.idx_q + 2] = np.cos(q[0]), np.sin(q[0])
        qf[j3.idx_q] = q[1]
        vf[[j2.idx_v, j3.idx_v]], af[[j2.idx_v, j3.idx_v]] = v, a
        cols = [j2.idx_v, j3.idx_v]
        np.testing.assert_allclose(_sym(pin.crba(ours, d1, q)), _sym(pin.crba(full, fdata, qf))[np.ix_(cols, cols)],
                                   atol=1e-12)
        np.testing.assert_allclose(pin.rnea(ours, d1, q, v, a), pin.rnea(full, fdata, qf, vf, af)[cols], atol=1e-12)
    # the base is link1b: the first joint's placement is j2's origin in link1b
    np.testing.assert_allclose(np.asarray(spec.joints[0].translation), [0, 0.02, 0.1], atol=1e-12)


# ---- the good path through the CLI ------------------------------------------------------------
@pytest.mark.slow
def test_build_of_a_locked_dh_robot(tmp_path):
    """ahcgen build of scara4 with q2 locked: the generated model has 3 joints, LOCKED names
    q2, and its Mbar equals X' M X of Pinocchio's reduced model."""
    from ahcgen import load

    doc = scara_doc({"q2": 0.9})
    path = write_variant(tmp_path, doc)
    r = run_cli("build", path, "-o", tmp_path / "out", "-q")
    assert r.returncode == 0, r.output
    pkg = load(tmp_path / "out" / doc["name"])
    md = pkg.model
    assert md.LOCKED == {"q2": 0.9} and "q2" not in md.JOINT_NAMES and md.N_JOINTS == 3
    full = to_pinocchio(load_robot(EXAMPLES["scara4"]))
    ref = reduced_reference(full, {"q2": 0.9})
    data = ref.createData()
    rng = np.random.default_rng(4)
    for _ in range(3):
        q2 = md.desired(rng.uniform(0, md.DURATION))[0]
        q = np.zeros(md.N_JOINTS)
        q[list(md.INDEPENDENT)], q[list(md.DEPENDENT)] = q2, md.omega(q2)
        X = np.zeros((md.N_JOINTS, md.N_INDEPENDENT))
        X[list(md.INDEPENDENT)] = np.eye(md.N_INDEPENDENT)
        X[list(md.DEPENDENT)] = md.E(q2)
        np.testing.assert_allclose(md.Mbar(q2), X.T @ _sym(pin.crba(ref, data, q)) @ X, atol=1e-10)
        np.testing.assert_allclose(md.Gbar(q2), X.T @ pin.computeGeneralizedGravity(ref, data, q), atol=1e-10)


# ---- bad locks: exit 2, one line naming the key, nothing written ---------------------------------
def _refused(tmp_path, doc, *needles):
    path = write_variant(tmp_path, doc, base=DATA)
    out = tmp_path / "out"
    r = run_cli("build", path, "-o", out)
    assert r.returncode == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1, r.output
    for needle in needles:
        assert needle in lines[0], lines[0]
    assert not (out / doc["name"]).exists()
    return lines[0]


def test_lock_unknown_joint(tmp_path):
    _refused(tmp_path, scara_doc({"q9": 0.1}), "lock.q9", "unknown joint")


def test_lock_dependent_joint(tmp_path):
    doc = scara_doc()
    dep = doc["constraint"]["dependent"][0]
    doc["lock"] = {dep: 0.1}
    _refused(tmp_path, doc, f"lock.{dep}", "dependent joint")


def test_lock_every_joint_dh(tmp_path):
    spec = load_robot(EXAMPLES["scara4"])
    _refused(tmp_path, scara_doc({n: 0.0 for n in spec.joint_names}), "lock:", "every joint")


def test_lock_every_joint_urdf(tmp_path):
    _refused(tmp_path, branch3_doc(lock={"j1": 0, "j2": 0, "j3": 0}), "lock:", "every joint")


def test_lock_value_outside_urdf_limits(tmp_path):
    line = _refused(tmp_path, branch3_doc(lock={"branch_joint": 1.5}), "lock.branch_joint", "upper limit 1")
    assert "URDF" in line


def test_lock_fixed_urdf_joint(tmp_path):
    _refused(tmp_path, branch3_doc(lock={"mid_fixed": 0.0}), "lock.mid_fixed", "fixed joint")


def test_lock_not_a_number(tmp_path):
    _refused(tmp_path, scara_doc({"q2": "open"}), "lock.q2")


def test_lock_not_a_mapping(tmp_path):
    _refused(tmp_path, scara_doc(["q2"]), "lock:", "mapping")


def test_locked_joint_left_in_the_trajectory(tmp_path):
    doc = scara_doc()
    doc["lock"] = {"q2": 0.3}  # q2 still in Omega and trajectory.q2d
    doc["constraint"]["omega"] = {"q3": "0.2 - 0.03*cos(q1)"}
    _refused(tmp_path, doc, "trajectory.q2d.q2", "is locked (lock.q2)")


def test_locked_joint_left_in_omega(tmp_path):
    doc = scara_doc({"q2": 0.3})
    doc["constraint"]["omega"] = {"q3": "0.2 - 0.03*cos(q2)"}
    _refused(tmp_path, doc, "constraint.omega.q3", "is locked (lock.q2)")


def test_root_not_above_tip(tmp_path):
    _refused(tmp_path, branch3_doc(root="branch_link", tip="tool0"), "kinematics.urdf.root", "not above")
