"""robot.yaml -> RobotSpec -> Pinocchio, checked against independent constructions:
textbook DH products written here in numpy, and Pinocchio's own URDF parser."""
from __future__ import annotations

import hashlib

import numpy as np
import pinocchio as pin
import pytest
import sympy
import yaml

from helpers import DATA, write_variant

from ahcgen.description.expressions import parse_expression
from ahcgen.description.load import load_robot
from ahcgen.description.pinocchio_model import to_pinocchio
from ahcgen.description.schema import PRISMATIC, REVOLUTE, T
from ahcgen.errors import ExpressionError

q2, q3 = sympy.symbols("q2 q3", real=True)
SYMBOLS = {"q2": q2, "q3": q3}


# ---- expressions ------------------------------------------------------------------------
@pytest.mark.parametrize("text, expected", [
    ("0.2*sin(q2) - q3", sympy.Float(0.2) * sympy.sin(q2) - q3),
    ("q2**2 + q3**-1", q2**2 + 1 / q3),
    ("-q2**2", -(q2**2)),
    ("(q2 + 1)*(q3 - 2)/4", (q2 + 1) * (q3 - 2) / 4),
    ("+q2 - -q3", q2 + q3),
    ("atan2(q2, q3)", sympy.atan2(q2, q3)),
    ("sqrt(2)*pi/2", sympy.sqrt(2) * sympy.pi / 2),
    ("abs(q2) + exp(q3) + log(2)", sympy.Abs(q2) + sympy.exp(q3) + sympy.log(2)),
    ("tan(q2)+asin(q2)+acos(q3)+atan(q2)", sympy.tan(q2) + sympy.asin(q2) + sympy.acos(q3)
     + sympy.atan(q2)),
    ("sinh(q2)*cosh(q3)/tanh(q2)", sympy.sinh(q2) * sympy.cosh(q3) / sympy.tanh(q2)),
    ("q2**q3", q2**q3),
    ("2**(q2+1)", 2**(q2 + 1)),
    ("q2**64", q2**64),
    ("1e-3*q2", sympy.Float(1e-3) * q2),
    ("3", sympy.Integer(3)),
])
def test_expression_values(text, expected):
    result = parse_expression(text, SYMBOLS)
    assert sympy.simplify(result - expected) == 0


def test_expression_literal_types():
    assert parse_expression("3", {}) == sympy.Integer(3) and parse_expression("3", {}).is_Integer
    assert isinstance(parse_expression("0.5", {}), sympy.Float)
    assert parse_expression(2, {}) == 2 and parse_expression(0.25, {}) == sympy.Float(0.25)
    assert parse_expression("5 + sin(t)", {"t": T}).free_symbols == {T}


@pytest.mark.parametrize("text", [
    "__import__('os').system('x')", "q2.real", "q2[0]", "lambda: 1", "[x for x in q2]",
    "'abc'", "b'x'", "foo(q2)", "q2 < 1", "sin(x=q2)", "9**9**9", "2**(3*50)", "q2**100000",
    "q2 if q3 else 1", "q2 and q3", "(q2 := 1)", "f'{q2}'", "sin(*q2)", "sin(q2, q3)",
    "True", "None", "1j", "1e999", "q2 // 2", "q2 % 2", "~q2", "(q2, q3)", "sin", "e",
    "q9", "", "q2 +", "x" * 2001, "+".join(["q2"] * 200), "((9**64)**64)**64",
    "9**(q2 - q2 + 9**9)",
])
def test_expression_refused(text):
    with pytest.raises(ExpressionError):
        parse_expression(text, SYMBOLS)


def test_expression_forbidden_reason():
    with pytest.raises(ExpressionError, match="q1 is a dependent joint"):
        parse_expression("q1 + q2", SYMBOLS, {"q1": "q1 is a dependent joint"})


def test_expression_refused_values():
    for bad in (True, None, [1], {"a": 1}, float("nan"), float("inf")):
        with pytest.raises(ExpressionError):
            parse_expression(bad, SYMBOLS)


# ---- DH ------------------------------------------------------------------------------------
def rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x=0.0, y=0.0, z=0.0):
    h = np.eye(4)
    h[:3, 3] = x, y, z
    return h


