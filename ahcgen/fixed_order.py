"""Products and sums in a fixed order, for every number that reaches a generated file.

numpy's ``@`` and ``dot`` on float64 call BLAS, and OpenBLAS picks its kernels per CPU at
run time (with or without fused multiply-adds, other blockings) and splits work over
threads: the same product differs in its last bits from one machine to the next, and a
constant printed with 17 digits then changes the generated text.  Here each entry is
``math.fsum`` of the exactly rounded products, which is correctly rounded: the same bits on
every CPU, for every thread count (docs/architecture.md, "Deterministic output").

Use these where a value is printed into the output (the robot's constants, base-parameter
maps, initial states); numpy's BLAS stays everywhere else (checks, simulation)."""
from __future__ import annotations

import math

import numpy as np


def dot(x, y) -> float:
    """sum_i x_i y_i, correctly rounded."""
    a = np.asarray(x, dtype=float).ravel()
    b = np.asarray(y, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"dot of shapes {a.shape} and {b.shape}")
    return math.fsum((a * b).tolist())  # elementwise products: one rounding each, no BLAS


def matmul(a, b) -> np.ndarray:
    """``a @ b`` for 1-D and 2-D arrays, each entry correctly rounded."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a2 = a.reshape(1, -1) if a.ndim == 1 else a
    b2 = b.reshape(-1, 1) if b.ndim == 1 else b
    if a2.ndim != 2 or b2.ndim != 2 or a2.shape[1] != b2.shape[0]:
        raise ValueError(f"matmul of shapes {a.shape} and {b.shape}")
    bt = np.ascontiguousarray(b2.T)
    out = np.array([[math.fsum((row * col).tolist()) for col in bt] for row in a2]).reshape(
        a2.shape[0], b2.shape[1])
    if a.ndim == 1 and b.ndim == 1:
        return out.reshape(())
    if a.ndim == 1:
        return out.ravel()
    if b.ndim == 1:
        return out.ravel()
    return out


def norm(x) -> float:
    """The Euclidean norm, from a correctly rounded sum of squares."""
    return math.sqrt(dot(x, x))


__all__ = ["dot", "matmul", "norm"]
