"""Operation counts per control tick (``ahcgen flops``), the stage split, the cross-check
against the emitted C, and the scaling study over families of n-joint chains.

What is counted (docs/flops.md): every assignment of the CSE'd straight-line kernel that
runs each tick, after casadi's simplification: ``+ -`` and unary minus are ``add``,
``* `` and the squares ``x*x`` and doublings ``2*x`` are ``mul``, ``/`` and ``1/x`` are
``div``, sin cos sqrt pow ... are ``fun``.  Constants and reads of inputs are free; a read
from the off-line table is a ``load`` (reported apart, not in ``total``).  The
Gamma^-1 y product after the kernel is added per its structure (diagonal Gamma: one
``mul`` per estimate).
"""
from __future__ import annotations

import re
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

FORMULATIONS = ("lagrange", "table", "newton_euler")
KEYS = ("add", "mul", "div", "fun")
TABLE_ROW = ("q2d", "dq2d", "ddq2d", "lam_d", "W1", "W2")


# ---------------------------------------------------------------------------------------
# counting

def _zero() -> dict[str, int]:
    return {k: 0 for k in KEYS}


def _total(c: dict[str, int]) -> dict[str, int]:
    out = {k: int(c.get(k, 0)) for k in KEYS}
    out["total"] = sum(out.values())
    return out


def _plus(a: dict, b: dict) -> dict[str, int]:
    return _total({k: a.get(k, 0) + b.get(k, 0) for k in KEYS})


def _minus(a: dict, b: dict) -> dict[str, int]:
    return _total({k: a.get(k, 0) - b.get(k, 0) for k in KEYS})


def gamma_counts(blocks: tuple[int, ...], diagonal: bool = True) -> dict[str, int]:
    """Gamma^-1 y for a block-diagonal Gamma: a diagonal block of size b costs b mul; a
    full block b^2 mul and b(b-1) add (the minimum; the C loop starts from acc = 0.0 and
    so executes b^2 additions)."""
    if diagonal:
        return _total({"mul": sum(blocks)})
    return _total({"mul": sum(b * b for b in blocks), "add": sum(b * (b - 1) for b in blocks)})


def table_loads(kernel) -> int:
    """Distinct elements of the table row that the table kernel reads per tick."""
    row = {i for i, p in enumerate(kernel.inputs) if p.name in TABLE_ROW}
    return sum(1 for ins in kernel.body if ins.op == "input" and ins.input[0] in row)


# ---------------------------------------------------------------------------------------
# stage split by cumulative prefixes (CSE makes costs non-additive otherwise)

def _packed_counts(inputs, exprs) -> dict[str, int]:
    """Cost of computing all of ``exprs`` together: one output, so one CSE over all."""
    import casadi as ca

    from .kernel import make_kernel

    packed = ca.vertcat(*[ca.vec(ca.densify(e)) for e in exprs])
    return _total(make_kernel("prefix", "", inputs, [("o", packed)]).op_counts())


def stage_split(controller, kernel: dict[str, int]) -> tuple[dict[str, dict[str, int]], bool]:
    """Cost of each stage as the difference of cumulative prefixes: the work of computing
    the outputs of stages 1..k together minus that of stages 1..k-1.  The last stage ends
    with the controller's (tau, y), whose joint cost is the kernel's (one CSE over all
    outputs), so the stages always sum to ``kernel``.  The stages come from the controller
    itself (Controller.stages), never rebuilt here.  Also returns whether every
    intermediate is a node of (tau, y) (the last prefix costs exactly what (tau, y) alone
    cost): then the split is exact."""
    inputs, stages = list(controller.inputs), [(name, list(exprs)) for name, exprs in controller.stages]
    outs, prev, split = [], _total(_zero()), {}
    for stage, exprs in stages[:-1]:
        outs += exprs
        cum = _packed_counts(inputs, outs)
        split[stage] = _minus(cum, prev)
        prev = cum
    stage, final = stages[-1]
    last = _packed_counts(inputs, outs + final)
    joint = _packed_counts(inputs, final)
    split[stage] = _minus(joint, prev)
    if joint != kernel:
        raise AssertionError(f"{controller.name}: (tau, y) under one CSE cost {joint}, the kernel {kernel}")
    return split, last == joint


# ---------------------------------------------------------------------------------------
# counts of one robot

@dataclass
class Counts:
    robot: str
    n: int
    m: int
    p: int  # p1 + p2
    formulations: dict[str, dict] = field(default_factory=dict)
    seconds: float = 0.0

    def as_json(self) -> dict:
        return {"robot": self.robot, "n": self.n, "m": self.m, "p": self.p,
                "formulations": self.formulations, "notes": NOTES}


