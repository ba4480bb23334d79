"""How well the dependent joints hold the constraint: J1's singular values along the desired
motion, the ranking of ``dependent: auto`` and the build's refusal below the threshold
``constraint.min_conditioning`` (docs/surfaces.md, "Choosing the dependent joints").

J is the constraint's Jacobian in the full q (robot order): dphi/dq on a surface, and
[I, -E] (columns placed in robot order) for q1 - Omega(q2) = 0; J1 its dependent columns.
The measure is sigma_min(J1) / sigma_max(J), in [0, 1] and free of the units of phi: the
fraction of the constraint's best response that the dependent joints alone give.  Where it
is small, E = -J1^-1 J2 is large and the force lambda = J1' f is badly observed (J1 -> 0:
the dependent joints no longer move the point off the surface)."""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError

#: at most this many candidate sets are ranked (n choose n-m beyond it: refused)
MAX_CANDIDATES = 5000


@dataclass(frozen=True)
class Conditioning:
    """Along the sampled ticks: the smallest sigma_min(J1) and the smallest relative value,
    each with its time."""

    smallest: float
    smallest_t: float
    relative: float
    relative_t: float


def constraint_jacobian(form) -> ca.Function:
    """config -> J ((n-m) x n, robot order) of the form's constraint."""
    spec = form.spec
    c = spec.constraint
    if form.kind == "surface":
        J = ca.jacobian(form.phi, form.config)
    else:
        nd = spec.n - spec.m
        cols = [None] * spec.n
        for k, j in enumerate(c.dependent):
            cols[j] = ca.DM.eye(nd)[:, k]
        for k, j in enumerate(c.independent):
            cols[j] = -form.E[:, k]
        J = ca.horzcat(*[ca.SX(x) for x in cols])
    return ca.Function("J", [form.config], [ca.densify(J)])


def jacobians(form, configs: np.ndarray) -> np.ndarray:
    """(S, n-m, n) J at the configurations (rows of ``configs``)."""
    f = constraint_jacobian(form)
    S = len(configs)
    r, c = f.size_out(0)
    return np.asarray(f.map(S)(configs.T).full()).reshape(r, S, c).transpose(1, 0, 2)


def measure(J: np.ndarray, dependent) -> tuple[np.ndarray, np.ndarray]:
    """(S,) sigma_min(J1) and sigma_min(J1) / sigma_max(J) of (S, n-m, n) Jacobians."""
    J1 = J[:, :, list(dependent)]
    s1 = np.linalg.svd(J1, compute_uv=False).min(axis=1)
    s = np.linalg.svd(J, compute_uv=False).max(axis=1)
    return s1, s1 / np.maximum(s, 1e-300)


def along(J: np.ndarray, dependent, t: np.ndarray) -> Conditioning:
    """The worst values over the samples where J is finite (a trajectory that leaves the
    constraint's domain is refused by the table, which names the first tick); none: 1."""
    ok = np.isfinite(J).all(axis=(1, 2))
    if not ok.any():
        return Conditioning(1.0, 0.0, 1.0, 0.0)
    J, t = J[ok], t[ok]
    s1, rel = measure(J, dependent)
    a, b = int(np.argmin(s1)), int(np.argmin(rel))
    return Conditioning(float(s1[a]), float(t[a]), float(rel[b]), float(t[b]))


def rank(J: np.ndarray, t: np.ndarray, n_dep: int, candidates=None) -> list[tuple[tuple[int, ...], Conditioning]]:
    """Every set of n_dep joints by its worst relative conditioning along the samples, best
    first (ties: the earlier set in joint order)."""
    n = J.shape[2]
    sets = list(candidates) if candidates is not None else list(itertools.combinations(range(n), n_dep))
    scored = [(dep, along(J, dep, t)) for dep in sets]
    order = sorted(range(len(scored)), key=lambda i: (-scored[i][1].relative, i))
    return [scored[i] for i in order]


def check(spec, cond: Conditioning, names: str) -> None:
    """InputError below ``constraint.min_conditioning``."""
    threshold = spec.constraint.min_conditioning
    if threshold > 0 and not cond.relative >= threshold:
        raise InputError(spec.source, "constraint.dependent",
                         f"the dependent joints ({names}) hold the constraint poorly: sigma_min(J1)/sigma_max(J) = "
                         f"{cond.relative:.3g} at t = {cond.relative_t:.6g} s (sigma_min(J1) = {cond.smallest:.3g}), "
                         f"below constraint.min_conditioning = {threshold:g}; choose other dependent joints "
                         "(dependent: auto ranks them), or lower min_conditioning")


__all__ = ["Conditioning", "constraint_jacobian", "jacobians", "measure", "along", "rank", "check"]
