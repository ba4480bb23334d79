"""Every bad robot.yaml is refused with one located message (file, key, problem).

Each case runs twice: through ``load_robot`` (InputError with the exact key), and through
the CLI as a subprocess (exit code 2, exactly one stderr line naming file and key, no
traceback, nothing written).  The CLI twins are skipped only while ahcgen/cli.py does not
exist yet; the subprocesses are started together so the file stays fast.
"""
from __future__ import annotations

import copy
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from helpers import DATA, EXAMPLES, ROOT, run_cli, run_cli_batch

from ahcgen.description.load import load_robot
from ahcgen.errors import InputError

CLI_EXISTS = (ROOT / "ahcgen" / "cli.py").exists()

LINK = {"mass": 1.0, "com": [0.5, 0, 0], "inertia": {"xx": 0.01, "yy": 0.08, "zz": 0.08}}
DH_BASE = {
    "name": "planar3",
    "gravity": [0, -9.81, 0],
    "kinematics": {"dh": {"convention": "modified", "joints": [
        {"name": "q1", "type": "revolute"},
        {"name": "q2", "type": "revolute", "a": 1.0},
        {"name": "q3", "type": "prismatic", "a": 1.0, "offset": 0.1}]}},
    "links": [copy.deepcopy(LINK) for _ in range(3)],
    "constraint": {"dependent": ["q1"], "omega": {"q1": "0.2*sin(q2) - q3"}},
    "trajectory": {"q2d": {"q2": "0.3*sin(t)", "q3": "0.2*cos(2*t)"},
                   "lambda_d": {"q1": "5 + sin(t)"}, "duration": 1.0, "dt": 0.01},
    "gains": {"kr": 5, "Kv": 20, "Kp": 100, "Kf": 2, "Gamma": 10, "sigma": 1, "rho": 5},
}
URDF_BASE = {
    "name": "branch3",
    "kinematics": {"urdf": {"file": "branch3.urdf", "root": "base_link", "tip": "tool0"}},
    "constraint": {"dependent": ["j2"], "omega": {"j2": "0.3*j1"}},
    "trajectory": {"q2d": {"j1": "sin(t)", "j3": "0.05*t"}, "lambda_d": {"j2": "2"},
                   "duration": 1.0, "dt": 0.01},
}


def edit(path: str, value=None, base=DH_BASE, delete=False):
    """A case document: ``base`` with the dotted ``path`` set to ``value`` (or deleted)."""
    doc = copy.deepcopy(base)
    *parents, last = path.split(".")
    node = doc
    for p in parents:
        node = node[int(p)] if isinstance(node, list) else node[p]
    if isinstance(node, list):
        last = int(last)
    if delete:
        del node[last]
    else:
        node[last] = value
    return doc


def omega(expr):
    return edit("constraint.omega.q1", expr)


DH_SYNTAX = "name: planar3\nkinematics: {dh: {convention: modified, joints: [\n"  # unclosed
DUP_KEY = "name: planar3\nname: again\n"

