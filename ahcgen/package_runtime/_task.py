# copied verbatim by ahcgen from ahcgen/package_runtime/_task.py into every generated package of a task-space trajectory; do not edit
"""The desired motion of a task-space trajectory (docs/surfaces.md, "Task-space motion"):
the build's samples of the task's off-line solution, ``motion.npy`` beside ``model.py``,
one row [q, dq, ddq (robot order), lam_d] per tick (the same rows as table.bin's q2d, dq2d,
ddq2d, lam_d), read once and checked against the build's sha256."""
import hashlib
import io
import os

import numpy as _np


class Motion:
    """The samples of one build: ``path`` to motion.npy, its ``sha256``, ``n_ticks`` rows of
    ``width`` = 3n + n-m entries for ``n`` joints at period ``dt``."""

    def __init__(self, path, sha256, n_ticks, width, n, dt):
        self.path, self.sha256, self.n_ticks, self.width, self.n, self.dt = path, sha256, n_ticks, width, n, dt
        self._rows = None

    def rows(self):
        """(n_ticks, width), read once, read-only."""
        if self._rows is None:
            with open(self.path, "rb") as f:
                raw = f.read()
            if hashlib.sha256(raw).hexdigest() != self.sha256:
                raise ValueError("%s is not the one of this build (sha256 differs); rebuild with ahcgen build"
                                 % self.path)
            rows = _np.load(io.BytesIO(raw), allow_pickle=False)
            if rows.shape != (self.n_ticks, self.width):
                raise ValueError("%s has shape %r, expected (%d, %d)" % (self.path, rows.shape, self.n_ticks, self.width))
            rows.flags.writeable = False
            self._rows = rows
        return self._rows

    def row(self, t):
        """The samples at t: the tick's row at a tick time; between ticks a cubic Hermite
        interpolation of q (with dq) and of dq (with ddq), linear in ddq and lam_d; before 0
        and after the last tick the end rows."""
        t = float(t)
        if t != t:
            raise ValueError("t is not a number")
        rows, DT, n = self.rows(), self.dt, self.n
        x = min(max(t / DT, 0.0), self.n_ticks - 1.0)
        k = int(round(x))
        if abs(x - k) <= 1e-9 * max(1.0, x):
            return rows[k]
        k = min(int(x), self.n_ticks - 2)
        s = x - k
        a, b = rows[k], rows[k + 1]
        h00, h10, h01, h11 = 2 * s ** 3 - 3 * s ** 2 + 1, s ** 3 - 2 * s ** 2 + s, -2 * s ** 3 + 3 * s ** 2, s ** 3 - s ** 2
        out = (1 - s) * a + s * b
        out[:n] = h00 * a[:n] + h10 * DT * a[n:2 * n] + h01 * b[:n] + h11 * DT * b[n:2 * n]
        out[n:2 * n] = h00 * a[n:2 * n] + h10 * DT * a[2 * n:3 * n] + h01 * b[n:2 * n] + h11 * DT * b[2 * n:3 * n]
        return out

    def desired(self, t, independent):
        """(q2d, dq2d, ddq2d, lam_d) at time t (``independent``: the joints of q2)."""
        r, n, ind = self.row(t), self.n, list(independent)
        return (r[:n][ind].copy(), r[n:2 * n][ind].copy(), r[2 * n:3 * n][ind].copy(), r[3 * n:].copy())

    def desired_q(self, t):
        """(q, dq, ddq) at time t, full vectors in robot order."""
        r, n = self.row(t), self.n
        return r[:n].copy(), r[n:2 * n].copy(), r[2 * n:3 * n].copy()


def motion_path(module_file, name="motion.npy"):
    """motion.npy beside the package's model.py."""
    return os.path.join(os.path.dirname(os.path.abspath(module_file)), name)
