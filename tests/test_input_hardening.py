"""Bad input that used to get through (issue 22, section 3): crashes, hangs, tracebacks and
wrong refusals, each reproduced here and required to end in exit 2 with one line
``ahcgen: error: <file>: <key>: <problem>`` -- or in a correct build where the input is
valid (a fixed joint with a zero axis, the example-robot-data Kinova).

The URDF tree check (ahcgen/description/urdf_tree.py) also gets a property test: random
trees pass; a cycle, a second parent, a duplicate joint name are refused naming the joint.
"""
from __future__ import annotations

import os
import re
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings, strategies as st

from ahcgen.description.load import MAX_JOINTS, load_robot
from ahcgen.description.urdf_tree import TreeError, check_tree
from ahcgen.errors import InputError

from helpers import DATA, CliResult, edited, run_cli, run_cli_batch, write_variant

BRANCH3 = (DATA / "branch3.urdf").read_text()
END = "</robot>"
BASE = {
    "name": "branch3",
    "kinematics": {"urdf": {"file": "robot.urdf", "root": "base_link", "tip": "tool0"}},
    "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1"}},
    "trajectory": {"q2d": {"j1": "sin(t)", "j3": "0.05*t"}, "lambda_d": {"j2": "2"},
                   "duration": 1.0, "dt": 0.01},
}
ROBOTS = Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / \
    "site-packages" / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
KINOVA = ROBOTS / "kinova_description" / "robots" / "kinova.urdf"


def doc(**changes) -> dict:
    """BASE with dotted keys replaced: doc(**{"gains": "auto"})."""
    return edited(BASE, changes)


def write(directory: Path, document, urdf: str = BRANCH3) -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "robot.urdf").write_text(urdf)
    if not isinstance(document, str):
        return write_variant(directory, document, filename="robot.yaml")
    path = directory / "robot.yaml"
    path.write_text(document)
    return path


def cli(args, cwd: Path, env=None) -> CliResult:
    return run_cli(*args, cwd=cwd, env=env, timeout=300, in_process=False)