# (id, document or raw yaml text, expected key, a word the message must contain)
CASES = [
    ("missing_name", edit("name", delete=True), "name", "missing"),
    ("bad_robot_name", edit("name", "Planar-3"), "name", "[a-z]"),
    ("missing_trajectory", edit("trajectory", delete=True), "trajectory", "missing"),
    ("unknown_top_key", edit("gravty", [0, 0, -9.81]), "gravty", "unknown"),
    ("gravity_wrong_type", edit("gravity", "down"), "gravity", "list"),
    ("gravity_wrong_length", edit("gravity", [0, 0]), "gravity", "3"),
    ("both_dh_and_urdf", edit("kinematics.urdf", {"file": "x", "root": "a", "tip": "b"}),
     "kinematics", "exactly one"),
    ("bad_convention", edit("kinematics.dh.convention", "craig"), "kinematics.dh.convention",
     "modified"),
    ("bad_joint_type", edit("kinematics.dh.joints.2.type", "spherical"),
     "kinematics.dh.joints[2].type", "revolute"),
    ("missing_joint_type", edit("kinematics.dh.joints.1.type", delete=True),
     "kinematics.dh.joints[1].type", "missing"),
    ("unknown_joint_key", edit("kinematics.dh.joints.0.alpa", 1.0),
     "kinematics.dh.joints[0].alpa", "unknown"),
    ("dh_number_wrong_type", edit("kinematics.dh.joints.1.a", [1.0]),
     "kinematics.dh.joints[1].a", "number"),
    ("theta_on_revolute", edit("kinematics.dh.joints.1.theta", 0.5),
     "kinematics.dh.joints[1].theta", "offset"),
    ("duplicate_joint_names", edit("kinematics.dh.joints.2.name", "q2"),
     "kinematics.dh.joints[2].name", "duplicate"),
    ("reserved_joint_name", edit("kinematics.dh.joints.0.name", "t"),
     "kinematics.dh.joints[0].name", "reserved"),
    ("invalid_joint_name", edit("kinematics.dh.joints.0.name", "joint-1"),
     "kinematics.dh.joints[0].name", "identifier"),
    ("links_count_mismatch", edit("links", [LINK, LINK]), "links", "3"),
    ("links_missing", edit("links", delete=True), "links", "missing"),
    ("negative_mass", edit("links.0.mass", -1.0), "links[0].mass", "> 0"),
    ("triangle_inequality", edit("links.1.inertia", {"xx": 0.01, "yy": 0.01, "zz": 0.08}),
     "links[1].inertia", "triangle"),
    ("inertia_not_pd", edit("links.2.inertia", {"xx": -0.01, "yy": 0.08, "zz": 0.08}),
     "links[2].inertia", "positive definite"),
    ("inertia_unknown_key", edit("links.0.inertia", {"xx": 1, "yy": 1, "zz": 1, "ixy": 0}),
     "links[0].inertia.ixy", "unknown"),
    ("unknown_dependent_joint", edit("constraint.dependent", ["q9"]),
     "constraint.dependent[0]", "unknown joint"),
    ("duplicate_dependent", edit("constraint.dependent", ["q1", "q1"]),
     "constraint.dependent[1]", "twice"),
    ("all_joints_dependent", edit("constraint.dependent", ["q1", "q2", "q3"]),
     "constraint.dependent", "independent"),
    ("empty_dependent", edit("constraint.dependent", []), "constraint.dependent", "empty"),
    ("omega_missing_joint", edit("constraint.omega", {}), "constraint.omega.q1", "missing"),
    ("omega_for_independent", edit("constraint.omega.q2", "0"), "constraint.omega.q2",
     "independent"),
    ("dependent_given_q2d", edit("trajectory.q2d.q1", "0"), "trajectory.q2d.q1",
     "q1 is dependent"),
    ("q2d_missing_joint", edit("trajectory.q2d", {"q2": "t"}), "trajectory.q2d.q3", "missing"),
    ("lambda_d_missing", edit("trajectory.lambda_d", {}), "trajectory.lambda_d.q1", "missing"),
    ("q2d_uses_joint", edit("trajectory.q2d.q2", "q3*t"), "trajectory.q2d.q2", "t only"),
    ("negative_duration", edit("trajectory.duration", -1.0), "trajectory.duration", "> 0"),
    ("dt_longer_than_duration", edit("trajectory.dt", 2.0), "trajectory.dt", "duration"),
    ("too_many_ticks", edit("trajectory.dt", "1e-9"), "trajectory.dt", "ticks"),
    ("negative_gain", edit("gains.kr", -1), "gains.kr", "> 0"),
    ("wrong_sized_Kv", edit("gains.Kv", [1, 2, 3]), "gains.Kv", "2 diagonal"),
    ("non_spd_Kf", edit("gains.Kf", [[-1.0]]), "gains.Kf", "positive definite"),
    ("non_symmetric_Kp", edit("gains.Kp", [[1, 2], [0, 1]]), "gains.Kp", "symmetric"),
    ("unknown_gain", edit("gains.Kd", 3), "gains.Kd", "unknown"),
    ("yaml_syntax_error", DH_SYNTAX, "line 3", "YAML"),
    ("yaml_duplicate_key", DUP_KEY, "line 2", "duplicate"),
    ("yaml_not_a_mapping", "- 1\n- 2\n", "<document>", "mapping"),
    # refused expression forms
    ("expr_import", omega("__import__('os').system('touch PWNED')"), "constraint.omega.q1",
     "not allowed"),
    ("expr_attribute", omega("q2.real"), "constraint.omega.q1", "attribute"),
    ("expr_subscript", omega("q2[0]"), "constraint.omega.q1", "subscript"),
    ("expr_lambda", omega("lambda: q2"), "constraint.omega.q1", "lambda"),
    ("expr_comprehension", omega("[x for x in q2]"), "constraint.omega.q1", "comprehension"),
    ("expr_string", omega("'q2'"), "constraint.omega.q1", "string"),
    ("expr_unknown_function", omega("foo(q2)"), "constraint.omega.q1", "foo"),
    ("expr_dependent_in_omega", omega("q1 + q2"), "constraint.omega.q1",
     "q1 is a dependent joint"),
    ("expr_tower_power", omega("9**9**9"), "constraint.omega.q1", "exponent"),
    ("expr_huge_exponent", omega("q2**100000"), "constraint.omega.q1", "too large"),
    ("expr_comparison", omega("q2 < 1"), "constraint.omega.q1", "comparison"),
    ("expr_keyword_arg", omega("sin(x=q2)"), "constraint.omega.q1", "keyword"),
    ("expr_time_in_omega", omega("sin(t)"), "constraint.omega.q1", "time"),
    ("expr_not_a_string", omega([1, 2]), "constraint.omega.q1", "expression"),
    ("expr_syntax", omega("q2 +* 1"), "constraint.omega.q1", "syntax"),
    # URDF robots (the fixture is copied beside the yaml)
    ("urdf_missing_file", edit("kinematics.urdf.file", "nope.urdf", base=URDF_BASE),
     "kinematics.urdf.file", "not found"),
    ("urdf_malformed_xml", edit("kinematics.urdf.file", "broken.urdf", base=URDF_BASE),
     "kinematics.urdf.file", "malformed"),
    # a root in the middle of the chain is allowed (docs/limits.md); one off the path to the tip is not
    ("urdf_root_not_above_tip", edit("kinematics.urdf.root", "branch_link", base=URDF_BASE),
     "kinematics.urdf.root", "root"),
    ("urdf_unknown_tip", edit("kinematics.urdf.tip", "gripper", base=URDF_BASE),
     "kinematics.urdf.tip", "gripper"),
    ("urdf_unsupported_joint", edit("kinematics.urdf", {"file": "planar.urdf", "root": "base",
                                                        "tip": "l1"}, base=URDF_BASE),
     "kinematics.urdf.file", "slide"),
    ("urdf_with_links", edit("links", [LINK], base=URDF_BASE), "links", "URDF"),
]
IDS = [c[0] for c in CASES]
assert len(set(IDS)) == len(IDS)

