"""Where each number of a table row lives (table format version 2, ahcgen/tables.py).

A row of the desired-compensation table (3.11)-(3.13) holds q2d, dq2d, ddq2d, lam_d and the
regressor blocks W1 ((n-m) x p1) and W2 (m x p2) at one control tick.  The regressor of a
serial chain is a staircase: the torque of joint i does not depend on the parameters of the
links before it, so the rows of W1, W2 for joints far along the chain begin with columns
that are zero at every configuration (on the Panda 98 of W2's 258 entries).  A row of a
block is stored from its first structurally non-zero column, rounded down to a multiple of
``ALIGN`` (the four doubles of one 256-bit register, so the C step's SIMD products add the
same columns in the same lanes as over the dense matrix: the same doubles, bit for bit),
up to the block's last column; the rows one after the other (docs/performance.md, "Skyline
table rows").

"Structurally zero" is read off the symbolic regressor (an entry that is the constant 0),
never off the numbers, so the layout is the same on every machine."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

#: stored rows of a block begin at a multiple of this many columns (one AVX2 register)
ALIGN = 4
#: the blocks of a row, in file order
ROW_BLOCKS = ("q2d", "dq2d", "ddq2d", "lam_d", "W1", "W2")


@dataclass(frozen=True)
class BlockLayout:
    """One regressor block: ``rows`` x ``cols``, row r stored from column ``starts[r]``."""

    rows: int
    cols: int
    starts: tuple[int, ...]

    @property
    def offsets(self) -> tuple[int, ...]:
        """Where row r's stored entries begin inside the block, in doubles."""
        out, off = [], 0
        for s in self.starts:
            out.append(off)
            off += self.cols - s
        return tuple(out)

    @property
    def size(self) -> int:
        return sum(self.cols - s for s in self.starts)

    def flat_index(self, r: int, j: int) -> int | None:
        """Index inside the block of entry (r, j), None where it is not stored (a zero)."""
        s = self.starts[r]
        return None if j < s else self.offsets[r] + j - s

    def pack(self, dense: np.ndarray) -> np.ndarray:
        """(N, rows, cols) -> (N, size): the stored entries of every tick."""
        return np.concatenate([dense[:, r, s:] for r, s in enumerate(self.starts)] or
                              [np.empty((dense.shape[0], 0))], axis=1)

    def unpack(self, flat: np.ndarray) -> np.ndarray:
        """(N, size) -> (N, rows, cols): the dense blocks, zeros where nothing is stored."""
        out = np.zeros((flat.shape[0], self.rows, self.cols))
        for r, (s, off) in enumerate(zip(self.starts, self.offsets)):
            out[:, r, s:] = flat[:, off:off + self.cols - s]
        return out

    def stored(self, W: ca.SX) -> ca.SX:
        """The stored entries of a symbolic block, in file order (a column)."""
        parts = [W[r, s:].T for r, s in enumerate(self.starts) if s < self.cols]
        return ca.vertcat(*parts) if parts else ca.SX(0, 1)

    def expand(self, flat: ca.SX, structure: ca.SX) -> ca.SX:
        """The dense symbolic block from its stored entries ``flat``: entry (r, j) is
        flat[flat_index(r, j)] where ``structure`` (the symbolic regressor) is not the
        constant 0 there, else 0 (the padding before a row's first non-zero and the zeros
        inside a row are read, multiplied and added by nothing)."""
        out = ca.SX.zeros(self.rows, self.cols)
        for r in range(self.rows):
            for j in range(self.cols):
                i = self.flat_index(r, j)
                if i is not None and not structure[r, j].is_zero():
                    out[r, j] = flat[i]
        return out


def block_layout(W: ca.SX) -> BlockLayout:
    """The stored layout of the symbolic regressor block ``W``: each row from its first
    entry that is not the constant 0, rounded down to a multiple of ALIGN (a row of zeros
    only stores nothing)."""
    rows, cols = W.shape
    starts = []
    for r in range(rows):
        first = next((j for j in range(cols) if not W[r, j].is_zero()), cols)
        starts.append(cols if first == cols else first - first % ALIGN)
    return BlockLayout(rows, cols, tuple(starts))


@dataclass(frozen=True)
class TableLayout:
    """The dimensions of a build's table and the layout of its rows."""

    n: int
    m: int
    W1: BlockLayout
    W2: BlockLayout

    @property
    def p1(self) -> int:
        return self.W1.cols

    @property
    def p2(self) -> int:
        return self.W2.cols

    def sizes(self) -> dict[str, int]:
        m, nd = self.m, self.n - self.m
        return {"q2d": m, "dq2d": m, "ddq2d": m, "lam_d": nd, "W1": self.W1.size, "W2": self.W2.size}

    def blocks(self) -> dict[str, tuple[int, int]]:
        """block -> (offset, size) inside a row, in doubles."""
        out, off = {}, 0
        for b, size in self.sizes().items():
            out[b] = (off, size)
            off += size
        return out

    @property
    def row_doubles(self) -> int:
        return sum(self.sizes().values())

    def block(self, name: str) -> BlockLayout:
        return {"W1": self.W1, "W2": self.W2}[name]


def table_layout(build) -> TableLayout:
    """The table layout of ``build`` (its regressors w1, w2: ahcgen.controllers.model)."""
    reg = build.regressors
    return layout_of(build.spec.n, build.spec.m, reg.w1, reg.w2)


def layout_of(n: int, m: int, w1: ca.SX, w2: ca.SX) -> TableLayout:
    return TableLayout(n, m, block_layout(w1), block_layout(w2))


__all__ = ["ALIGN", "ROW_BLOCKS", "BlockLayout", "TableLayout", "block_layout", "layout_of", "table_layout"]
