"""ahcgen flops: operation counts per control tick, the C cross-check, the sweep."""
from __future__ import annotations

import math

import dataclasses
import json
import re

import pytest

from helpers import EXAMPLES, ROOT, run_cli

from ahcgen import flops
from ahcgen.description.load import load_robot
from ahcgen.flops.opcounts import plus

#: the examples whose counts are checked (and written in docs/flops.md)
COUNTED = {name: EXAMPLES[name] for name in ("planar3", "scara4", "ur6")}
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
    return {name: flops.count_spec(load_robot(path), c_check=True) for name, path in COUNTED.items()}


@pytest.fixture(scope="module")
def two_link(tmp_path_factory):
    path = tmp_path_factory.mktemp("flops") / "twolink.yaml"
    path.write_text(TWO_LINK)
    return path


def _run_json(*args) -> dict:
    res = run_cli("flops", *args, "--json")
    assert res.returncode == 0, res.output
    return json.loads(res.output)


# --- JSON format (docs/flops.md, "Operation counts per control tick (`ahcgen flops`)") ---

def test_json_format(two_link):
    doc = _run_json(str(two_link))
    assert doc["robot"] == "twolink" and doc["n"] == 2 and doc["m"] == 1
    assert set(doc["formulations"]) == {"lagrange", "table", "newton_euler", "computed_torque"}
    for f in doc["formulations"].values():
        for k in KEYS:
            assert isinstance(f[k], int) and f[k] >= 0
        assert f["total"] == f["add"] + f["mul"] + f["div"] + f["fun"]
        assert sum(st["total"] for st in f["stages"].values()) == f["kernel"]["total"] + f["gamma"]["total"]
    assert "loads" in doc["formulations"]["table"]
    assert "loads" not in doc["formulations"]["lagrange"]


def test_readable_table(two_link):
    """The table printed for the 2R arm (p = 8; table: 18 + 4p, see the hand count)."""
    res = run_cli("flops", two_link)
    assert res.returncode == 0, res.output
    lines = [line.rstrip() for line in res.output.splitlines()]
    assert lines[0] == "twolink: n = 2, m = 1, p = 8 base parameters; operations per control tick"
    assert lines[2:7] == [
        "  formulation           add     mul   div   fun    total   loads",
        "  lagrange               37      64     0     4      105   -",
        "  table                  17      33     0     0       50   11",
        "  newton_euler           50      82     0     4      136   -",
        "  computed_torque        35      47     0     4       86   -",
    ]
    assert lines[8:13] == [
        "  stage split (totals; cumulative-prefix differences, Gamma^-1 y in adaptation):",
        "  lagrange         kinematics 7  regressor 69  adaptation 19  feedback 2  force 8",
        "  table            kinematics 4  regressor 14  adaptation 18  feedback 5  force 9",
        "  newton_euler     kinematics 10  recursion 67  adaptation 53  force 6",
        "  computed_torque  kinematics 7  regressor 69  feedback 2  force 8",
    ]
    # the non-adaptive baseline costs the Lagrange law minus its adaptation stage
    total = {ln.split()[0]: int(ln.split()[5]) for ln in lines[3:7]}
    adaptation = int(lines[9].split("adaptation ")[1].split()[0])
    assert total["computed_torque"] == total["lagrange"] - adaptation


@pytest.mark.parametrize("args, text", [
    (["does/not/exist.yaml"], "exist.yaml"),
    ([], "give ROBOT.yaml or --sweep N"),
    (["--sweep", "1"], "at least 2"),
    (["--plot", "x.png"], "--plot needs --sweep"),
])
def test_bad_input_exits_2_with_one_line(args, text):
    res = run_cli("flops", *args)
    assert res.returncode == 2
    lines = res.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahcgen: error:") and text in lines[0]


