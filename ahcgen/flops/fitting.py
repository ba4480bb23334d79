"""Fits over a sweep: growth exponents, the lowest-degree polynomial, the crossover."""
from __future__ import annotations

from .counting import Counts
from .opcounts import SWEEP_FORMULATIONS
from .families import by_family


def fit(rows: list[Counts]) -> dict:
    """Per family and formulation: the growth exponent (least-squares slope of log total
    vs log n over the upper half of n), the least-squares polynomial of the lowest degree
    (at most 4) that fits the totals of the upper half to 0.5 %, and the crossover n from which
    Newton-Euler costs less than Lagrange."""
    out = {}
    for family, fam in by_family(rows).items():
        res = {f: _fit_formulation(fam, f) for f in SWEEP_FORMULATIONS}
        res.update(_crossover(fam))
        res["n"] = [r.n for r in fam]
        res["n_upper"] = int(upper_start([r.n for r in fam]))
        out[family] = res
    return out


def upper_start(ns) -> int:
    """The first n of the upper half, which holds at least two points when there are two."""
    return ns[max(0, min(len(ns) // 2, len(ns) - 2))]


def _fit_formulation(fam: list[Counts], f: str) -> dict:
    import numpy as np

    ns = np.array([r.n for r in fam], dtype=float)
    upper = ns >= upper_start(ns)
    tot = np.array([r.formulations[f]["total"] for r in fam], dtype=float)
    if upper.sum() < 2:  # one chain length: no slope
        return {"exponent": None, "polynomial": None}
    slope = float(np.polyfit(np.log(ns[upper]), np.log(tot[upper]), 1)[0])
    poly = None
    for deg in range(1, min(4, int(upper.sum()) - 2) + 1):
        coef = np.polyfit(ns[upper], tot[upper], deg)
        if np.max(np.abs(np.polyval(coef, ns[upper]) - tot[upper]) / tot[upper]) < 0.005:
            poly = {"degree": deg, "coefficients": [round(float(c), 3) for c in coef]}
            break
    return {"exponent": round(slope, 3), "polynomial": poly}


def _crossover(fam: list[Counts]) -> dict:
    """The first n where Newton-Euler costs less than Lagrange, and whether it stays so."""
    cheaper = [r.formulations["newton_euler"]["total"] < r.formulations["lagrange"]["total"] for r in fam]
    cross = next((r.n for r, c in zip(fam, cheaper) if c), None)
    stays = all(c for r, c in zip(fam, cheaper) if cross is not None and r.n >= cross)
    return {"crossover_n": cross, "crossover_stays": bool(stays)}


__all__ = ["fit"]
