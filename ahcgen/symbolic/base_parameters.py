"""Reduce a regressor block to base (identifiable) parameters.

The columns of w1 (or w2) in the 10n standard parameters are linearly dependent for every
robot (structurally zero columns, and parameters that only act in fixed combinations).
Keep a maximal set B of independent columns, in their natural order, and express the others
exactly through them: w_D = w_B K, so w pi = w_B (pi_B + K pi_D) = w_B theta with
theta = T pi, T = [I | K] (columns permuted back).  B and K come from the regressor
evaluated at random states (the rank of a structured regressor at generic points is its
rank); K's entries are combinations of the robot's constants, recovered to rounding and
checked to reproduce the dependent columns.

The samples must have more rows than the block's rank: k generic states give at most
k (n-m) rows of w1, and a rank found equal to the number of rows says only that the
samples ran out (every other column is then "a combination" of the kept ones at these
states and at no others).  ``reduce_sampled`` draws more states until the rows exceed the
rank found twice over (docs/performance.md, "Base parameters of long chains"), and checks
the reduction at states it did not see.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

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
    e.g. 0.5 from 0.4999999999999994, and makes the generated text independent of the
    LAPACK build that solved the least-squares problem."""
    k = np.where(np.abs(k) < 1e-11, 0.0, k)
    return np.array([float(f"{x:.{SIGNIFICANT}g}") for x in k.ravel()]).reshape(k.shape)


@dataclass(frozen=True)
class BaseParameters:
    columns: tuple[int, ...]  # indices of the kept standard parameters, ascending
    T: np.ndarray  # (p, 10n): theta = T @ pi


def reduce_columns(samples: np.ndarray, fresh: np.ndarray | None = None) -> BaseParameters:
    """``samples``: the regressor block at many random states stacked row-wise (K x P);
    ``fresh``: the block at other states, where the reduction must hold as well (the check
    that the samples did not make up a dependence).  TooFewSamples when the rows are fewer
    than ROWS_PER_RANK times the rank found (and SPARE_ROWS more)."""
    scale = np.linalg.norm(samples, axis=0)
    big = scale.max() if scale.size else 0.0
    nz = scale > RANK_TOL * max(big, 1.0)
    a = np.where(nz, samples / np.where(nz, scale, 1.0), 0.0)
    kept: list[int] = []
    q = np.zeros((a.shape[0], 0))
    for j in np.flatnonzero(nz):  # Gram-Schmidt in natural order: keep j if it adds a direction
        col = a[:, j] - q @ (q.T @ a[:, j])
        col -= q @ (q.T @ col)  # re-orthogonalize once for stability
        r = np.linalg.norm(col)
        if r > 1e-7:
            kept.append(int(j))
            q = np.column_stack([q, col / r])
    rows = samples.shape[0]
    if rows < max(len(kept) + SPARE_ROWS, ROWS_PER_RANK * len(kept)) and rows < samples.shape[1] + SPARE_ROWS:
        raise TooFewSamples(rows, len(kept))
    p_all = samples.shape[1]
    T = np.zeros((len(kept), p_all))
    T[np.arange(len(kept)), kept] = 1.0
    if kept:
        wb = samples[:, kept]
        others = [j for j in range(p_all) if j not in kept]
        k, *_ = np.linalg.lstsq(wb, samples[:, others], rcond=None)
        k = _clean(k)
        resid = np.abs(wb @ k - samples[:, others]).max(initial=0.0)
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
