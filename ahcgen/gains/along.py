"""The reduced model evaluated numerically along the desired trajectory, at build time:
Mbar (2.6) at the desired configurations, and the reduced regressors at the desired state
(v = dq2d, u = ddq2d, as the table of (3.11)-(3.13)).  docs/gains.md, "Where the model is
evaluated".

The desired configurations of every tick (``desired_path``: on a surface a Newton
continuation, one solve per tick) are computed once per loaded robot and read by every
consumer at build time: the joint-limit check, the automatic gains, the sampled-loop
check, the force law's design and the table (docs/performance.md, "Build time and
memory")."""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError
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
    #: (S, n-m): the desired force lambda_d at the samples
    lam_d: np.ndarray | None = None

    def finite(self, regressors: bool = True) -> "AlongTrajectory":
        """Only the samples where every quantity is finite (a trajectory that leaves the
        constraint's region is refused by the table, which names the first tick); with
        ``regressors=False`` W and W_std are dropped first (Mbar alone decides)."""
        if not regressors and (self.W is not None or self.W_std is not None):
            return AlongTrajectory(self.t, self.config, self.Mbar, None, None, self.lam_d).finite()
        ok = np.isfinite(self.Mbar).all(axis=(1, 2))
        for a in (self.W, self.W_std):
            if a is not None:
                ok &= np.isfinite(a).all(axis=(1, 2))
        if ok.all():
            return self
        pick = (lambda a: None if a is None else a[ok])
        return AlongTrajectory(self.t[ok], self.config[ok], self.Mbar[ok], pick(self.W), pick(self.W_std),
                               pick(self.lam_d))

    @property
    def diagonal(self) -> np.ndarray:
        """(S, m): Mbar_jj(t)."""
        return np.einsum("sjj->sj", self.Mbar)


#: Mbar's smallest eigenvalue must exceed this fraction of its largest at every sample
MIN_INERTIA_RATIO = 1e-12


def check_inertia(spec, along: AlongTrajectory) -> None:
    """Mbar (2.6) positive definite at every (finite) sample: InputError naming the time and
    the independent joint with the largest share of the null direction, instead of a
    singular-matrix traceback in the gains (a URDF joint that moves no mass there)."""
    if len(along.t) == 0:
        return
    M = 0.5 * (along.Mbar + along.Mbar.transpose(0, 2, 1))
    w, V = np.linalg.eigh(M)
    bad = ~(w[:, 0] > MIN_INERTIA_RATIO * np.maximum(w[:, -1], 0.0)) | ~(w[:, -1] > 0)
    if bad.any():
        k = int(np.argmax(bad))
        j = int(np.argmax(np.abs(V[k, :, 0])))
        name = spec.joint_names[spec.constraint.independent[j]]
        raise InputError(spec.source, "trajectory.q2d",
                         f"the reduced inertia Mbar (2.6) is singular at t = {along.t[k]:.6g} s (joint {name} "
                         f"moves no mass there: smallest eigenvalue {w[k, 0]:.3g}); the controllers cannot act on it")