def textbook_link_frames(convention, rows, q):
    """Base->link-i transforms from the textbook DH products (theta/d including q)."""
    frames, h = [], np.eye(4)
    for row, qi in zip(rows, q):
        if row["type"] == "revolute":
            theta, d = qi + row.get("offset", 0.0), row.get("d", 0.0)
        else:
            theta, d = row.get("theta", 0.0), qi + row.get("offset", 0.0)
        a, alpha = row.get("a", 0.0), row.get("alpha", 0.0)
        if convention == "modified":
            step = rot_x(alpha) @ trans(x=a) @ rot_z(theta) @ trans(z=d)
        else:
            step = rot_z(theta) @ trans(z=d) @ trans(x=a) @ rot_x(alpha)
        h = h @ step
        frames.append(h)
    return frames


def random_dh_table(rng, n):
    rows, links = [], []
    for i in range(n):
        kind = "prismatic" if rng.random() < 0.35 else "revolute"
        row = {"name": f"q{i + 1}", "type": kind, "a": float(rng.uniform(-0.5, 0.5)),
               "alpha": float(rng.uniform(-np.pi, np.pi)),
               "offset": float(rng.uniform(-1, 1))}
        if kind == "revolute":
            row["d"] = float(rng.uniform(-0.5, 0.5))
        else:
            row["theta"] = float(rng.uniform(-np.pi, np.pi))
        rows.append(row)
        r = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        moments = rng.uniform(0.5, 1.0, size=3) * 0.01
        inertia = r @ np.diag(moments) @ r.T
        links.append({"mass": float(rng.uniform(0.5, 3)),
                      "com": [float(x) for x in rng.uniform(-0.3, 0.3, 3)],
                      "inertia": {"xx": float(inertia[0, 0]), "yy": float(inertia[1, 1]),
                                  "zz": float(inertia[2, 2]), "xy": float(inertia[0, 1]),
                                  "xz": float(inertia[0, 2]), "yz": float(inertia[1, 2])}})
    return rows, links


def write_dh_yaml(tmp_path, convention, rows, links, name="robot"):
    names = [r["name"] for r in rows]
    doc = {"name": name, "gravity": [0.0, 0.0, -9.81],
           "kinematics": {"dh": {"convention": convention, "joints": rows}},
           "links": links,
           "constraint": {"dependent": [names[0]], "omega": {names[0]: "0"}},
           "trajectory": {"q2d": {n: "0.1*sin(t)" for n in names[1:]},
                          "lambda_d": {names[0]: "1"}, "duration": 1.0, "dt": 0.01}}
    return write_variant(tmp_path, doc, filename=f"{name}_{convention}.yaml")


@pytest.mark.parametrize("convention", ["modified", "standard"])
@pytest.mark.parametrize("seed", range(4))
def test_dh_forward_kinematics_and_com(tmp_path, convention, seed):
    rng = np.random.default_rng(seed)
    rows, links = random_dh_table(rng, n=int(rng.integers(2, 7)))
    spec = load_robot(write_dh_yaml(tmp_path, convention, rows, links))
    model = to_pinocchio(spec)
    data = model.createData()
    assert model.nq == model.nv == len(rows)
    for _ in range(3):
        q = rng.uniform(-2, 2, len(rows))
        pin.forwardKinematics(model, data, q)
        for i, (row, link, frame) in enumerate(zip(rows, links, textbook_link_frames(
                convention, rows, q))):
            joint_frame = data.oMi[i + 1].homogeneous
            # standard DH: link frame i = joint frame i * TransX(a_i) RotX(alpha_i)
            link_frame = joint_frame if convention == "modified" else (
                joint_frame @ trans(x=row["a"]) @ rot_x(row["alpha"]))
            np.testing.assert_allclose(link_frame, frame, atol=1e-12)
            com_base = frame[:3, :3] @ np.array(link["com"]) + frame[:3, 3]
            np.testing.assert_allclose(data.oMi[i + 1].act(model.inertias[i + 1].lever),
                                       com_base, atol=1e-12)
            i_link = np.array([[link["inertia"][a + b] if a + b in link["inertia"]
                                else link["inertia"][b + a] for b in "xyz"] for a in "xyz"])
            r_joint = data.oMi[i + 1].rotation
            np.testing.assert_allclose(r_joint @ model.inertias[i + 1].inertia @ r_joint.T,
                                       frame[:3, :3] @ i_link @ frame[:3, :3].T, atol=1e-12)