#: the cases also run through the CLI (a subprocess each costs ~1 s of CPU, so not all)
CLI_IDS = {
    "missing_name", "missing_trajectory", "gravity_wrong_type", "dh_number_wrong_type",
    "unknown_top_key", "unknown_dependent_joint", "duplicate_joint_names",
    "dependent_given_q2d", "links_count_mismatch", "negative_mass", "triangle_inequality",
    "negative_gain", "wrong_sized_Kv", "non_spd_Kf", "urdf_missing_file",
    "urdf_malformed_xml", "yaml_syntax_error", "expr_import", "expr_attribute",
    "expr_subscript", "expr_lambda", "expr_comprehension", "expr_string",
    "expr_unknown_function", "expr_dependent_in_omega", "expr_tower_power",
    "expr_huge_exponent", "expr_comparison", "expr_keyword_arg",
}
assert CLI_IDS <= set(IDS)
CLI_CASES = [c for c in CASES if c[0] in CLI_IDS]


PLANAR_URDF = """<robot name="p"><link name="base"/><link name="l1"><inertial><mass value="1"/>
<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="slide" type="planar"><parent link="base"/><child link="l1"/></joint></robot>"""


def write_case(directory: Path, document) -> Path:
    """The case's robot.yaml (plus the URDF fixtures) in ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    shutil.copy(DATA / "branch3.urdf", directory / "branch3.urdf")
    (directory / "broken.urdf").write_text("<robot name='x'><link name='a'></robot")
    (directory / "planar.urdf").write_text(PLANAR_URDF)
    text = document if isinstance(document, str) else yaml.safe_dump(document)
    path = directory / "robot.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("case_id, document, key, word", CASES, ids=IDS)
def test_load_robot_refuses(tmp_path, monkeypatch, case_id, document, key, word):
    monkeypatch.chdir(tmp_path)
    path = write_case(tmp_path, document)
    with pytest.raises(InputError) as info:
        load_robot(path)
    err = info.value
    assert err.file == str(path)
    assert err.key == key, str(err)
    assert word in err.problem, str(err)
    assert "\n" not in str(err)
    assert not (tmp_path / "PWNED").exists()


def test_missing_yaml_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_robot(tmp_path / "nothing.yaml")


def test_valid_bases_load(tmp_path):
    """The bases the cases break are themselves valid (so each case tests one thing)."""
    assert load_robot(write_case(tmp_path / "dh", DH_BASE)).n == 3
    assert load_robot(write_case(tmp_path / "urdf", URDF_BASE)).joint_names == ("j1", "j2", "j3")


# ---- the same cases through the CLI --------------------------------------------------------
@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """Every case's command once for the module, in one process apart from pytest
    (helpers.run_cli_batch: a hang or a crash ends the batch, not the session)."""
    root = tmp_path_factory.mktemp("cli_cases")
    dirs = {}
    for case_id, document, _, _ in CLI_CASES:
        dirs[case_id] = root / case_id
        write_case(dirs[case_id], document)
    results = run_cli_batch([(["build", "robot.yaml", "-o", "out"], d, None) for d in dirs.values()])
    return dirs, dict(zip(dirs, results))


@pytest.mark.skipif(not CLI_EXISTS, reason="ahcgen/cli.py not written yet")
@pytest.mark.parametrize("case_id, document, key, word", CLI_CASES, ids=[c[0] for c in CLI_CASES])
def test_cli_refuses(cli_results, case_id, document, key, word):
    dirs, results = cli_results
    result, directory = results[case_id], dirs[case_id]
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "robot.yaml" in lines[0] and key in lines[0] and word in lines[0], lines[0]
    assert "Traceback" not in result.stderr
    out = directory / "out"
    assert not out.exists() or not any(out.iterdir())
    assert not (directory / "PWNED").exists()


# ---- the fuzzing findings (issue 10): examples/planar3.yaml with one line changed ----------
PLANAR3 = EXAMPLES["planar3"].read_text()
OMEGA_LINE = 'omega: {q3: "acos((0.95 - 0.5*cos(q1) - 0.4*cos(q1 + q2))/0.3) - q1 - q2"}'
Q1_LINE = 'q1: "0.6 + 0.2*sin(0.5*t) + 0.05*sin(1.3*t)"'
LAM_LINE = 'lambda_d: {q3: "5 + sin(t)"}'
MASS_LINE = "- {mass: 3.0, com: [0.25, 0, 0],"
GAINS_LINE = "gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 10, sigma: 1, rho: 5}"


def nested(depth: int) -> str:
    return "[" * depth + "1" + "]" * depth


# (id, old text, new text, key in the message, a word of the message)
FUZZ = [
    ("huge_int_mass", "mass: 3.0", "mass: 1" + "0" * 400, "links[0].mass", "range"),
    ("dt_denormal", "dt: 0.001", "dt: 1.0e-320", "trajectory.dt", "ticks"),
    ("duration_huge", "duration: 10.0", "duration: 1.0e308", "trajectory.duration", "range"),
    ("duration_div_zero", "duration: 10.0", 'duration: "1.0/0.0"', "trajectory.duration", "division"),
    ("omega_div_zero", OMEGA_LINE, 'omega: {q3: "q1/0"}', "constraint.omega.q3", "finite"),
    ("omega_complex", OMEGA_LINE, 'omega: {q3: "q1 + sqrt(-1)"}', "constraint.omega.q3", "complex"),
    ("lambda_complex", LAM_LINE, 'lambda_d: {q3: "5 + acos(2.0)"}', "trajectory.lambda_d.q3", "complex"),
    ("q2d_power_of_minus_one", Q1_LINE, 'q1: "0.6 + 0.01*(-1)**t"', "trajectory.q2d.q1", "complex"),
    ("com_huge", "com: [0.25, 0, 0]", "com: [1.0e200, 0, 0]", "links[0].com[0]", "range"),
    ("inertia_huge", "yy: 0.0625, zz: 0.0625", "yy: 1.0e308, zz: 1.0e308", "links[0].inertia.yy", "range"),
    ("exp_tower_number", "mass: 3.0", 'mass: "exp(exp(exp(exp(exp(1)))))"', "links[0].mass", "overflow"),
    ("exp_nested_150", Q1_LINE, 'q1: "' + "exp(" * 150 + "t" + ")" * 150 + '"', "trajectory.q2d.q1",
     "nested"),
    ("sin_nested_120", Q1_LINE, 'q1: "' + "sin(" * 120 + "t" + ")" * 120 + '"', "trajectory.q2d.q1",
     "nested"),
    ("yaml_nested_900", GAINS_LINE, "gains: {kr: " + nested(900) + "}", "line", "nested"),
    ("duration_10M_ticks", "duration: 10.0", "duration: 9999.999", "trajectory.dt", "ticks"),
    ("Kv_overflow", GAINS_LINE, "gains: {kr: 5, Kv: [[-1.0e308, 0], [0, 1.0e308]]}", "gains.Kv[0][0]",
     "range"),
    ("gravity_huge", "gravity: [0, -9.81, 0]", "gravity: [0, -1.0e308, 0]", "gravity[1]", "range"),
    ("fullwidth_letters", Q1_LINE, 'q1: "0.6 + 0.2*ｓｉｎ(t)"', "trajectory.q2d.q1", "ASCII"),
    ("newline_in_key", GAINS_LINE, 'gains: {"k\\nr": 5}', "gains.k\\nr", "unknown"),
    ("tab_in_value", LAM_LINE, 'lambda_d: {q3: "5 +\\x01 sin(t)"}', "trajectory.lambda_d.q3", "\\x01"),
    ("trajectory_outside_omega", Q1_LINE, 'q1: "3.0 + 0.2*sin(0.5*t)"', "constraint.omega.q3",
     "not defined"),
]
FUZZ_IDS = [c[0] for c in FUZZ]
assert len(set(FUZZ_IDS)) == len(FUZZ_IDS)


def _fuzz_text(old: str, new: str) -> str:
    assert PLANAR3.count(old) == 1, old
    return PLANAR3.replace(old, new)


@pytest.fixture(scope="module")
def fuzz_results(tmp_path_factory):
    """Every finding's build once, in one process apart from pytest (a hang ends in the
    batch's time-out)."""
    root = tmp_path_factory.mktemp("fuzz_cases")
    dirs = {}
    for case_id, old, new, _, _ in FUZZ:
        dirs[case_id] = root / case_id
        dirs[case_id].mkdir()
        (dirs[case_id] / "robot.yaml").write_text(_fuzz_text(old, new), encoding="utf-8")
    results = run_cli_batch([(["build", "robot.yaml", "-o", "out"], d, None) for d in dirs.values()])
    return dirs, {k: (r, None) for k, r in zip(dirs, results)}


