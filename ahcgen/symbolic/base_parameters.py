"""Reduce a regressor block to base (identifiable) parameters.

The columns of w1 (or w2) in the 10n standard parameters are linearly dependent for every
robot (structurally zero columns, and parameters that only act in fixed combinations).
Keep a maximal set B of independent columns, in their natural order, and express the others
exactly through them: w_D = w_B K, so w pi = w_B (pi_B + K pi_D) = w_B theta with
theta = T pi, T = [I | K] (columns permuted back).  B and K come from the regressor
evaluated at random states (the rank of a structured regressor at generic points is its
rank); K's entries are combinations of the robot's constants, recovered to rounding and
checked to reproduce the dependent columns.  Everything that decides B and K is computed in
a fixed order of operations (fixed_order.py), so T is the same on every CPU.

The samples must have more rows than the block's rank: k generic states give at most
k (n-m) rows of w1, and a rank found equal to the number of rows says only that the
samples ran out (every other column is then "a combination" of the kept ones at these
states and at no others).  ``reduce_sampled`` draws more states until the rows exceed the
rank found twice over (docs/performance.md, "Base parameters of long chains"), and checks
the reduction at states it did not see.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..fixed_order import dot, norm

RANK_TOL = 1e-9


SIGNIFICANT = 12  # digits kept of the combination coefficients
#: the samples must have at least this many rows beyond the rank found, else more states
#: are drawn (a rank equal to the rows is the samples' limit, not the regressor's)
SPARE_ROWS = 8
#: ... and at least this many times the rank (the least squares of K well determined)
ROWS_PER_RANK = 2
#: states beyond the reduction's at which it is checked (reduce_sampled)
FRESH_STATES = 10


class TooFewSamples(ArithmeticError):
    """The sampled regressor has too few rows to tell its rank."""

    def __init__(self, rows: int, rank: int):
        super().__init__(f"{rows} sampled rows for a rank of at least {rank}: sample more states")
        self.rows, self.rank = rows, rank


def _clean(k: np.ndarray) -> np.ndarray:
    """Round the least-squares coefficients to 12 significant digits and drop rounding-level
    ones: they are combinations of the robot's constants (lengths, offsets), so this recovers
    e.g. 0.5 from 0.4999999999999994 (the fixed-order arithmetic before it makes the rounded
    value the same on every machine)."""
    k = np.where(np.abs(k) < 1e-11, 0.0, k)
    return np.array([float(f"{x:.{SIGNIFICANT}g}") for x in k.ravel()]).reshape(k.shape)


@dataclass(frozen=True)
class BaseParameters:
    columns: tuple[int, ...]  # indices of the kept standard parameters, ascending
    T: np.ndarray  # (p, 10n): theta = T @ pi


def _orthogonalize(q: list[np.ndarray], v: np.ndarray) -> tuple[np.ndarray, list[float]]:
    """v minus its projection on the orthonormal columns ``q`` (classical Gram-Schmidt, done
    twice for stability), and the projection's coefficients.  Every dot product is
    fixed_order.dot and every update one elementwise numpy operation, so the result has the
    same bits on every CPU and thread count (no BLAS)."""
    coef = [0.0] * len(q)
    for _ in range(2):
        c = [dot(qi, v) for qi in q]
        for i, (ci, qi) in enumerate(zip(c, q)):
            v = v - ci * qi
            coef[i] += ci
    return v, coef


def _back_substitute(R: list[list[float]], c: list[float]) -> list[float]:
    """x with R x = c, R upper triangular (R[i][j] for j >= i), sums in a fixed order."""
    x = [0.0] * len(c)
    for i in range(len(c) - 1, -1, -1):
        x[i] = (c[i] - math.fsum(R[i][j] * x[j] for j in range(i + 1, len(c)))) / R[i][i]
    return x


def reduce_columns(samples: np.ndarray, fresh: np.ndarray | None = None) -> BaseParameters:
    """``samples``: the regressor block at many random states stacked row-wise (K x P);
    ``fresh``: the block at other states, where the reduction must hold as well (the check
    that the samples did not make up a dependence).  TooFewSamples when the rows are fewer
    than ROWS_PER_RANK times the rank found (and SPARE_ROWS more).

    One Gram-Schmidt pass over the scaled columns in natural order keeps a column when it
    adds a direction (the QR factorisation of the kept ones), and gives every other column's
    coordinates on them; K is the back-substitution of those.  It is done in fixed order
    (fixed_order.dot), so K, and the generated text that prints it, do not depend on the
    machine's BLAS (a least-squares solve by LAPACK did: docs/architecture.md)."""
    samples = np.asarray(samples, dtype=float)
    p_all = samples.shape[1]
    scale = np.array([norm(samples[:, j]) for j in range(p_all)])
    big = scale.max() if scale.size else 0.0
    nz = scale > RANK_TOL * max(big, 1.0)
    kept: list[int] = []
    q: list[np.ndarray] = []
    R: list[list[float]] = []  # R[i][j]: coordinate of kept column j on q_i (j >= i)
    coords: dict[int, list[float]] = {}  # dependent column -> coordinates on q
    for j in np.flatnonzero(nz):  # keep j if it adds a direction
        a = samples[:, j] / scale[j]
        col, coef = _orthogonalize(q, a)
        r = norm(col)
        if r > 1e-7:
            for i, ci in enumerate(coef):
                R[i].append(ci)
            R.append([0.0] * len(kept) + [r])
            kept.append(int(j))
            q.append(col / r)
        else:
            coords[int(j)] = coef
    rows = samples.shape[0]
    if rows < max(len(kept) + SPARE_ROWS, ROWS_PER_RANK * len(kept)) and rows < p_all + SPARE_ROWS:
        raise TooFewSamples(rows, len(kept))
    T = np.zeros((len(kept), p_all))
    T[np.arange(len(kept)), kept] = 1.0
    if kept:
        others = [j for j in range(p_all) if j not in kept]
        k = np.zeros((len(kept), len(others)))
        for o, j in enumerate(others):
            if j not in coords:
                continue  # a zero column
            c = coords[j] + [0.0] * (len(kept) - len(coords[j]))  # on the q kept so far
            x = _back_substitute(R, c)  # the scaled kept columns' coefficients
            k[:, o] = [xi * scale[j] / scale[b] for xi, b in zip(x, kept)]
        k = _clean(k)
        wb = samples[:, kept]
        resid = np.abs(wb @ k - samples[:, others]).max(initial=0.0)  # checks only: BLAS is fine
        if resid > 1e-7 * max(np.abs(samples).max(), 1.0):
            raise ArithmeticError(f"base-parameter reduction is not exact (residual {resid:.3g})")
        if fresh is not None and len(fresh):
            resid = np.abs(fresh[:, kept] @ k - fresh[:, others]).max(initial=0.0)
            if resid > 1e-7 * max(np.abs(fresh).max(), 1.0):
                raise ArithmeticError(f"base-parameter reduction does not hold at fresh states "
                                      f"(residual {resid:.3g})")
        T[:, others] = k
    return BaseParameters(tuple(kept), T)


def reduce_sampled(rows_of: Callable[[int], np.ndarray], count: int) -> BaseParameters:
    """reduce_columns of the block at the first ``count`` random states, checked at the
    FRESH_STATES states after them; ``rows_of(k)``: the block stacked over the first k
    states (the same rows per state; the same first states for every k).  ``count`` is
    doubled while the samples have too few rows for the rank they show (ends: once the
    rows exceed the columns by SPARE_ROWS the rank cannot reach them)."""
    while True:
        rows = rows_of(count + FRESH_STATES)
        per_state = rows.shape[0] // (count + FRESH_STATES)
        try:
            return reduce_columns(rows[:count * per_state], fresh=rows[count * per_state:])
        except TooFewSamples:
            count *= 2
