"""The reduced model evaluated numerically along the desired trajectory, at build time:
Mbar (2.6) at the desired configurations, and the reduced regressors at the desired state
(v = dq2d, u = ddq2d, as the table of (3.11)-(3.13)).  docs/gains.md, "Where the model is
evaluated"."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..symbolic.trajectory import trajectory_function

#: at most this many ticks of the trajectory are sampled (evenly, always t = 0 and the end)
MAX_SAMPLES = 1000


@dataclass(frozen=True)
class AlongTrajectory:
    t: np.ndarray  # (S,) sampled times, s
    config: np.ndarray  # (S, len(config)) desired configurations on the constraint
    Mbar: np.ndarray  # (S, m, m) reduced inertia, nominal parameters            (2.6)
    #: (S, m, p1+p2): [E' w1, w2] at the desired state, the reduced base regressor whose
    #: transpose times s is the Lagrange adaptation (3.7); None unless asked for
    W: np.ndarray | None = None
    #: (S, m, 10n): the same in the standard parameters (the Newton-Euler estimate's)
    W_std: np.ndarray | None = None

    def finite(self) -> "AlongTrajectory":
        """Only the samples where every quantity is finite (a trajectory that leaves the
        constraint's region is refused by the table, which names the first tick)."""
        ok = np.isfinite(self.Mbar).all(axis=(1, 2))
        for a in (self.W, self.W_std):
            if a is not None:
                ok &= np.isfinite(a).all(axis=(1, 2))
        if ok.all():
            return self
        pick = (lambda a: None if a is None else a[ok])
        return AlongTrajectory(self.t[ok], self.config[ok], self.Mbar[ok], pick(self.W), pick(self.W_std))

    @property
    def diagonal(self) -> np.ndarray:
        """(S, m): Mbar_jj(t)."""
        return np.einsum("sjj->sj", self.Mbar)


def sample_ticks(n_ticks: int, limit: int = MAX_SAMPLES) -> np.ndarray:
    """Evenly spaced tick indices: every tick up to ``limit``, else a stride, plus the last."""
    stride = max(1, -(-(n_ticks - 1) // max(limit - 1, 1)))
    return np.unique(np.r_[np.arange(0, n_ticks, stride), n_ticks - 1])


def _mapped(f: ca.Function, args: list[np.ndarray]) -> list[np.ndarray]:
    """f over S samples (rows of each arg): one casadi map, outputs as (S, rows, cols)."""
    S = args[0].shape[0]
    outs = f.map(S)(*[a.T for a in args])
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    res = []
    for i, o in enumerate(outs):
        r, c = f.size_out(i)
        res.append(np.asarray(o.full()).reshape(r, S, c).transpose(1, 0, 2))
    return res


def along_trajectory(spec, cm, reg=None, regressors: bool = False) -> AlongTrajectory:
    """Mbar (and, with ``regressors``, the reduced regressors) at sampled ticks of the
    desired trajectory; the configurations come from the constraint form's own
    ``desired_configurations`` (Newton continuation on a surface, with its checks)."""
    tr = spec.trajectory
    ticks = sample_ticks(tr.n_ticks)
    t = ticks * float(tr.dt)
    desired = trajectory_function(spec)
    q2d, dq2d, ddq2d, _ = _mapped(desired, [t[:, None]])
    q2d, dq2d, ddq2d = (x[:, :, 0] for x in (q2d, dq2d, ddq2d))
    config = np.asarray(cm.ck.desired_configurations(t, q2d), dtype=float)
    (Mbar,) = _mapped(ca.Function("Mbar", [cm.config], [cm.Mbar]), [config])
    W = W_std = None
    if regressors:
        E = cm.E
        outs = [ca.horzcat(ca.mtimes(E.T, reg.w1), reg.w2),
                ca.mtimes(E.T, cm.w1_std) + cm.w2_std]
        f = ca.Function("W", [cm.config, cm.dq2, cm.v, cm.u], outs)
        W, W_std = _mapped(f, [config, dq2d, dq2d, ddq2d])
    return AlongTrajectory(t, config, Mbar, W, W_std).finite()
