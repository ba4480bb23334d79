"""The reports: the readable table of one robot, the sweep's table with its fits, and the
sweep's log-log plot."""
from __future__ import annotations

from pathlib import Path

from .counting import Counts
from .opcounts import FORMULATIONS, SWEEP_FORMULATIONS
from .families import by_family


def plot(rows: list[Counts], path: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colors = {"lagrange": "tab:red", "table": "tab:green", "newton_euler": "tab:blue"}
    styles = {"spatial": "-", "planar": "--"}
    marks = {"spatial": "o", "planar": "s"}
    fig, ax = plt.subplots(figsize=(7.5, 5.5), dpi=120)
    for family, fam in reversed(by_family(rows).items()):
        ns = [r.n for r in fam]
        for f in SWEEP_FORMULATIONS:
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


def format_counts(c: Counts) -> str:
    width = max(14, 2 + max(len(f) for f in FORMULATIONS))
    lines = [f"{c.robot}: n = {c.n}, m = {c.m}, p = {c.p} base parameters; operations per control tick",
             "",
             f"  {'formulation':<{width}}{'add':>8}{'mul':>8}{'div':>6}{'fun':>6}{'total':>9}   loads"]
    for f in FORMULATIONS:
        e = c.formulations[f]
        loads = str(e["loads"]) if "loads" in e else "-"
        lines.append(f"  {f:<{width}}{e['add']:>8}{e['mul']:>8}{e['div']:>6}{e['fun']:>6}{e['total']:>9}   {loads}")
    if all("stages" in c.formulations[f] for f in FORMULATIONS):
        lines += ["", "  stage split (totals; cumulative-prefix differences, Gamma^-1 y in adaptation):"]
        for f in FORMULATIONS:
            st = c.formulations[f]["stages"]
            lines.append(f"  {f:<{width}}" + "  ".join(f"{k} {v['total']}" for k, v in st.items()))
    lines += ["", "  add incl. sub and negation; mul incl. x*x and 2*x; div incl. 1/x; fun = sin, cos, "
              "sqrt, ...;", "  diagonal Gamma (full Gamma: p^2 mul + p(p-1) add); table: on-line work "
              "only, loads = table elements read per tick (not in total)"]
    return "\n".join(lines)


def format_sweep(rows: list[Counts], fits: dict) -> str:
    fams = list(reversed(by_family(rows)))
    ns = sorted({r.n for r in rows})
    by = {(r.family, r.n): r for r in rows}
    lines = [f"{'':>3}  " + "  ".join(f"{fam:^{3 * 12 + 4}}" for fam in fams),
             f"{'n':>3}  " + "  ".join("  ".join(f"{f:>12}" for f in SWEEP_FORMULATIONS) for fam in fams)]
    for n in ns:
        cells = []
        for fam in fams:
            r = by.get((fam, n))
            cells.append("  ".join(f"{(r.formulations[f]['total'] if r else ''):>12}" for f in SWEEP_FORMULATIONS))
        lines.append(f"{n:>3}  " + "  ".join(cells))
    lines.append("")
    for fam in fams:
        lines += _format_fit(fam, fits[fam])
    return "\n".join(lines)


def _format_fit(fam: str, fi: dict) -> list[str]:
    lines = [f"{fam}: growth exponent (log-log slope, n >= {fi['n_upper']}): " +
             ", ".join(f"{f} " + ("n/a" if fi[f]["exponent"] is None else f"{fi[f]['exponent']:.2f}")
                       for f in SWEEP_FORMULATIONS)]
    for f in SWEEP_FORMULATIONS:
        p = fi[f]["polynomial"]
        if p:
            lines.append(f"  {f}: degree-{p['degree']} polynomial fits the upper half to 0.5 %: "
                         + " ".join(f"{c:+g}" + (f" n^{p['degree'] - k}" if k < p['degree'] else "")
                                    for k, c in enumerate(p['coefficients'])))
    cross = fi["crossover_n"]
    lines.append(f"  crossover: newton_euler < lagrange from n = {cross}" if cross else
                 "  crossover: newton_euler never cheaper than lagrange in this range")
    return lines


__all__ = ["plot", "format_counts", "format_sweep"]