def test_bad_yaml_exits_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(TWO_LINK.replace('"0.5*q1"', '"0.5*q1 + foo"'))
    res = run_cli("flops", bad)
    assert res.returncode == 2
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
      (3.13) y = [W1' (E ns); W2' ns], ns = dq2r - dq2 = -s   1 add, 1 mul (E ns) + p1 + p2 mul
             d theta_hat/dt = Gamma^-1 y, diagonal     p1 + p2 mul

      add = 1 + 1 + 1 + 2 + p1 + (p2 - 1) + 3 + 1 + 1 = 9 + p
      mul = 1 + 1 + p1 + p2 + 1 + 1 + 1 + 3 + 1 + p + p = 9 + 3p
      loads = the row entries read: q2d, dq2d, lam_d (ddq2d is not used) and W1, W2 = 3 + p
    """
    spec = load_robot(two_link)
    counts = flops.count_spec(spec)
    p = counts.p
    assert p >= 2
    t = counts.formulations["table"]
    assert (t["add"], t["mul"], t["div"], t["fun"]) == (9 + p, 9 + 3 * p, 0, 0)
    assert t["total"] == 18 + 4 * p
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
    outs = []
    for _ in range(2):
        res = run_cli("flops", COUNTED["planar3"], "--json", env={"PYTHONHASHSEED": "random"}, cwd=ROOT,
                      in_process=False)
        assert res.returncode == 0, res.stderr
        outs.append(json.loads(res.stdout))
    assert outs[0] == outs[1]


# --- the shipped examples: stages and the C cross-check ----------------------------------

#: docs/flops.md, "The shipped examples": (add, mul, div, fun, total, loads) and the stage
#: totals per formulation
DOCS_EXAMPLES = {
    "planar3": {"lagrange": ((110, 164, 3, 10, 287, None), (34, 195, 42, 4, 12)),
                "table": ((49, 71, 1, 5, 126, 23), (28, 33, 41, 10, 14)),
                "newton_euler": ((117, 177, 3, 10, 307, None), (70, 138, 91, 8))},
    "scara4": {"lagrange": ((106, 136, 0, 8, 250, None), (28, 163, 41, 6, 12)),
               "table": ((54, 65, 0, 2, 121, 24), (19, 30, 42, 15, 15)),
               "newton_euler": ((136, 195, 0, 8, 339, None), (53, 163, 124, -1))},
    "ur6": {"lagrange": ((868, 1096, 0, 10, 1974, None), (38, 1621, 291, 10, 14)),
            "table": ((270, 362, 0, 1, 633, 152), (23, 276, 288, 25, 21)),
            "newton_euler": ((731, 935, 0, 10, 1676, None), (45, 976, 649, 6))},
}
#: docs/flops.md: the split is exact except for the three scara4 formulations and ur6 lagrange
DOCS_INEXACT = {("scara4", "lagrange"), ("scara4", "table"), ("scara4", "newton_euler"), ("ur6", "lagrange")}


@pytest.mark.parametrize("name", sorted(COUNTED))
def test_example_counts_as_documented(example_counts, name):
    c = example_counts[name]
    assert c.p == {"planar3": 12, "scara4": 8, "ur6": 50}[name]
    for f, (ops, stages) in DOCS_EXAMPLES[name].items():
        e = c.formulations[f]
        assert (e["add"], e["mul"], e["div"], e["fun"], e["total"], e.get("loads")) == ops, f
        assert tuple(st["total"] for st in e["stages"].values()) == stages, f
        assert e["stages_exact"] == ((name, f) not in DOCS_INEXACT), f


def test_ur6_newton_euler_stages_as_documented(example_counts):
    """docs/flops.md, the ur6 Newton-Euler table: (mul, add, total) per stage."""
    st = example_counts["ur6"].formulations["newton_euler"]["stages"]
    assert {k: (v["mul"], v["add"], v["total"]) for k, v in st.items()} == {
        "kinematics": (19, 24, 45), "recursion": (535, 433, 976), "adaptation": (379, 270, 649), "force": (2, 4, 6)}


@pytest.mark.parametrize("name", sorted(COUNTED))
def test_stages_sum_to_total(example_counts, name):
    for f, e in example_counts[name].formulations.items():
        assert sum(st["total"] for st in e["stages"].values()) == e["total"], f
        assert all(st["total"] >= -5 for st in e["stages"].values()), (f, e["stages"])


@pytest.mark.parametrize("name", sorted(COUNTED))
def test_c_text_agrees_with_graph(example_counts, name):
    """The tokenizer over the rendered C (kernel assignments + the Gamma loop, diagonal
    branch) gives exactly the graph's counts plus p (or 10 n) mul."""
    for f, e in example_counts[name].formulations.items():
        assert e["c"] == {k: e[k] for k in KEYS}, f