NOTES = {
    "counted": "add includes subtraction and negation; mul includes x*x and 2*x; div includes "
               "1/x; fun counts sin, cos, sqrt, pow, ...; constants and input reads are free",
    "lagrange": "controller_lagrange kernel + Gamma^-1 y with diagonal Gamma (p mul); a full "
                "Gamma costs p^2 mul + p(p-1) add instead",
    "table": "on-line work only: controller_table kernel + p mul; 'loads' = table elements "
             "read per tick, not in total",
    "newton_euler": "controller_newton_euler kernel + 10n mul for diagonal Gamma_i; full "
                    "Gamma_i: 100n mul + 90n add",
}


def count_model(cm, reg, controllers: dict, stages: bool = True) -> Counts:
    spec = cm.spec
    p = reg.w1.shape[1] + reg.w2.shape[1]
    out = Counts(spec.name, spec.n, spec.m, p)
    for name in FORMULATIONS:
        c = controllers[name]
        kern = _total(c.kernel.op_counts())
        gam = gamma_counts(c.gamma_blocks)
        entry = dict(_plus(kern, gam))
        entry["kernel"] = kern
        entry["gamma"] = gam
        entry["gamma_full"] = gamma_counts(c.gamma_blocks, diagonal=False)
        if name == "table":
            entry["loads"] = table_loads(c.kernel)
        if stages:
            split, exact = stage_split(c, kern)
            entry["stages_exact"] = exact
            total = _total(_zero())
            for v in split.values():
                total = _plus(total, v)
            if total != kern:
                raise AssertionError(f"{spec.name}: {name}: stages sum to {total}, kernel has {kern}")
            split["adaptation"] = _plus(split["adaptation"], gam)  # Gamma^-1 y belongs to it
            entry["stages"] = split
        out.formulations[name] = entry
    return out


def count_spec(spec, stages: bool = True, c_check: bool = False) -> Counts:
    """derive -> base regressors -> the three controller kernels -> counts (no tables)."""
    from .controllers.lagrange import lagrange_controller
    from .controllers.model import base_regressors
    from .controllers.newton_euler import newton_euler_controller
    from .controllers.table import table_controller
    from .symbolic.reduced import derive

    t0 = time.perf_counter()
    cm = derive(spec)
    reg = base_regressors(cm)
    controllers = {"lagrange": lagrange_controller(cm, reg), "table": table_controller(cm, reg),
                   "newton_euler": newton_euler_controller(cm)}
    out = count_model(cm, reg, controllers, stages=stages)
    if c_check:
        from .build import controller_files

        check = c_cross_check(controller_files(spec, reg, controllers), spec, controllers)
        for name, v in check.items():
            out.formulations[name]["c"] = v["c_total"]
    out.seconds = time.perf_counter() - t0
    return out


# ---------------------------------------------------------------------------------------
# the cross-check: count operators in the rendered C text, independently of the graph

_ASSIGN = re.compile(r"^\s*w\d+\s*=\s*(.*);\s*$")
_W = r"w\d+"
_NUM = r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"


def classify_c_expression(rhs: str) -> str | None:
    """The counter class of the right-hand side of one ``wN = ...;`` line, or None if it is
    free (an input read ``q[3]`` or a constant)."""
    rhs = rhs.strip()
    if re.fullmatch(r"[A-Za-z_]\w*\[\d+\]", rhs) or re.fullmatch(_NUM, rhs):
        return None
    if re.fullmatch(rf"-{_W}", rhs):
        return "add"  # negation
    if re.fullmatch(rf"2\.0\*{_W}", rhs):
        return "mul"  # doubling
    if re.fullmatch(rf"1\.0/{_W}", rhs):
        return "div"  # reciprocal
    mo = re.fullmatch(rf"({_W})\*({_W})", rhs)
    if mo:
        return "mul"  # square (a*a) or any product printed without spaces
    mo = re.fullmatch(rf"{_W} ([-+*/]) {_W}", rhs)
    if mo:
        return {"+": "add", "-": "add", "*": "mul", "/": "div"}[mo.group(1)]
    if re.fullmatch(rf"[a-z][a-z0-9]*\({_W}(, {_W})?\)", rhs):
        return "fun"
    raise ValueError(f"unrecognised C expression: {rhs!r}")


def _function_body(text: str, signature: str) -> str:
    start = text.index(signature)
    brace = text.index("{", start)
    depth, i = 0, brace
    while True:
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                return text[brace + 1:i]
        i += 1