def assert_one_line(result: CliResult, key: str, word: str, file: str = "robot.yaml") -> str:
    assert result.returncode == 2, result.stderr[-3000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr[-3000:]
    line = lines[0]
    assert line.startswith(f"ahcgen: error: {file}: {key}"), line
    assert word in line, line
    assert "Traceback" not in result.stderr
    return line


def extra_joint(name: str, parent: str, child: str, kind: str = "fixed") -> str:
    axis = '<axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>' if kind != "fixed" else ""
    return BRANCH3.replace(END, f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
                                f'<child link="{child}"/>{axis}</joint>{END}')


def no_inertial(text: str) -> str:
    return re.sub(r"<inertial>.*?</inertial>", "", text, flags=re.S)


# ---- every reproducer through the CLI (run concurrently, once for the module) ------------------
LONG_URDF = "u" * 260 + ".urdf"
TAG_YAML = yaml.safe_dump(BASE)
QUIET = ["-o", "out", "-q"]
# (id, robot.yaml document or text, URDF text, extra CLI args, key, a word of the message)
CLI_CASES = [
    # crashes (segmentation faults in Pinocchio) and tracebacks on the URDF tree
    ("cycle", doc(), extra_joint("loop", "link2", "link1"), [], "kinematics.urdf.file", "'loop'"),
    ("cycle_through_root", doc(), extra_joint("up", "tool0", "base_link"), [], "kinematics.urdf.file",
     "cycle"),
    ("two_parents", doc(), extra_joint("extra", "base_link", "link2"), [], "kinematics.urdf.file", "'extra'"),
    ("parallel_joint", doc(), extra_joint("j3b", "link2", "link3", "prismatic"), [], "kinematics.urdf.file",
     "'j3b'"),
    ("self_loop", doc(), extra_joint("self", "link3", "link3"), [], "kinematics.urdf.file", "'self'"),
    ("duplicate_joint_name", doc(), BRANCH3.replace(END, '<link name="x"/><joint name="j1" type="fixed">'
                                                         '<parent link="link3"/><child link="x"/></joint>' + END),
     [], "kinematics.urdf.file", "'j1'"),
    ("unknown_child_link", doc(), extra_joint("dangling", "link3", "nowhere"), [], "kinematics.urdf.file",
     "'dangling'"),
    # tracebacks: YAML tags
    ("map_tag_sequence", TAG_YAML.replace("name: branch3", "name: !!map [1]"), BRANCH3, [], "line", "!!map"),
    ("map_tag_scalar", TAG_YAML.replace("name: branch3", "name: !!map foo"), BRANCH3, [], "line", "!!map"),
    ("map_tag_nested", TAG_YAML.replace("name: branch3", "name: branch3\ngravity: !!map [[0.25, 0]]"), BRANCH3,
     [], "line", "!!map"),
    ("timestamp_tag", TAG_YAML.replace("name: branch3", "name: !!timestamp x"), BRANCH3, [], "<yaml>", "tag"),
    # tracebacks: singular models and degenerate gains
    ("bandwidth_tiny", doc(**{"gains": {"auto": {"bandwidth": 1e-300}}}), BRANCH3, [], "gains.auto.bandwidth",
     "minimum"),
    ("no_inertial", doc(), no_inertial(BRANCH3), [], "kinematics.urdf.file", "no mass"),
    ("no_inertial_auto", doc(gains="auto"), no_inertial(BRANCH3), [], "kinematics.urdf.file", "no mass"),
    ("masses_zero", doc(), re.sub(r'<mass value="[^"]*"/>', '<mass value="0"/>', BRANCH3), [],
     "kinematics.urdf.file", "moves no mass"),
    ("gamma_denormal", doc(**{"gains": {"Gamma": 1e-309}}), BRANCH3, [], "gains.Gamma", "minimum"),
    ("negative_ixx", doc(), BRANCH3.replace('ixx="0.011"', 'ixx="-0.1"'), [], "kinematics.urdf.file",
     "negative moment"),
    ("outdir_name_too_long", doc(), BRANCH3, ["-o", "a" * 300], "-o", "longer than"),
    ("urdf_name_too_long", doc(**{"kinematics.urdf.file": LONG_URDF}), BRANCH3, [], "kinematics.urdf.file",
     "too long"),
    # messages
    ("axis_huge", doc(), BRANCH3.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1e300 0"/>'), [],
     "kinematics.urdf.file", "out of range"),
    ("moving_zero_axis", doc(), BRANCH3.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>'), [],
     "kinematics.urdf.file", "axis is zero"),
    # (refused by the build, after its progress lines: -q)
    ("kv_huge", doc(**{"gains": {"Kv": 1e4}}), BRANCH3, QUIET, "gains.Kv", "Kv scaled by"),
    ("dt_long", doc(**{"trajectory.dt": 0.3}), BRANCH3, QUIET, "gains.Kv", "trajectory.dt <="),
    ("yaml_too_large", "#" * 200_000 + "\n", BRANCH3, [], "<file>", "limit"),
    # hangs and unbounded sizes
    ("nested_powers", doc(**{"trajectory.q2d.j1": "((((5*t)**64)**64)**64)**64"}), BRANCH3, [],
     "trajectory.q2d.j1", "nested powers"),
    ("nested_powers_deeper", doc(**{"trajectory.q2d.j1": "((((((2*t)**64)**64)**64)**64)**64)**64"}), BRANCH3, [],
     "trajectory.q2d.j1", "nested powers"),
    ("complex_intermediate", doc(**{"constraint.omega.j2": "atan2(-log(asin(pi)), 102.98)"}), BRANCH3, [],
     "constraint.omega.j2", "asin"),
    ("complex_intermediate_t", doc(**{"trajectory.q2d.j1": "t + 0*log(asin(pi))"}), BRANCH3, [],
     "trajectory.q2d.j1", "domain"),
]
CLI_IDS = [c[0] for c in CLI_CASES]
assert len(set(CLI_IDS)) == len(CLI_IDS)


@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    root = tmp_path_factory.mktemp("hardening")
    cases = []
    for case_id, document, urdf, args, key, word in CLI_CASES:
        directory = root / case_id
        write(directory, document, urdf)
        cases.append((case_id, document, urdf, args, key, word, directory))
    jobs = [(["build", "robot.yaml", *(c[3] or ["-o", "out"])], c[-1], None) for c in cases]
    results = dict(zip(CLI_IDS, run_cli_batch(jobs)))  # one process apart from pytest for them all
    return {c[0]: c[-1] for c in cases}, results


@pytest.mark.parametrize("case_id, document, urdf, args, key, word", CLI_CASES, ids=CLI_IDS)
def test_refused_in_one_line(cli_results, case_id, document, urdf, args, key, word):
    dirs, results = cli_results
    line = assert_one_line(results[case_id], key, word)
    assert "RuntimeWarning" not in results[case_id].stderr
    out = dirs[case_id] / "out"
    assert not out.exists() or not any(out.iterdir()), line


def test_zero_axis_message_does_not_say_not_finite(cli_results):
    _, results = cli_results
    assert "not finite" not in results["axis_huge"].stderr
    assert "zero" not in results["axis_huge"].stderr


def test_suggested_dt_passes(cli_results, tmp_path):
    """The refusal of dt = 0.3 names a smaller dt; a build at that dt passes the check."""
    _, results = cli_results
    line = results["dt_long"].stderr
    assert "no positive Kv" in line
    dt = float(re.search(r"trajectory\.dt <= ([0-9.e-]+) s", line).group(1))
    assert 0 < dt < 0.3
    path = write(tmp_path, doc(**{"trajectory.dt": dt}))
    result = cli(["build", str(path), "-o", str(tmp_path / "out"), "-q"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


def test_suggested_kv_factor_passes(cli_results, tmp_path):
    _, results = cli_results
    factor = float(re.search(r"Kv scaled by ([0-9.e-]+)", results["kv_huge"].stderr).group(1))
    path = write(tmp_path, doc(**{"gains": {"Kv": 1e4 * factor}}))
    result = cli(["build", str(path), "-o", str(tmp_path / "out"), "-q"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


# ---- the URDF tree: loader-level checks ----------------------------------------------------------
@pytest.mark.parametrize("urdf, joint", [
    (extra_joint("loop", "link2", "link1"), "loop"),
    (extra_joint("extra", "base_link", "link2"), "extra"),
    (extra_joint("j3b", "link2", "link3", "prismatic"), "j3b"),
    (extra_joint("mid_fixed", "link3", "mount"), "mid_fixed"),
], ids=["cycle", "two_parents", "parallel", "duplicate_name"])
def test_load_robot_names_the_joint(tmp_path, urdf, joint):
    with pytest.raises(InputError) as info:
        load_robot(write(tmp_path, doc(), urdf))
    assert info.value.key == "kinematics.urdf.file"
    assert repr(joint) in info.value.problem
    assert "\n" not in str(info.value)


def test_a_mimic_joint_on_the_chain_is_refused_and_a_locked_one_accepted(tmp_path):
    """A URDF <mimic> couples a joint to another: built as an independent joint it would give
    a wrong model, so a moving one on the chain is refused, naming both joints."""
    mimic = BRANCH3.replace('<axis xyz="0 1 0"/>\n  </joint>', '<axis xyz="0 1 0"/><mimic joint="j1" multiplier="2"/>\n  </joint>', 1)
    assert mimic != BRANCH3 and "<mimic" in mimic
    with pytest.raises(InputError) as info:
        load_robot(write(tmp_path / "moving", doc(), mimic))
    assert info.value.key == "kinematics.urdf.file"
    assert "'j2' mimics 'j1'" in info.value.problem and "\n" not in str(info.value)
    locked = doc(**{"lock": {"j2": 0.1}, "constraint.dependent": ["j3"], "constraint.omega": {"j3": "0.3*j1"},
                    "trajectory.q2d": {"j1": "sin(t)"}, "trajectory.lambda_d": {"j3": "2"}})
    assert load_robot(write(tmp_path / "locked", locked, mimic)).joint_names == ("j1", "j3")


def test_two_roots_refused():
    text = BRANCH3.replace(END, '<link name="floating_alone"/>' + END)
    with pytest.raises(TreeError, match="floating_alone"):
        check_tree(text)


def test_unknown_tip_refused_before_pinocchio():
    with pytest.raises(TreeError) as info:
        check_tree(BRANCH3, "base_link", "gripper")
    assert info.value.field == "tip" and "'gripper'" in info.value.problem


# ---- the URDF tree: a property test ------------------------------------------------------------
def _urdf(links: list[str], joints: list[tuple[str, str, str]]) -> str:
    body = "".join(f'<link name="{n}"/>' for n in links)
    body += "".join(f'<joint name="{j}" type="fixed"><parent link="{p}"/><child link="{c}"/></joint>'
                    for j, p, c in joints)
    return f'<robot name="r">{body}</robot>'


@st.composite
def trees(draw):
    """(links, joints): a random tree of 1..12 links, link i > 0 hanging from a link < i,
    links and joints written in a random order."""
    n = draw(st.integers(min_value=1, max_value=12))
    parents = [draw(st.integers(min_value=0, max_value=i - 1)) for i in range(1, n)]
    links = [f"l{i}" for i in range(n)]
    joints = [(f"j{i}", f"l{p}", f"l{i}") for i, p in enumerate(parents, start=1)]
    links = draw(st.permutations(links))
    joints = draw(st.permutations(joints))
    return list(links), list(joints), parents


def _ancestors(parents: list[int], i: int) -> list[int]:
    out = []
    while i > 0:
        i = parents[i - 1]
        out.append(i)
    return out


SETTINGS = settings(max_examples=200, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(trees())
def test_random_trees_pass(tree):
    links, joints, parents = tree
    check_tree(_urdf(links, joints))
    # and every link above another is accepted as a root for it
    for i in range(1, len(links)):
        for a in _ancestors(parents, i):
            check_tree(_urdf(links, joints), f"l{a}", f"l{i}")


def _refused(text: str, joint: str) -> None:
    with pytest.raises(TreeError) as info:
        check_tree(text)
    assert info.value.field == "file"
    assert repr(joint) in info.value.problem, info.value.problem
    assert "\n" not in info.value.problem


@SETTINGS
@given(trees(), st.data())
def test_cycles_refused(tree, data):
    """A joint from a link down the tree back to one of its ancestors (or itself)."""
    links, joints, parents = tree
    i = data.draw(st.integers(min_value=0, max_value=len(links) - 1))
    up = [i] + _ancestors(parents, i)
    a = data.draw(st.sampled_from(up))
    where = data.draw(st.integers(min_value=0, max_value=len(joints)))
    joints = joints[:where] + [("closing", f"l{i}", f"l{a}")] + joints[where:]
    text = _urdf(links, joints)
    with pytest.raises(TreeError) as info:
        check_tree(text)
    problem = info.value.problem
    assert "\n" not in problem
    if a == i:
        assert "'closing'" in problem and "same link" in problem
    elif a == 0:
        # the root then has a parent: the joint is named either as closing the cycle or
        # (when the root's new parent joint comes first) as the one whose child already has one
        assert "'closing'" in problem or "cycle" in problem
    else:  # l{a} already has its parent joint: the second one into it is named
        first = next(j for j, _, c in joints if c == f"l{a}")
        second = next(j for j, _, c in joints if c == f"l{a}" and j != first)
        assert repr(second) in problem


@SETTINGS
@given(trees(), st.data())
def test_second_parent_refused(tree, data):
    links, joints, parents = tree
    if len(links) < 2:
        return
    child = data.draw(st.integers(min_value=1, max_value=len(links) - 1))
    others = [k for k in range(len(links)) if k != child]
    parent = data.draw(st.sampled_from(others))
    joints = joints + [("second", f"l{parent}", f"l{child}")]
    text = _urdf(links, joints)
    with pytest.raises(TreeError) as info:
        check_tree(text)
    problem = info.value.problem
    assert "\n" not in problem
    assert "'second'" in problem


@SETTINGS
@given(trees(), st.data())
def test_duplicate_joint_names_refused(tree, data):
    links, joints, _ = tree
    if len(joints) < 1:
        return
    name = data.draw(st.sampled_from([j for j, _, _ in joints]))
    links = links + ["extra_link"]
    joints = joints + [(name, links[0], "extra_link")]
    _refused(_urdf(links, joints), name)


# ---- refused where it should be accepted ---------------------------------------------------------
def test_fixed_joint_zero_axis_accepted(tmp_path):
    urdf = BRANCH3.replace('<parent link="link3"/><child link="tool0"/>',
                           '<parent link="link3"/><child link="tool0"/><axis xyz="0 0 0"/>')
    spec = load_robot(write(tmp_path, doc(), urdf))
    assert spec.joint_names == ("j1", "j2", "j3")


def test_joint_named_like_a_link_accepted(tmp_path):
    """Joints and links have separate names in URDF (anymal, z1, so100 reuse them);
    Pinocchio's reduction of the locked branch found "several frames" by that name.
    The chain equals the same robot's with the joint renamed."""
    renamed = BRANCH3.replace('name="j3"', 'name="link3"')
    document = doc(**{"trajectory.q2d": {"j1": "sin(t)", "link3": "0.05*t"}})
    a = load_robot(write(tmp_path / "a", document, renamed))
    b = load_robot(write(tmp_path / "b", doc()))
    assert a.joint_names == ("j1", "j2", "link3")
    for x, y in zip(a.joints, b.joints):
        np.testing.assert_allclose(x.rotation, y.rotation, atol=1e-15)
        np.testing.assert_allclose(x.translation, y.translation, atol=1e-15)
        assert x.inertia == y.inertia and x.axis == y.axis


def test_fixed_joint_named_like_its_link_accepted(tmp_path):
    """b1-z1's fixed joint gripperStator has the name of its child link."""
    a = load_robot(write(tmp_path / "a", doc(), BRANCH3.replace('name="mid_fixed"', 'name="link1b"')))
    b = load_robot(write(tmp_path / "b", doc()))
    for x, y in zip(a.joints, b.joints):
        np.testing.assert_allclose(x.translation, y.translation, atol=1e-15)
        assert x.inertia == y.inertia


def test_rounding_negative_moment_accepted_real_one_refused(tmp_path):
    """icub writes ixx = -5.4e-20 (rounding: taken as 0); -1e-3 is refused."""
    spec = load_robot(write(tmp_path / "a", doc(), BRANCH3.replace('ixx="0.002"', 'ixx="-5.42101e-20"')))
    assert min(np.diag(spec.joints[2].inertia.inertia_com)) >= 0
    with pytest.raises(InputError, match="negative moment"):
        load_robot(write(tmp_path / "b", doc(), BRANCH3.replace('ixx="0.002"', 'ixx="-1e-3"')))


def test_zero_zero_position_limit_is_no_limit(tmp_path):
    """<limit lower="0" upper="0"> on a revolute joint (double_pendulum.urdf) is "not given"."""
    urdf = BRANCH3.replace('<limit lower="-3" upper="3" effort="10" velocity="5"/>',
                           '<limit lower="0" upper="0" effort="0" velocity="0"/>')
    spec = load_robot(write(tmp_path, doc(), urdf))
    if spec.limits:
        assert spec.limits[0].lower is None and spec.limits[0].upper is None


needs_robots = pytest.mark.skipif(not KINOVA.exists(), reason="example-robot-data not installed")


@needs_robots
def test_kinova_builds_with_an_omega(tmp_path):
    """example-robot-data's Kinova (fixed joints with axis 0 0 0) builds as a new user writes it."""
    (tmp_path / "kinova.urdf").write_text(KINOVA.read_text())
    names = [f"j2s6s200_joint_{i}" for i in range(1, 7)]
    document = {
        "name": "kinova",
        "kinematics": {"urdf": {"file": "kinova.urdf", "root": "base", "tip": "j2s6s200_end_effector"}},
        "constraint": {"dependent": [names[5]], "omega": {names[5]: f"0.5*{names[4]} + 0.2"}},
        "trajectory": {"q2d": {names[0]: "0.3*sin(0.5*t)", names[1]: "3.0 + 0.2*sin(0.7*t)",
                               names[2]: "2.0 + 0.2*sin(0.6*t)", names[3]: "0.3*sin(0.4*t)",
                               names[4]: "2.0 + 0.3*sin(0.8*t)"},
                       "lambda_d": {names[5]: "1 + 0.2*sin(t)"}, "duration": 2.0, "dt": 0.001},
        "gains": "auto",
    }
    write_variant(tmp_path, document)
    result = cli(["build", "kinova.yaml", "-o", "out", "-q"], tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert (tmp_path / "out" / "kinova" / "model.py").exists()


@needs_robots
def test_kinova_surface_loads(tmp_path):
    (tmp_path / "kinova.urdf").write_text(KINOVA.read_text())
    names = [f"j2s6s200_joint_{i}" for i in range(1, 7)]
    document = {
        "name": "kinova_plane",
        "kinematics": {"urdf": {"file": "kinova.urdf", "root": "base", "tip": "j2s6s200_end_effector"}},
        "constraint": {"dependent": [names[2]], "surface": {"frame": "j2s6s200_end_effector",
                                                            "phi": ["z - 1.05"], "guess": {names[2]: 2.2}}},
        "trajectory": {"q2d": {names[0]: "0.3*sin(0.5*t)", names[1]: "3.0 + 0.1*sin(0.7*t)",
                               names[3]: "0.3*sin(0.4*t)", names[4]: "2.0 + 0.2*sin(0.8*t)",
                               names[5]: "0.5*sin(0.3*t)"},
                       "lambda_d": {names[2]: "5"}, "duration": 2.0, "dt": 0.001},
        "gains": "auto",
    }
    spec = load_robot(write_variant(tmp_path, document))
    assert spec.n == 6 and spec.constraint.surface is not None


@needs_robots
@pytest.mark.parametrize("relative", ["ur_description/urdf/ur5_robot.urdf",
                                      "panda_description/urdf/panda.urdf"])
def test_real_robots_pass_the_tree_and_number_checks(relative):
    from ahcgen.description.urdf import check_numbers

    path = ROBOTS / relative
    if not path.exists():
        pytest.skip(f"{relative} not in this example-robot-data")
    text = path.read_text()
    check_numbers(text)
    check_tree(text)


# ---- gains: auto with friction columns ------------------------------------------------------------
FRICTION_URDF = BRANCH3.replace('<axis xyz="0 1 0"/>', '<axis xyz="0 1 0"/><dynamics damping="0.1" friction="0.2"/>') \
    .replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 1"/><dynamics damping="0.3" friction="0.4"/>')


def test_auto_gains_with_urdf_friction(tmp_path):
    """<dynamics damping friction> gives friction columns; gains: auto used to fail on
    T @ pi (the friction columns beside the 10n inertial parameters)."""
    from ahcgen.derivation import derive

    spec = load_robot(write(tmp_path, doc(gains="auto"), FRICTION_URDF))
    columns = spec.friction_columns()
    assert len(columns) == 4  # viscous and Coulomb on j1 and j2
    d = derive(spec)
    gains = {name: {"Gamma": g.Gamma} for name, g in d.spec.gains.resolved}
    p = len(d.regressors.base1.columns) + len(d.regressors.base2.columns)
    for name in ("lagrange", "table"):
        gamma = np.asarray(gains[name]["Gamma"])
        assert gamma.shape == (p,) and np.isfinite(gamma).all() and (gamma > 0).all()
    ne = np.asarray(gains["newton_euler"]["Gamma"])
    assert ne.shape == (13 * spec.n,) and np.isfinite(ne).all() and (ne > 0).all()


def test_newton_euler_layout_places_friction_entries():
    """The 10n + nf standard-parameter Gamma goes into m_hat's 13-entry rows at the
    (joint, kind) of each column; kinds without a column take 1."""
    from types import SimpleNamespace

    from ahcgen.gains.auto import newton_euler_layout

    spec = SimpleNamespace(n=2, friction_columns=lambda: ((0, 1), (1, 0), (1, 2)))
    gamma = np.arange(1.0, 24.0)  # 20 inertial + 3 friction
    out = newton_euler_layout(spec, gamma).reshape(2, 13)
    assert out[0, :10].tolist() == list(range(1, 11)) and out[1, :10].tolist() == list(range(11, 21))
    assert out[0, 10:].tolist() == [1.0, 21.0, 1.0]
    assert out[1, 10:].tolist() == [22.0, 1.0, 23.0]


def test_singular_mbar_along_the_trajectory_is_one_line():
    """A configuration of the trajectory where an independent joint moves no mass: the
    gains' check names the time and the joint instead of LinAlgError."""
    from types import SimpleNamespace

    from ahcgen.gains.along import AlongTrajectory, check_inertia

    spec = SimpleNamespace(source="robot.yaml", joint_names=("a", "b", "c"),
                           constraint=SimpleNamespace(independent=(0, 2)))
    Mbar = np.array([np.eye(2), np.diag([1.0, 0.0]), np.eye(2)])
    along = AlongTrajectory(np.array([0.0, 0.5, 1.0]), np.zeros((3, 3)), Mbar)
    with pytest.raises(InputError) as info:
        check_inertia(spec, along)
    assert info.value.key == "trajectory.q2d"
    assert "t = 0.5 s" in info.value.problem and "joint c" in info.value.problem
    check_inertia(spec, AlongTrajectory(np.array([0.0]), np.zeros((1, 3)), np.eye(2)[None]))


# ---- expressions: bounded as a whole ---------------------------------------------------------------
@pytest.mark.parametrize("text, word", [
    ("((((5*t)**64)**64)**64)**64", "nested powers"),
    ("(t**8)**9", "nested powers"),
    ("(1e15*t)**64", "out of range"),
    ("atan2(-log(asin(pi)), 102.98)", "asin"),
    ("sqrt(-1)*0 + t", "sqrt"),
    ("t + 1e10*1e10/1e10", "out of range"),
])
def test_expressions_refused(text, word):
    import sympy

    from ahcgen.description.expressions import parse_expression
    from ahcgen.errors import ExpressionError

    with pytest.raises(ExpressionError, match=re.escape(word)):
        parse_expression(text, {"t": sympy.Symbol("t", real=True)})


@pytest.mark.parametrize("text, expected", [("(t**2)**3", "t**6"), ("(sin(t)**2)**32", "sin(t)**64"),
                                            ("(t**8*t**8)**8", "t**128")])
def test_expressions_within_the_power_bound_accepted(text, expected):
    import sympy

    from ahcgen.description.expressions import parse_expression

    t = sympy.Symbol("t", real=True)
    assert parse_expression(text, {"t": t}) == sympy.sympify(expected, locals={"t": t})


# ---- limits: robot size and run length -------------------------------------------------------------
def _dh_chain(n: int) -> dict:
    joints = [{"name": f"q{i + 1}", "type": "revolute", "a": 0.1 if i else 0.0} for i in range(n)]
    links = [{"mass": 1.0, "com": [0.05, 0, 0], "inertia": {"xx": 0.01, "yy": 0.01, "zz": 0.01}}] * n
    return {"name": f"dh{n}", "kinematics": {"dh": {"convention": "modified", "joints": joints}}, "links": links,
            "constraint": {"dependent": [f"q{n}"], "omega": {f"q{n}": "0.5*q1"}},
            "trajectory": {"q2d": {f"q{i + 1}": f"0.1*sin(t + {i})" for i in range(n - 1)},
                           "lambda_d": {f"q{n}": "1"}, "duration": 1.0, "dt": 0.01}}


def test_joint_limit(tmp_path):
    path = write_variant(tmp_path, _dh_chain(MAX_JOINTS + 1), filename="robot.yaml")
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert info.value.key == "kinematics.dh.joints" and str(MAX_JOINTS) in info.value.problem
    write_variant(tmp_path, _dh_chain(MAX_JOINTS), filename="robot.yaml")
    assert load_robot(path).n == MAX_JOINTS


def test_run_length_and_sweep_limits(tmp_path):
    path = write(tmp_path, doc())
    cases = [(["simulate", "robot.yaml", "--controller", "lagrange", "--duration", "1e300"], "--duration", "range"),
             (["simulate", "robot.yaml", "--controller", "lagrange", "--duration", "6000"], "--duration", "ticks"),
             (["flops", "--sweep", "100000"], "--sweep", "limit")]
    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(lambda c: cli(c[0], tmp_path), cases))
    for (args, key, word), result in zip(cases, results):
        file = "flops" if args[0] == "flops" else path.name
        assert_one_line(result, key, word, file=file)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_fifo_inputs_refused_without_blocking(tmp_path):
    fifo = tmp_path / "robot.yaml"
    os.mkfifo(fifo)
    with pytest.raises(InputError, match="not a regular file"):
        load_robot(fifo)
    os.mkfifo(tmp_path / "pipe.urdf")
    path = write_variant(tmp_path, doc(**{"kinematics.urdf.file": "pipe.urdf"}), filename="r.yaml")
    with pytest.raises(InputError, match="not a regular file"):
        load_robot(path)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_table_fifo_refused_and_truncation_harmless(built, tmp_path):
    """table.bin is read into memory: a FIFO is refused at once, and a table truncated on
    disk under a loaded Table (the Python backend) changes nothing (it was memory-mapped:
    a bus error)."""
    _, pkg = built("planar3")
    import importlib

    table_module = importlib.import_module(pkg.__name__ + ".tablefile")
    os.mkfifo(tmp_path / "table.bin")
    with pytest.raises(table_module.TableError, match="not a regular file"):
        pkg.load_table(tmp_path / "table.bin")
    copy_path = tmp_path / "copy.bin"
    copy_path.write_bytes(Path(pkg.__file__).with_name("table.bin").read_bytes())
    table = pkg.load_table(copy_path)
    last = np.array(table.row(len(table) - 1)[0])
    with open(copy_path, "r+b") as f:
        f.truncate(100)
    np.testing.assert_array_equal(table.row(len(table) - 1)[0], last)
    controller = pkg.TableController(table=table)
    assert controller.table is table


# ---- outputs that cannot be written ----------------------------------------------------------------
@pytest.mark.parametrize("target, word", [("/dev/full", "not a regular file"), ("/proc/version", "kernel file")])
def test_simulate_csv_targets_refused(tmp_path, target, word):
    if not Path(target).exists():
        pytest.skip(f"no {target} here")
    write(tmp_path, doc())
    result = cli(["simulate", "robot.yaml", "--controller", "lagrange", "--csv", target], tmp_path)
    assert_one_line(result, "--csv", word)


def test_csv_write_failure_is_one_line(monkeypatch):
    """A write that fails during the run (a full disk) is CsvWriteError, which the
    command turns into its --csv line (the file object fails like /dev/full)."""
    import errno
    from types import SimpleNamespace

    import ahcgen.simulate.recorder as recorder

    class Full:
        def write(self, _text):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(recorder, "csv_row", lambda row, with_identifiable: ["x"])
    rec = recorder.Recorder({}, None, None, None, 0.01, csv_path=None)
    rec._path, rec._fh = "out.csv", Full()
    rec._writer = recorder.csv.writer(rec._fh)
    row = SimpleNamespace(**{key: 0.0 for key in recorder.SERIES})
    with pytest.raises(recorder.CsvWriteError, match="No space left"):
        rec.record(row)
    with pytest.raises(recorder.CsvWriteError):
        rec.close()


# ---- the last-resort line while loading --------------------------------------------------------------
def test_unexpected_library_error_while_loading_is_one_line(tmp_path, monkeypatch):
    import ahcgen.description.load as load_module

    path = write(tmp_path, doc())

    def broken(*_args, **_kwargs):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(load_module, "read_trajectory", broken)
    with pytest.raises(InputError) as info:
        load_robot(path)
    assert info.value.key == "trajectory" and "LinAlgError" in info.value.problem
    monkeypatch.setenv("AHCGEN_DEBUG", "1")
    with pytest.raises(np.linalg.LinAlgError):
        load_robot(path)