def test_dh_spec_contents(tmp_path):
    rows = [{"name": "q1", "type": "revolute", "alpha": "pi/2"},
            {"name": "q2", "type": "prismatic", "offset": 0.5, "theta": "-pi/2"},
            {"name": "q3", "type": "revolute", "a": 1.0}]
    links = [{"mass": 1.0, "com": [0, 0, 0], "inertia": {"xx": 1, "yy": 1, "zz": 1}}] * 3
    spec = load_robot(write_dh_yaml(tmp_path, "modified", rows, links, name="dhtest"))
    assert spec.joint_names == ("q1", "q2", "q3")
    assert [j.kind for j in spec.joints] == [REVOLUTE, PRISMATIC, REVOLUTE]
    assert all(j.axis == (0.0, 0.0, 1.0) for j in spec.joints)
    assert spec.joints[0].rotation[1] == (0.0, 0.0, -1.0)  # RotX(pi/2), snapped round-off
    assert spec.joints[1].translation == (0.0, 0.0, 0.5)
    assert spec.constraint.dependent == (0,) and spec.constraint.independent == (1, 2)
    assert [s.name for s in spec.constraint.joint_symbols] == ["q1", "q2", "q3"]
    assert all(s.is_real for s in spec.constraint.joint_symbols)
    assert spec.trajectory.q2d[0].free_symbols == {T}
    assert len(spec.input_hash) == 64 and spec.source.endswith("dhtest_modified.yaml")


def test_order_follows_robot_joint_order(tmp_path):
    rows = [{"name": n, "type": "revolute", "a": 0.5} for n in ("a1", "b2", "c3", "d4")]
    links = [{"mass": 1.0, "com": [0.2, 0, 0], "inertia": {"xx": 1, "yy": 1, "zz": 1}}] * 4
    path = write_dh_yaml(tmp_path, "standard", rows, links)
    doc = yaml.safe_load(path.read_text())
    doc["constraint"] = {"dependent": ["d4", "b2"], "omega": {"b2": "c3", "d4": "2*a1"}}
    doc["trajectory"]["q2d"] = {"c3": "t", "a1": "2*t"}
    doc["trajectory"]["lambda_d"] = {"d4": "4", "b2": "2"}
    write_variant(tmp_path, doc, filename=path.name)
    spec = load_robot(path)
    sym = dict(zip(spec.joint_names, spec.constraint.joint_symbols))
    assert spec.constraint.dependent == (1, 3) and spec.constraint.independent == (0, 2)
    assert spec.constraint.omega == (sym["c3"], 2 * sym["a1"])
    assert spec.trajectory.q2d == (2 * T, T)
    assert spec.trajectory.lambda_d == (2, 4)


def test_gains_forms(tmp_path):
    rows = [{"name": f"q{i}", "type": "revolute", "a": 0.5} for i in (1, 2, 3, 4)]
    links = [{"mass": 1.0, "com": [0.2, 0, 0], "inertia": {"xx": 1, "yy": 1, "zz": 1}}] * 4
    path = write_dh_yaml(tmp_path, "modified", rows, links)
    doc = yaml.safe_load(path.read_text())
    doc["gains"] = {"kr": 2, "Kv": [1, 2, 3], "Kp": [[2, 1, 0], [1, 2, 0], [0, 0, 1]],
                    "Kf": 3, "Gamma": [1, 2], "sigma": "1e-3", "rho": 4.5}
    write_variant(tmp_path, doc, filename=path.name)
    g = load_robot(path).gains
    assert g.kr == 2.0 and g.Kv == (1.0, 2.0, 3.0) and g.Kf == 3.0 and g.Gamma == (1.0, 2.0)
    assert g.Kp == ((2.0, 1.0, 0.0), (1.0, 2.0, 0.0), (0.0, 0.0, 1.0))
    assert g.sigma == pytest.approx(1e-3) and g.rho == 4.5


# ---- URDF ----------------------------------------------------------------------------------
def write_urdf_yaml(tmp_path, root="base_link", tip="tool0"):
    doc = {"name": "branch3", "kinematics": {"urdf": {"file": "branch3.urdf", "root": root,
                                                      "tip": tip}},
           "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1 + 0.1*j3"}},
           "trajectory": {"q2d": {"j1": "0.5*sin(t)", "j3": "0.05*cos(t)"},
                          "lambda_d": {"j2": "2"}, "duration": 2.0, "dt": 0.01}}
    return write_variant(tmp_path, doc, filename="branch3.yaml", base=DATA)