def c_kernel_counts(text: str, prefix: str) -> dict[str, int]:
    """Operators of ``static void <prefix>_kernel(...)`` in a rendered c/<prefix>.c."""
    body = _function_body(text, f"static void {prefix}_kernel(")
    c = _zero()
    for line in body.splitlines():
        mo = _ASSIGN.match(line)
        if mo:
            kind = classify_c_expression(mo.group(1))
            if kind:
                c[kind] += 1
        elif "=" in line and not line.strip().startswith(("double ", "(void)", "tau[", "y[")):
            raise ValueError(f"unrecognised C line in {prefix}_kernel: {line.strip()!r}")
    return _total(c)


def c_gamma_counts(text: str, prefix: str, diagonal: bool = True) -> dict[str, int]:
    """Arithmetic of the Gamma^-1 y loop of ``<prefix>_step``, from the loop structure:
    ``for (b < NB) for (i < B) d[i] = g[..] * yb[i]`` (diagonal) or
    ``acc += g[..] * yb[j]`` over ``j < B`` (full)."""
    body = _function_body(text, f"int {prefix}_step(")
    nb = int(re.search(r"for \(b = 0; b < (\d+); \+\+b\)", body).group(1))
    bs = int(re.search(r"for \(i = 0; i < (\d+); \+\+i\) \{", body).group(1))
    if diagonal:
        assert re.search(r"d\[i\] = g\[[^\]]*\] \* yb\[i\];", body)
        return _total({"mul": nb * bs})
    assert re.search(r"for \(j = 0; j < (\d+); \+\+j\) acc \+= g\[[^\]]*\] \* yb\[j\];", body)
    return _total({"mul": nb * bs * bs, "add": nb * bs * bs})


def c_cross_check(files: dict[str, bytes], spec, controllers: dict) -> dict[str, dict]:
    """Per formulation: the counts from the C text, beside the counts from the graph."""
    from .codegen.controllers import c_prefix

    out = {}
    for name in FORMULATIONS:
        c = controllers[name]
        prefix = c_prefix(spec, c)
        text = files[f"c/{prefix}.c"]
        text = text.decode() if isinstance(text, bytes) else text
        ck = c_kernel_counts(text, prefix)
        cg = c_gamma_counts(text, prefix)
        out[name] = {"c_kernel": ck, "c_gamma": cg, "c_total": _plus(ck, cg),
                     "graph_kernel": _total(c.kernel.op_counts()),
                     "graph_total": _plus(c.kernel.op_counts(), gamma_counts(c.gamma_blocks))}
    return out


# ---------------------------------------------------------------------------------------
# families of n-joint chains for the scaling study

FAMILIES = ("spatial", "planar")


def chain_yaml(family: str, n: int) -> str:
    """robot.yaml of an n-joint revolute chain of the family; joint q2 is dependent,
    q2 = 0.5*q1 + 0.2*sin(q1) (smooth everywhere); a short trajectory (counts only)."""
    if n < 2:
        raise ValueError("a chain needs at least 2 joints")
    lines = [f"name: {family}{n}"]
    if family == "spatial":
        lines.append("gravity: [0, 0, -9.81]")
    elif family == "planar":
        lines.append("gravity: [0, -9.81, 0]")
    else:
        raise ValueError(f"unknown family {family!r}")
    lines += ["kinematics:", "  dh:", "    convention: modified", "    joints:"]
    links = []
    for i in range(n):
        scale = 1.0 / (1.0 + 0.15 * i)
        if family == "spatial":
            alpha = 0.0 if i == 0 else (1.5707963267948966 if i % 2 else -1.5707963267948966)
            a = 0.0 if i == 0 else round(0.08 + 0.01 * (i % 3), 3)
            d = round(0.12 + 0.02 * (i % 4), 3)
            mass = round(4.0 * scale, 4)
            com = [round(0.02 * (i % 2), 3), round(-0.05, 3), round(0.06, 3)]
            ixx, iyy, izz = (round(mass * k, 6) for k in (0.004, 0.005, 0.003))
            ixy = round(mass * 0.0002, 6)
        else:
            alpha, a, d = 0.0, (0.0 if i == 0 else round(0.3 - 0.01 * i, 3)), 0.0
            mass = round(3.0 * scale, 4)
            length = round(0.3 - 0.01 * (i + 1), 3)
            com = [round(length / 2, 4), 0.0, 0.0]
            ixx, iyy, izz = (round(mass * k, 6) for k in (0.0005, length ** 2 / 12, length ** 2 / 12))
            ixy = 0.0
        lines.append(f"      - {{name: q{i + 1}, type: revolute, a: {a}, alpha: {alpha}, d: {d}, offset: 0.0}}")
        links.append(f"  - {{mass: {mass}, com: {com}, inertia: {{xx: {ixx}, yy: {iyy}, zz: {izz}, "
                     f"xy: {ixy}, xz: 0.0, yz: 0.0}}}}")
    lines.append("links:")
    lines += links
    lines += ["constraint:", "  dependent: [q2]", '  omega: {q2: "0.5*q1 + 0.2*sin(q1)"}',
              "trajectory:", "  q2d:"]
    for i in range(n):
        if i != 1:
            lines.append(f'    q{i + 1}: "{0.1 * (i % 3):.1f} + 0.3*sin({1 + 0.1 * i:.1f}*t)"')
    lines += ['  lambda_d: {q2: "5 + sin(t)"}', "  duration: 0.01", "  dt: 0.001",
              "gains: {kr: 5, Kv: 20, Kp: 100, Kf: 2, Gamma: 10, sigma: 1, rho: 5}"]
    return "\n".join(lines) + "\n"