@pytest.mark.parametrize("name", sorted(COUNTED))
def test_checked_in_c_agrees_with_manifest(name):
    """The same on the checked-in generated/<name>/c/ files and manifest.json."""
    gen = ROOT / "generated" / name
    manifest = json.loads((gen / "manifest.json").read_text())
    spec = load_robot(COUNTED[name])
    n, p = spec.n, manifest["dimensions"]["p1"] + manifest["dimensions"]["p2"]
    for f in flops.FORMULATIONS:
        prefix = f"{name}_table_controller" if f == "table" else f"{name}_{f}"
        text = (gen / "c" / f"{prefix}.c").read_text()
        if "/* product " in text:  # the product-free kernel and the loops (docs/flops.md): the
            # step's arithmetic as the header's "operations per call" states it
            step = plus(flops.c_kernel_counts(text, prefix), flops.c_product_counts(text, prefix))
            header = (gen / "c" / f"{prefix}.h").read_text()
            stated = re.search(r"operations per call: (\d+) add, (\d+) mul, (\d+) div, (\d+) fun", header)
            assert tuple(step[k] for k in KEYS[:4]) == tuple(int(v) for v in stated.groups()), f
        else:
            assert flops.c_kernel_counts(text, prefix) == manifest["operations"][f"controller_{f}"]
        if f not in flops.SWEEP_FORMULATIONS:  # not adaptive: no Gamma^-1 y loop
            assert "Gamma_diagonal)" not in text.split(f"int {prefix}_step(")[1]
            continue
        blocks = (p,) if f != "newton_euler" else (10,) * n
        assert flops.c_gamma_counts(text, prefix) == flops.gamma_counts(blocks)
        # the full-Gamma branch executes b^2 additions (acc starts at 0.0), b(b-1) needed
        full = flops.c_gamma_counts(text, prefix, diagonal=False)
        assert full["mul"] == flops.gamma_counts(blocks, diagonal=False)["mul"]
        assert full["add"] - flops.gamma_counts(blocks, diagonal=False)["add"] == sum(blocks)


def test_classify_c_expressions():
    cases = {"q[3]": None, "-1.0": None, "3.25e-05": None, "-w3": "add", "w1 + w2": "add",
             "w1 - w2": "add", "w1 * w2": "mul", "w4*w4": "mul", "2.0*w4": "mul", "w1 / w2": "div",
             "1.0/w7": "div", "sin(w2)": "fun", "atan2(w1, w2)": "fun", "pow(w1, w2)": "fun",
             "UR6_LAGRANGE_MULADD(w1, w2, w3)": "muladd", "UR6_LAGRANGE_MULADD(-w1, w2, w3)": "muladd",
             "UR6_LAGRANGE_MULADD(w1, w2, -w3)": "muladd"}
    for rhs, kind in cases.items():
        assert flops.classify_c_expression(rhs) == kind, rhs
    with pytest.raises(ValueError, match=r"unrecognised C expression: 'w1 \+ w2 \* w3'"):
        flops.classify_c_expression("w1 + w2 * w3")


# --- the sweep ----------------------------------------------------------------------------

@pytest.fixture(scope="module")
def small_sweep():
    return flops.sweep(6)


#: docs/flops.md, "Totals per tick", n = 2..6: (lagrange, table, newton_euler)
DOCS_SWEEP = {
    "spatial": {2: (274, 77, 339), 3: (675, 173, 700), 4: (1168, 297, 1060), 5: (1756, 449, 1421),
                6: (2439, 629, 1781)},
    "planar": {2: (120, 57, 146), 3: (241, 105, 262), 4: (388, 165, 378), 5: (561, 237, 494),
               6: (760, 321, 610)},
}


def _family(rows, family):
    return flops.by_family(rows)[family]


def test_sweep_totals_as_documented(small_sweep):
    assert [(r.family, r.n) for r in small_sweep] == [(f, n) for f in flops.FAMILIES for n in range(2, 7)]
    for family, table in DOCS_SWEEP.items():
        got = {r.n: tuple(r.formulations[f]["total"] for f in flops.SWEEP_FORMULATIONS) for r in _family(small_sweep, family)}
        assert got == table, family


def test_newton_euler_is_linear_in_n(small_sweep):
    """docs/flops.md: 116 operations per joint (planar, exact) and 360 or 361 alternately
    (spatial: which negations fold into a subtraction depends on the alternating twists)."""
    for family, steps in {"spatial": {360, 361}, "planar": {116}}.items():
        totals = [r.formulations["newton_euler"]["total"] for r in _family(small_sweep, family)]
        assert {b - a for a, b in zip(totals, totals[1:])} == steps, family


def test_sweep_fit(small_sweep):
    """The fits over the upper half (n = 4..6) of the small sweep, as computed; only
    Newton-Euler is fitted by a polynomial of degree <= 4 - 2 = 1 there (the quadratic
    formulations need more points), and the crossover is at n = 4 in both families."""
    fits = flops.fit(small_sweep)
    assert fits["spatial"]["newton_euler"]["polynomial"] == {"degree": 1, "coefficients": [360.5, -381.833]}
    assert fits["planar"]["newton_euler"]["polynomial"] == {"degree": 1, "coefficients": [116.0, -86.0]}
    expected = {"spatial": {"lagrange": 1.816, "table": 1.851, "newton_euler": 1.281},
                "planar": {"lagrange": 1.658, "table": 1.641, "newton_euler": 1.181}}
    for family, exps in expected.items():
        fi = fits[family]
        assert {f: fi[f]["exponent"] for f in flops.SWEEP_FORMULATIONS} == exps, family
        assert fi["lagrange"]["polynomial"] is None and fi["table"]["polynomial"] is None
        crossover = {"spatial": 4, "planar": 4}[family]
        assert (fi["crossover_n"], fi["crossover_stays"], fi["n"]) == (crossover, True, [2, 3, 4, 5, 6])


