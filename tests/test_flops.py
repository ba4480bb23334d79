"""ahcgen flops: operation counts per control tick, the C cross-check, the sweep."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from ahcgen import flops
from ahcgen.cli import main
from ahcgen.description.load import load_robot

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = {"planar3": ROOT / "examples/planar3.yaml", "scara4": ROOT / "examples/scara4.yaml",
            "ur6": ROOT / "examples/ur6/ur6.yaml"}
KEYS = ("add", "mul", "div", "fun", "total")

# a 2R planar arm with the linear constraint q2 = 0.5 q1: E = 0.5 is a constant
TWO_LINK = """\
name: twolink
gravity: [0, -9.81, 0]
kinematics:
  dh:
    convention: modified
    joints:
      - {name: q1, type: revolute, a: 0.0, alpha: 0.0, d: 0.0, offset: 0.0}
      - {name: q2, type: revolute, a: 0.5, alpha: 0.0, d: 0.0, offset: 0.0}
links:
  - {mass: 2.0, com: [0.25, 0, 0], inertia: {xx: 0.001, yy: 0.04, zz: 0.04, xy: 0, xz: 0, yz: 0}}
  - {mass: 1.0, com: [0.2, 0, 0], inertia: {xx: 0.0005, yy: 0.013, zz: 0.013, xy: 0, xz: 0, yz: 0}}
constraint:
  dependent: [q2]
  omega: {q2: "0.5*q1"}
trajectory:
  q2d: {q1: "0.3*sin(t)"}
  lambda_d: {q2: "2 + sin(t)"}
  duration: 0.01
  dt: 0.001
gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 10, sigma: 1, rho: 5}
"""


@pytest.fixture(scope="module")
def example_counts():
    return {name: flops.count_spec(load_robot(path), c_check=True) for name, path in EXAMPLES.items()}


@pytest.fixture(scope="module")
def two_link(tmp_path_factory):
    path = tmp_path_factory.mktemp("flops") / "twolink.yaml"
    path.write_text(TWO_LINK)
    return path


def _run_json(*args) -> dict:
    res = CliRunner().invoke(main, ["flops", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


# --- JSON format (interface.md, "Operation counts") ------------------------------------

def test_json_format(two_link):
    doc = _run_json(str(two_link))
    assert doc["robot"] == "twolink" and doc["n"] == 2 and doc["m"] == 1
    assert set(doc["formulations"]) == {"lagrange", "table", "newton_euler"}
    for f in doc["formulations"].values():
        for k in KEYS:
            assert isinstance(f[k], int) and f[k] >= 0
        assert f["total"] == f["add"] + f["mul"] + f["div"] + f["fun"]
        assert sum(st["total"] for st in f["stages"].values()) == f["kernel"]["total"] + f["gamma"]["total"]
    assert "loads" in doc["formulations"]["table"]
    assert "loads" not in doc["formulations"]["lagrange"]


def test_readable_table(two_link):
    res = CliRunner().invoke(main, ["flops", str(two_link)])
    assert res.exit_code == 0, res.output
    for word in ("lagrange", "table", "newton_euler", "stage split", "loads"):
        assert word in res.output


@pytest.mark.parametrize("args, text", [
    (["does/not/exist.yaml"], "exist.yaml"),
    ([], "give ROBOT.yaml or --sweep N"),
    (["--sweep", "1"], "at least 2"),
    (["--plot", "x.png"], "--plot needs --sweep"),
])
def test_bad_input_exits_2_with_one_line(args, text):
    res = CliRunner().invoke(main, ["flops", *args])
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error:") and text in lines[0]


def test_bad_yaml_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TWO_LINK.replace('"0.5*q1"', '"0.5*q1 + foo"'))
    res = CliRunner().invoke(main, ["flops", str(bad)])
    assert res.exit_code == 2
    assert len(res.output.strip().splitlines()) == 1 and "constraint.omega" in res.output


# --- hand count -------------------------------------------------------------------------

def test_table_controller_matches_hand_count(two_link):
    """n = 2, m = 1 (q1 independent, q2 = 0.5 q1 dependent), p1 + p2 = p base parameters
    (a dimension, taken from the model; each is a column of one table row).  The on-line
    work of one tick of (3.11)-(3.13):

      (3.4)  q2~ = q1 - q1d                            1 add
             dq2r = dq2d - kr q2~                      1 mul, 1 add
             s = dq2 - dq2r                            1 add     (ddq2r is not needed: W from the table)
      (3.5)  K = Kf (lam - lam_d) - lam                1 mul, 2 add
             E(q2) = 0.5 is a constant                 free
      (3.11) tau1 = W1 theta1 + K                      p1 mul, (p1 - 1) + 1 add
      (3.12) tau2 = W2 theta2                          p2 mul, p2 - 1 add
                    - E' K                             1 mul, 1 add
                    - Kv s                             1 mul, 1 add
                    - Kp q2~                           1 mul, 1 add
                    - sigma (q2~ q2~) s                3 mul (square, sigma, s), 1 add
      (3.13) y = -[W1' (E s); W2' s]                   1 mul (E s) + p1 + p2 mul, p1 + p2 negations (add)
             d theta_hat/dt = Gamma^-1 y, diagonal     p1 + p2 mul

      add = 1 + 1 + 1 + 2 + p1 + (p2 - 1) + 3 + 1 + p = 8 + 2p
      mul = 1 + 1 + p1 + p2 + 1 + 1 + 1 + 3 + 1 + p + p = 9 + 3p
      loads = the row entries read: q2d, dq2d, lam_d (ddq2d is not used) and W1, W2 = 3 + p
    """
    spec = load_robot(two_link)
    counts = flops.count_spec(spec)
    p = counts.p
    assert p >= 2
    t = counts.formulations["table"]
    assert (t["add"], t["mul"], t["div"], t["fun"]) == (8 + 2 * p, 9 + 3 * p, 0, 0)
    assert t["total"] == 17 + 5 * p
    assert t["loads"] == 3 + p
    # Gamma^-1 y: p mul for a diagonal Gamma (lagrange, table); 10 n for the n Gamma_i
    assert counts.formulations["lagrange"]["gamma"]["total"] == p
    assert counts.formulations["newton_euler"]["gamma"]["total"] == 10 * 2
    assert flops.gamma_counts((p,), diagonal=False) == {"add": p * (p - 1), "mul": p * p, "div": 0,
                                                        "fun": 0, "total": 2 * p * p - p}


# --- determinism ------------------------------------------------------------------------

def test_deterministic_in_process(two_link):
    a, b = flops.count_spec(load_robot(two_link)), flops.count_spec(load_robot(two_link))
    assert a.formulations == b.formulations


def test_deterministic_across_processes():
    env = dict(os.environ, PYTHONHASHSEED="random")
    outs = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-m", "ahcgen.cli", "flops", str(EXAMPLES["planar3"]), "--json"],
                             capture_output=True, text=True, env=env, cwd=ROOT, check=True)
        outs.append(json.loads(res.stdout))
    assert outs[0] == outs[1]


# --- the shipped examples: stages and the C cross-check ----------------------------------

@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_stages_sum_to_total(example_counts, name):
    for f, e in example_counts[name].formulations.items():
        assert sum(st["total"] for st in e["stages"].values()) == e["total"], f
        assert all(st["total"] >= -5 for st in e["stages"].values()), (f, e["stages"])


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_c_text_agrees_with_graph(example_counts, name):
    """The tokenizer over the rendered C (kernel assignments + the Gamma loop, diagonal
    branch) gives exactly the graph's counts plus p (or 10 n) mul."""
    for f, e in example_counts[name].formulations.items():
        assert e["c"] == {k: e[k] for k in KEYS}, f


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_checked_in_c_agrees_with_manifest(name):
    """The same on the checked-in generated/<name>/c/ files and manifest.json."""
    gen = ROOT / "generated" / name
    manifest = json.loads((gen / "manifest.json").read_text())
    spec = load_robot(EXAMPLES[name])
    n, p = spec.n, manifest["dimensions"]["p1"] + manifest["dimensions"]["p2"]
    for f in flops.FORMULATIONS:
        prefix = f"{name}_table_controller" if f == "table" else f"{name}_{f}"
        text = (gen / "c" / f"{prefix}.c").read_text()
        assert flops.c_kernel_counts(text, prefix) == manifest["operations"][f"controller_{f}"]
        blocks = (p,) if f != "newton_euler" else (10,) * n
        assert flops.c_gamma_counts(text, prefix) == flops.gamma_counts(blocks)
        # the full-Gamma branch executes b^2 additions (acc starts at 0.0), b(b-1) needed
        full = flops.c_gamma_counts(text, prefix, diagonal=False)
        assert full["mul"] == flops.gamma_counts(blocks, diagonal=False)["mul"]
        assert full["add"] - flops.gamma_counts(blocks, diagonal=False)["add"] == sum(blocks)