def chain_spec(family: str, n: int):
    from .description.load import load_robot

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{family}{n}.yaml"
        path.write_text(chain_yaml(family, n))
        return load_robot(path)


def sweep(n_max: int, n_min: int = 2, families=FAMILIES, stages: bool = False,
          progress=None) -> list[Counts]:
    rows = []
    for family in families:
        for n in range(n_min, n_max + 1):
            c = count_spec(chain_spec(family, n), stages=stages)
            if progress:
                progress(f"{family} n={n}: " + ", ".join(
                    f"{f} {c.formulations[f]['total']}" for f in FORMULATIONS) + f" ({c.seconds:.1f} s)")
            rows.append(c)
    return rows


def fit(rows: list[Counts]) -> dict:
    """Per family and formulation: the growth exponent (least-squares slope of log total
    vs log n over the upper half of n), the least-squares polynomial of the lowest degree
    (at most 4) that fits the totals of the upper half to 0.5 %, and the crossover n from which
    Newton-Euler costs less than Lagrange."""
    import numpy as np

    out = {}
    for family in sorted({r.robot.rstrip("0123456789") for r in rows}):
        fam = sorted((r for r in rows if r.robot.rstrip("0123456789") == family), key=lambda r: r.n)
        ns = np.array([r.n for r in fam], dtype=float)
        res = {}
        upper = ns >= ns[len(ns) // 2]
        for f in FORMULATIONS:
            tot = np.array([r.formulations[f]["total"] for r in fam], dtype=float)
            slope = float(np.polyfit(np.log(ns[upper]), np.log(tot[upper]), 1)[0])
            poly = None
            for deg in range(1, min(4, int(upper.sum()) - 2) + 1):
                coef = np.polyfit(ns[upper], tot[upper], deg)
                if np.max(np.abs(np.polyval(coef, ns[upper]) - tot[upper]) / tot[upper]) < 0.005:
                    poly = {"degree": deg, "coefficients": [round(float(c), 3) for c in coef]}
                    break
            res[f] = {"exponent": round(slope, 3), "polynomial": poly}
        cross = None
        for r in fam:
            if r.formulations["newton_euler"]["total"] < r.formulations["lagrange"]["total"]:
                cross = r.n
                break
        always = all(r.formulations["newton_euler"]["total"] < r.formulations["lagrange"]["total"]
                     for r in fam if cross is not None and r.n >= cross)
        res["crossover_n"] = cross
        res["crossover_stays"] = bool(always)
        res["n"] = [int(x) for x in ns]
        out[family] = res
    return out


def plot(rows: list[Counts], path: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"lagrange": "tab:red", "table": "tab:green", "newton_euler": "tab:blue"}
    styles = {"spatial": "-", "planar": "--"}
    marks = {"spatial": "o", "planar": "s"}
    fig, ax = plt.subplots(figsize=(7.5, 5.5), dpi=120)
    families = sorted({r.robot.rstrip("0123456789") for r in rows}, reverse=True)
    for family in families:
        fam = sorted((r for r in rows if r.robot.rstrip("0123456789") == family), key=lambda r: r.n)
        ns = [r.n for r in fam]
        for f in FORMULATIONS:
            ax.plot(ns, [r.formulations[f]["total"] for r in fam], styles.get(family, ":"),
                    marker=marks.get(family, "x"), color=colors[f], ms=4,
                    label=f"{f.replace('_', '-')}, {family} chain")
    ns = sorted({r.n for r in rows})
    ax.plot(ns, [(150 * k - 48) + (131 * k - 48) for k in ns], ":", color="gray",
            label="reference: RNE inverse dynamics 281n-96 (Luh-Walker-Paul 1980)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(ns)
    ax.set_xticklabels([str(k) for k in ns])
    ax.minorticks_off()
    ax.set_xlabel("number of joints n (one dependent joint)")
    ax.set_ylabel("operations per control tick (add+mul+div+fun)")
    ax.set_title("ahcgen: operations per tick vs n")
    ax.grid(True, which="major", alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


# ---------------------------------------------------------------------------------------
# text output

def format_counts(c: Counts) -> str:
    lines = [f"{c.robot}: n = {c.n}, m = {c.m}, p = {c.p} base parameters; operations per control tick",
             "",
             f"  {'formulation':<14}{'add':>8}{'mul':>8}{'div':>6}{'fun':>6}{'total':>9}   loads"]
    for f in FORMULATIONS:
        e = c.formulations[f]
        loads = str(e["loads"]) if "loads" in e else "-"
        lines.append(f"  {f:<14}{e['add']:>8}{e['mul']:>8}{e['div']:>6}{e['fun']:>6}{e['total']:>9}   {loads}")
    if all("stages" in c.formulations[f] for f in FORMULATIONS):
        lines += ["", "  stage split (totals; cumulative-prefix differences, Gamma^-1 y in adaptation):"]
        for f in FORMULATIONS:
            st = c.formulations[f]["stages"]
            lines.append(f"  {f:<14}" + "  ".join(f"{k} {v['total']}" for k, v in st.items()))
    lines += ["", "  add incl. sub and negation; mul incl. x*x and 2*x; div incl. 1/x; fun = sin, cos, "
              "sqrt, ...;", "  diagonal Gamma (full Gamma: p^2 mul + p(p-1) add); table: on-line work "
              "only, loads = table elements read per tick (not in total)"]
    return "\n".join(lines)


def format_sweep(rows: list[Counts], fits: dict) -> str:
    fams = sorted({r.robot.rstrip("0123456789") for r in rows}, reverse=True)
    lines = [f"{'n':>3}  " + "  ".join(f"{fam + ' ' + f:>22}" for fam in fams for f in FORMULATIONS)]
    ns = sorted({r.n for r in rows})
    by = {(r.robot.rstrip("0123456789"), r.n): r for r in rows}
    lines = [f"{'':>3}  " + "  ".join(f"{fam:^{3 * 12 + 4}}" for fam in fams),
             f"{'n':>3}  " + "  ".join("  ".join(f"{f:>12}" for f in FORMULATIONS) for fam in fams)]
    for n in ns:
        cells = []
        for fam in fams:
            r = by.get((fam, n))
            cells.append("  ".join(f"{(r.formulations[f]['total'] if r else ''):>12}" for f in FORMULATIONS))
        lines.append(f"{n:>3}  " + "  ".join(cells))
    lines.append("")
    for fam in fams:
        fi = fits[fam]
        lines.append(f"{fam}: growth exponent (log-log slope, n >= {fi['n'][len(fi['n']) // 2]}): " +
                     ", ".join(f"{f} {fi[f]['exponent']:.2f}" for f in FORMULATIONS))
        for f in FORMULATIONS:
            p = fi[f]["polynomial"]
            if p:
                lines.append(f"  {f}: degree-{p['degree']} polynomial fits the upper half to 0.5 %: "
                             + " ".join(f"{c:+g}" + (f" n^{p['degree'] - k}" if k < p['degree'] else "")
                                        for k, c in enumerate(p['coefficients'])))
        cross = fi["crossover_n"]
        lines.append(f"  crossover: newton_euler < lagrange from n = {cross}" if cross else
                     "  crossover: newton_euler never cheaper than lagrange in this range")
    return "\n".join(lines)


def log_fit_exponent(ns, totals) -> float:
    """Slope of log total against log n (for callers with their own data)."""
    import numpy as np

    return float(np.polyfit(np.log(ns), np.log(totals), 1)[0])


__all__ = ["Counts", "count_spec", "count_model", "stage_split", "gamma_counts", "table_loads",
           "c_kernel_counts", "c_gamma_counts", "c_cross_check", "classify_c_expression",
           "chain_yaml", "chain_spec", "sweep", "fit", "plot", "format_counts", "format_sweep",
           "FORMULATIONS", "FAMILIES"]