@pytest.mark.parametrize("case_id, old, new, key, word", FUZZ, ids=FUZZ_IDS)
def test_fuzz_finding_is_one_line_exit_2(fuzz_results, case_id, old, new, key, word):
    dirs, results = fuzz_results
    (result, _), directory = results[case_id], dirs[case_id]  # a hang ends in the batch's time-out
    assert result.returncode == 2, result.stderr[-3000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr[-3000:]
    assert lines[0].startswith("ahcgen: error: robot.yaml: "), lines[0]
    assert f": {key}: " in lines[0] or f": {key} " in lines[0] or key in lines[0], lines[0]
    assert word in lines[0], lines[0]
    assert not (directory / "out").exists()


# ---- URDF numbers (the ur6 example's URDF with one attribute changed) ------------------------
UR6 = ROOT / "examples" / "ur6"
URDF_FUZZ = [
    ("urdf_mass_not_a_number", '<mass value="4.0"/>', '<mass value="heavy"/>', "not a number"),
    ("urdf_zero_axis", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>', "axis is zero"),
    ("urdf_mass_overflow", '<mass value="4.0"/>', '<mass value="1e400"/>', "not finite"),
    ("urdf_inertia_nan", 'ixx="0.0048"', 'ixx="nan"', "not finite"),
    ("urdf_axis_four_numbers", '<axis xyz="0 0 1"/>', '<axis xyz="0 0 1 4"/>', "3 number"),
]


@pytest.mark.parametrize("case_id, old, new, word", URDF_FUZZ, ids=[c[0] for c in URDF_FUZZ])
def test_urdf_numbers_are_checked(tmp_path, case_id, old, new, word):
    text = (UR6 / "ur6.urdf").read_text()
    assert text.count(old) >= 1
    (tmp_path / "ur6.urdf").write_text(text.replace(old, new, 1))
    shutil.copy(UR6 / "ur6.yaml", tmp_path / "ur6.yaml")
    with pytest.raises(InputError, match=word) as info:
        load_robot(tmp_path / "ur6.yaml")
    assert info.value.key == "kinematics.urdf.file"


# ---- command-line options checked before the run ---------------------------------------------
PLANAR3_YAML = str(EXAMPLES["planar3"])
SIM = ["simulate", PLANAR3_YAML, "--controller", "lagrange", "--duration", "0.01"]
OPTION_CASES = [
    ("csv_missing_folder", SIM + ["--csv", "/nonexistent/dir/run.csv"], None, "--csv", "does not exist"),
    ("plot_missing_folder", SIM + ["--plot", "/nonexistent/dir/fig.png"], None, "--plot", "does not exist"),
    ("plot_unknown_format", SIM + ["--plot", "fig.xyz"], None, "--plot", "unknown figure format"),
    ("plot_is_a_folder", SIM + ["--plot", "."], None, "--plot", "directory"),
    ("missing_compiler", SIM + ["--backend", "c"], {"CC": "/nonexistent/cc"}, "$CC", "not found"),
    ("bad_cflags", SIM + ["--backend", "c"], {"AHCGEN_CFLAGS": "-fno-such-flag-anywhere"},
     "$AHCGEN_CFLAGS", "fails"),
    ("unbalanced_cflags", SIM + ["--backend", "c"], {"AHCGEN_CFLAGS": "'-O2"}, "$AHCGEN_CFLAGS", "quotation"),
    ("sigma_for_lagrange", SIM + ["--gain", "sigma=2"], None, "--gain", "not a gain of the lagrange"),
    ("rho_for_table", ["simulate", PLANAR3_YAML, "--controller", "table", "--gain", "rho=2"], None,
     "--gain", "not a gain of the table"),
    ("huge_Kv", SIM + ["--gain", "Kv=1e308"], None, "--gain", "out of range"),
    ("nan_gain", SIM + ["--gain", "kr=nan"], None, "--gain", "finite"),
    ("huge_kf", SIM + ["--kf", "1e308"], None, "--kf", "out of range"),
    ("huge_initial_error", SIM + ["--initial-error", "1e300"], None, "--initial-error", "out of range"),
    ("huge_param_scale", SIM + ["--param-scale", "1e300"], None, "--param-scale", "out of range"),
    ("output_in_proc", ["build", PLANAR3_YAML, "-o", "/proc/x"], None, "-o", "cannot write"),
    ("output_is_a_file", ["build", PLANAR3_YAML, "-o", "afile"], None, "-o", "is a file"),
]


@pytest.fixture(scope="module")
def option_results(tmp_path_factory):
    root = tmp_path_factory.mktemp("options")
    jobs = {}
    for case_id, args, env, _, _ in OPTION_CASES:
        d = root / case_id
        d.mkdir()
        (d / "afile").write_text("not a folder")
        jobs[case_id] = (args, d, env)
    results = run_cli_batch(list(jobs.values()))  # one process apart from pytest for them all
    return {k: (r, jobs[k][1]) for k, r in zip(jobs, results)}


@pytest.mark.parametrize("case_id, args, env, key, word", OPTION_CASES, ids=[c[0] for c in OPTION_CASES])
def test_bad_options_are_refused_before_the_run(option_results, case_id, args, env, key, word):
    result, directory = option_results[case_id]
    assert result.returncode == 2, result.stderr[-2000:]
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr[-2000:]
    assert lines[0].startswith("ahcgen: error: ") and f": {key}: " in lines[0] and word in lines[0], lines[0]
    assert sorted(p.name for p in directory.iterdir()) == ["afile"]  # nothing written


# ---- atomic writes -------------------------------------------------------------------------
def test_a_killed_builds_temp_folders_are_cleaned_and_a_lost_output_restored(tmp_path):
    import time

    from ahcgen.codegen.render import write_atomically

    target = tmp_path / "planar3"
    write_atomically({"a.txt": b"first"}, target)
    # a build killed while writing (dead pid), and one of the older naming, long ago
    (tmp_path / ".planar3.tmp.999999999.x1y2z3").mkdir()
    legacy = tmp_path / ".planar3.ab12cd34"
    legacy.mkdir()
    os.utime(legacy, (time.time() - 3600, time.time() - 3600))
    # a build killed between the two renames: the output is only in the .old folder
    target.rename(tmp_path / ".planar3.old.999999998")
    write_atomically({"a.txt": b"second"}, target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]
    assert (target / "a.txt").read_bytes() == b"second"


def test_a_failed_write_leaves_the_previous_output_and_no_leftovers(tmp_path, monkeypatch):
    from ahcgen.codegen import render

    target = tmp_path / "planar3"
    render.write_atomically({"a.txt": b"first"}, target)

    def broken(self, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", broken)
    with pytest.raises(OSError, match="No space"):
        render.write_atomically({"a.txt": b"second"}, target)
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["planar3"]
    assert (target / "a.txt").read_bytes() == b"first"


def test_refused_input_leaves_previous_output_untouched(tmp_path):
    out = tmp_path / "out" / "planar3"
    out.mkdir(parents=True)
    (out / "keep.txt").write_text("previous build")
    (tmp_path / "robot.yaml").write_text(_fuzz_text("dt: 0.001", "dt: 1.0e-320"))
    result = run_cli("build", "robot.yaml", "-o", "out", cwd=tmp_path, timeout=180, in_process=False)
    assert result.returncode == 2 and "ticks" in result.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["planar3"]
    assert (out / "keep.txt").read_text() == "previous build"


# ---- the generated run time: both backends validate the same way ------------------------------
@pytest.fixture(scope="module")
def planar3_pkg(built):
    return built("planar3")[1]


@pytest.mark.parametrize("backend", ["python", "c"])
def test_table_controller_refuses_a_non_integer_tick(planar3_pkg, backend):
    md = planar3_pkg.model
    ctrl = planar3_pkg.TableController(backend=backend)
    n, m = md.N_JOINTS, md.N_INDEPENDENT
    theta = np.concatenate(md.theta_from_pi(md.PI_NOMINAL))
    with pytest.raises(TypeError, match="tick must be an integer"):
        ctrl.step(1.5, np.zeros(n), np.zeros(n), np.zeros(n - m), theta)


@pytest.mark.parametrize("backend", ["python", "c"])
def test_newton_euler_refuses_a_transposed_m_hat(planar3_pkg, backend):
    md = planar3_pkg.model
    ctrl = planar3_pkg.NewtonEulerController(backend=backend)
    n, m = md.N_JOINTS, md.N_INDEPENDENT
    m_hat = md.PI_NOMINAL.reshape(n, 10)
    z, l = np.zeros(m), np.zeros(n - m)
    q = np.zeros(n)
    tau, dm = ctrl.step(q, q, l, z, z, z, l, m_hat)
    assert dm.shape == (n, 10) and np.isfinite(tau).all()
    with pytest.raises(ValueError, match=r"m_hat must have shape \(3, 10\), got \(10, 3\)"):
        ctrl.step(q, q, l, z, z, z, l, m_hat.T)


@pytest.mark.parametrize("backend", ["python", "c"])
def test_a_state_outside_omegas_domain_is_an_arithmetic_error_in_both_backends(planar3_pkg, backend):
    md = planar3_pkg.model
    ctrl = planar3_pkg.LagrangeController(backend=backend)
    n, m = md.N_JOINTS, md.N_INDEPENDENT
    theta = np.concatenate(md.theta_from_pi(md.PI_NOMINAL))
    q = np.array([5.0, 5.0, 0.0])  # acos of about 3.8 in Omega
    z, l = np.zeros(m), np.zeros(n - m)
    with pytest.raises(ArithmeticError, match="domain|non-finite"):
        ctrl.step(q, np.zeros(n), l, z, z, z, l, theta)


def test_model_functions_name_the_input_outside_the_domain(planar3_pkg):
    md = planar3_pkg.model
    with pytest.raises(ValueError, match=r"omega\(q2 = \[5\. 5\.\]\): outside the domain") as info:
        md.omega([5.0, 5.0])
    assert isinstance(info.value, ArithmeticError)  # the same type family as the C backend's status
    with pytest.raises(ValueError, match="q2 must have 2 entries"):
        md.omega([0.1, 0.2, 0.3])


@pytest.mark.parametrize("Kv", [[[-1.0e308, 0], [0, 1.0e308]], [[1.0e308, 1.0e308], [1.0e308, 1.0e308]]])
def test_overflowing_gain_matrices_are_refused_at_construction(planar3_pkg, Kv):
    with pytest.raises(ValueError, match="gain Kv must be positive definite"):
        planar3_pkg.LagrangeController(Kv=Kv)