def test_urdf_chain(tmp_path):
    spec = load_robot(write_urdf_yaml(tmp_path))
    assert spec.joint_names == ("j1", "j2", "j3")
    assert [j.kind for j in spec.joints] == [REVOLUTE, REVOLUTE, PRISMATIC]
    assert spec.joints[1].axis == (0.0, 1.0, 0.0)
    assert spec.joints[2].axis == (-1.0, 0.0, 0.0)
    # link1 + the fixed link1b + the locked branch ride on j1
    assert spec.joints[0].inertia.mass == pytest.approx(1.5 + 0.4 + 0.8)
    urdf_bytes = (DATA / "branch3.urdf").read_bytes()
    yaml_bytes = (tmp_path / "branch3.yaml").read_bytes()
    assert spec.input_hash == hashlib.sha256(yaml_bytes + urdf_bytes).hexdigest()


def test_urdf_dynamics_match_pinocchio(tmp_path):
    """crba/rnea of the chain == the full URDF model's, with the branch held still at 0
    (then it moves rigidly with its parent, exactly as a locked joint)."""
    spec = load_robot(write_urdf_yaml(tmp_path))
    chain = to_pinocchio(spec)
    full = pin.buildModelFromUrdf(str(DATA / "branch3.urdf"))
    cdata, fdata = chain.createData(), full.createData()
    idx = [full.joints[full.getJointId(n)] for n in spec.joint_names]
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, v, a = (rng.uniform(-1, 1, 3) for _ in range(3))
        qf, vf, af = pin.neutral(full), np.zeros(full.nv), np.zeros(full.nv)
        for k, jm in enumerate(idx):
            if jm.nq == 2:  # continuous joint: (cos q, sin q)
                qf[jm.idx_q:jm.idx_q + 2] = np.cos(q[k]), np.sin(q[k])
            else:
                qf[jm.idx_q] = q[k]
            vf[jm.idx_v], af[jm.idx_v] = v[k], a[k]
        cols = [jm.idx_v for jm in idx]
        m_full = pin.crba(full, fdata, qf)
        m_full = np.triu(m_full) + np.triu(m_full, 1).T
        m_chain = pin.crba(chain, cdata, q)
        m_chain = np.triu(m_chain) + np.triu(m_chain, 1).T
        np.testing.assert_allclose(m_chain, m_full[np.ix_(cols, cols)], atol=1e-12)
        np.testing.assert_allclose(pin.rnea(chain, cdata, q, v, a),
                                   pin.rnea(full, fdata, qf, vf, af)[cols], atol=1e-12)


def test_urdf_shorter_chain(tmp_path):
    path = write_urdf_yaml(tmp_path, tip="link2")
    doc = yaml.safe_load(path.read_text())
    doc["constraint"]["omega"] = {"j2": "0.3*j1"}
    doc["trajectory"]["q2d"] = {"j1": "t"}
    write_variant(tmp_path, doc, filename=path.name)
    spec = load_robot(path)
    assert spec.joint_names == ("j1", "j2")
    assert spec.joints[1].inertia.mass == pytest.approx(1.2 + 0.6)  # locked j3 folds in


def test_urdf_root_fixed_to_base_rebases_the_chain(tmp_path):
    """root = a link fixed to the URDF root: the chain is expressed in that link's frame."""
    from_base = to_pinocchio(load_robot(write_urdf_yaml(tmp_path)))
    from_mount = to_pinocchio(load_robot(write_urdf_yaml(tmp_path, root="mount")))
    full = pin.buildModelFromUrdf(str(DATA / "branch3.urdf"))
    mount = full.frames[full.getFrameId("mount", pin.BODY)].placement
    q = np.array([0.3, -0.7, 0.05])
    d_base, d_mount = from_base.createData(), from_mount.createData()
    pin.forwardKinematics(from_base, d_base, q)
    pin.forwardKinematics(from_mount, d_mount, q)
    for i in range(1, 4):
        np.testing.assert_allclose((mount * d_mount.oMi[i]).homogeneous,
                                   d_base.oMi[i].homogeneous, atol=1e-12)