def test_classify_c_expressions():
    cases = {"q[3]": None, "-1.0": None, "3.25e-05": None, "-w3": "add", "w1 + w2": "add",
             "w1 - w2": "add", "w1 * w2": "mul", "w4*w4": "mul", "2.0*w4": "mul", "w1 / w2": "div",
             "1.0/w7": "div", "sin(w2)": "fun", "atan2(w1, w2)": "fun", "pow(w1, w2)": "fun"}
    for rhs, kind in cases.items():
        assert flops.classify_c_expression(rhs) == kind, rhs
    with pytest.raises(ValueError):
        flops.classify_c_expression("w1 + w2 * w3")


# --- the sweep ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_sweep():
    return flops.sweep(6)


def test_sweep_monotone_in_n(small_sweep):
    for family in flops.FAMILIES:
        rows = sorted((r for r in small_sweep if r.robot.rstrip("0123456789") == family), key=lambda r: r.n)
        assert [r.n for r in rows] == [2, 3, 4, 5, 6]
        for f in flops.FORMULATIONS:
            totals = [r.formulations[f]["total"] for r in rows]
            assert all(a < b for a, b in zip(totals, totals[1:])), (family, f, totals)


def test_sweep_fit_and_plot(small_sweep, tmp_path):
    fits = flops.fit(small_sweep)
    for family in flops.FAMILIES:
        for f in flops.FORMULATIONS:
            assert 0.5 < fits[family][f]["exponent"] < 5
    png = tmp_path / "sweep.png"
    flops.plot(small_sweep, png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = flops.format_sweep(small_sweep, fits)
    assert "growth exponent" in text and "crossover" in text


def test_family_yaml_loads():
    for family in flops.FAMILIES:
        spec = flops.chain_spec(family, 4)
        assert spec.n == 4 and spec.m == 3 and spec.constraint.dependent == (1,)