def test_short_sweeps_fit_without_warnings(small_sweep):
    """The upper half holds two points whenever there are two (n = 2, 3: the slope through
    both, no RankWarning from a one-point fit); one chain length has no exponent, and the
    report says n/a."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        two = flops.fit([r for r in small_sweep if r.n <= 3])
        one = flops.fit([r for r in small_sweep if r.n == 2])
    for family in flops.FAMILIES:
        rows = {r.n: r.formulations["newton_euler"]["total"] for r in _family(small_sweep, family)}
        assert two[family]["n_upper"] == 2
        assert two[family]["newton_euler"]["exponent"] == round(math.log(rows[3] / rows[2]) / math.log(1.5), 3)
        assert one[family]["newton_euler"] == {"exponent": None, "polynomial": None}
    text = flops.format_sweep([r for r in small_sweep if r.n == 2], one)
    assert "growth exponent (log-log slope, n >= 2): lagrange n/a, table n/a, newton_euler n/a" in text


def test_format_sweep(small_sweep):
    lines = flops.format_sweep(small_sweep, flops.fit(small_sweep)).splitlines()
    assert lines[1].split() == ["n"] + list(flops.SWEEP_FORMULATIONS) * 2
    assert lines[2].split() == ["2", "274", "77", "339", "120", "57", "146"]
    assert lines[6].split() == ["6", "2439", "629", "1781", "760", "321", "610"]
    assert lines[8:] == [
        "spatial: growth exponent (log-log slope, n >= 4): lagrange 1.82, table 1.85, newton_euler 1.28",
        "  newton_euler: degree-1 polynomial fits the upper half to 0.5 %: +360.5 n^1 -381.833",
        "  crossover: newton_euler < lagrange from n = 4",
        "planar: growth exponent (log-log slope, n >= 4): lagrange 1.66, table 1.64, newton_euler 1.18",
        "  newton_euler: degree-1 polynomial fits the upper half to 0.5 %: +116 n^1 -86",
        "  crossover: newton_euler < lagrange from n = 4",
    ]


def test_sweep_plot(small_sweep, tmp_path):
    """A 7.5 x 5.5 in figure at 120 dpi with drawn content."""
    import matplotlib.image

    png = tmp_path / "sweep.png"
    flops.plot(small_sweep, png)
    img = matplotlib.image.imread(png)
    assert img.shape[:2] == (660, 900), img.shape
    rgb = img[..., :3]
    assert rgb.std() > 0.05
    assert (rgb.min(axis=2) < 0.9).mean() > 0.02  # axes, curves, labels


def test_sweep_json_carries_the_family():
    res = run_cli("flops", "--sweep", "3", "--json")
    assert res.returncode == 0, res.output
    doc = json.loads(res.stdout)  # the progress lines go to stderr
    assert [(r["family"], r["robot"]) for r in doc["sweep"]] == [(f, f"{f}{n}") for f in flops.FAMILIES
                                                                for n in (2, 3)]
    # n = 2..3: both crossovers (n = 4, test_sweep_fit) are past the sweep
    assert (doc["fit"]["spatial"]["crossover_n"], doc["fit"]["planar"]["crossover_n"]) == (None, None)


@pytest.mark.parametrize("family", flops.FAMILIES)
def test_chain_spec_is_its_yaml(family, tmp_path):
    """chain_spec builds the RobotSpec directly; it is the robot that chain_yaml writes."""
    for n in (2, 5):
        spec = flops.chain_spec(family, n)
        assert spec.n == n and spec.m == n - 1 and spec.constraint.dependent == (1,)
        path = tmp_path / f"{family}{n}.yaml"
        path.write_text(flops.chain_yaml(family, n))
        assert load_robot(path) == dataclasses.replace(spec, source=str(path))


def test_chain_refuses_bad_input():
    with pytest.raises(ValueError, match="at least 2 joints"):
        flops.chain_spec("planar", 1)
    with pytest.raises(ValueError, match="unknown family 'conical'"):
        flops.chain_yaml("conical", 3)