def sample_ticks(n_ticks: int, limit: int = MAX_SAMPLES) -> np.ndarray:
    """Evenly spaced tick indices: every tick up to ``limit``, else a stride, plus the last."""
    stride = max(1, -(-(n_ticks - 1) // max(limit - 1, 1)))
    return np.unique(np.r_[np.arange(0, n_ticks, stride), n_ticks - 1])


def _mapped(f: ca.Function, args: list[np.ndarray], outputs=None) -> list[np.ndarray]:
    """f over S samples (rows of each arg): one casadi map, outputs as (S, rows, cols)
    (only those numbered in ``outputs``, default all)."""
    S = args[0].shape[0]
    outs = f.map(S)(*[a.T for a in args])
    outs = outs if isinstance(outs, (list, tuple)) else [outs]
    res = []
    for i, o in enumerate(outs):
        if outputs is not None and i not in outputs:
            continue
        r, c = f.size_out(i)
        res.append(np.asarray(o.full()).reshape(r, S, c).transpose(1, 0, 2))
    return res


@dataclass(frozen=True, eq=False)  # compared by identity (it holds an array)
class DesiredPath:
    """The desired motion at every tick t_k = k dt, computed once per robot and read by every
    consumer at build time (the table, ``gains: auto``, the sampled-loop check, the force
    law's design, the joint-limit check): the configuration on the constraint (N x
    len(config)), and q2d, dq2d, ddq2d (N x m), lam_d (N x (n-m)).  Its producer is the
    constraint form's ``desired_configurations`` along the closed-form q2d(t), or, for a
    task trajectory, the task's off-line solution (ahcgen/motion)."""

    config: np.ndarray
    #: (smallest singular value of J1, its time) along the path; None for a form without J1
    conditioning: tuple[float, float] | None = None
    q2d: np.ndarray | None = None
    dq2d: np.ndarray | None = None
    ddq2d: np.ndarray | None = None
    lam_d: np.ndarray | None = None
    #: a task trajectory: (N, n) q, dq, ddq in robot order (None otherwise)
    q: np.ndarray | None = None
    dq: np.ndarray | None = None
    ddq: np.ndarray | None = None

    def desired(self, ticks) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(q2d, dq2d, ddq2d, lam_d) at the ticks."""
        return self.q2d[ticks], self.dq2d[ticks], self.ddq2d[ticks], self.lam_d[ticks]


#: id(spec) -> (weak reference to the spec, its DesiredPath); an entry leaves with its spec
_PATHS: dict[int, tuple[weakref.ref, DesiredPath]] = {}


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=float)
    a.flags.writeable = False
    return a


def _task_path(form, t: np.ndarray) -> DesiredPath:
    """The DesiredPath of a task trajectory: the solution of spec.motion (motion/resolve.py)."""
    spec = form.spec
    sol = spec.motion.solution
    ind = list(spec.constraint.independent)
    (lam_d,) = _mapped(lambda_function(spec), [t[:, None]])
    cond = None
    if hasattr(form, "J1"):
        from ..motion import conditioning

        J = conditioning.jacobians(form, sol.q)
        c = conditioning.along(J, spec.constraint.dependent, t)
        cond = (c.smallest, c.smallest_t)
    return DesiredPath(_frozen(sol.q), cond, _frozen(sol.q[:, ind]), _frozen(sol.dq[:, ind]),
                       _frozen(sol.ddq[:, ind]), _frozen(lam_d[:, :, 0]), sol.q, sol.dq, sol.ddq)


def lambda_function(spec) -> ca.Function:
    """t -> lambda_d(t) alone (a task trajectory has no closed-form q2d)."""
    from ..functions import to_casadi
    from ..description.schema import T

    t = ca.SX.sym("t")
    return ca.Function("lambda_d", [t], [ca.vertcat(*[to_casadi(e, {T: t}) for e in spec.trajectory.lambda_d])])


def desired_path(form) -> DesiredPath:
    """The desired motion of every tick for ``form`` (a ConstraintForm), computed once per
    loaded robot (``form.spec``, by identity: the joint-limit check's form and the
    derivation's share it) and then read from memory.  Raises the form's InputError (naming
    the time) where the trajectory leaves the constraint."""
    spec = form.spec
    hit = _PATHS.get(id(spec))
    if hit is not None and hit[0]() is spec:
        path = hit[1]
    else:
        tr = spec.trajectory
        t = np.arange(tr.n_ticks, dtype=float) * float(tr.dt)
        if getattr(spec, "motion", None) is not None:
            path = _task_path(form, t)
        else:
            q2d, dq2d, ddq2d, lam_d = (x[:, :, 0] for x in _mapped(trajectory_function(spec), [t[:, None]]))
            config = _frozen(form.desired_configurations(t, q2d))
            path = DesiredPath(config, form.conditioning(), _frozen(q2d), _frozen(dq2d), _frozen(ddq2d),
                               _frozen(lam_d))
        key = id(spec)
        _PATHS[key] = (weakref.ref(spec), path)
        weakref.finalize(spec, _PATHS.pop, key, None)
    if path.conditioning is not None:  # the form's own report of the whole path (the build prints it)
        form.__dict__["smallest_singular_value"] = path.conditioning
    return path


def along_trajectory(spec, cm, reg=None, regressors: bool = False, path: DesiredPath | None = None,
                     finite: bool = True) -> AlongTrajectory:
    """Mbar (and, with ``regressors``, the reduced regressors) at sampled ticks of the
    desired trajectory; the configurations are the shared ``desired_path`` (Newton
    continuation on a surface, with its checks) at those ticks.  ``finite=False``: every
    sample, for consumers that pick their own finite ones (AlongTrajectory.finite)."""
    tr = spec.trajectory
    ticks = sample_ticks(tr.n_ticks)
    t = ticks * float(tr.dt)
    path = path or desired_path(cm.ck)
    q2d, dq2d, ddq2d, lam_d = (np.ascontiguousarray(x) for x in path.desired(ticks))
    config = path.config[ticks]
    (Mbar,) = _mapped(ca.Function("Mbar", [cm.config], [cm.Mbar]), [config])
    W = W_std = None
    if regressors:
        E = cm.E
        outs = [ca.horzcat(ca.mtimes(E.T, reg.w1), reg.w2),
                ca.mtimes(E.T, cm.w1_std) + cm.w2_std]
        f = ca.Function("W", [cm.config, cm.dq2, cm.v, cm.u], outs)
        W, W_std = _mapped(f, [config, dq2d, dq2d, ddq2d])
    along = AlongTrajectory(t, config, Mbar, W, W_std, lam_d)
    return along.finite() if finite else along
