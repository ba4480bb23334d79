"""One interface to the three generated controllers: ``step``, the desired trajectory at a
tick, the true and initial estimates, and the Lyapunov function V of the run."""
from __future__ import annotations

import numpy as np

from ahcgen.controllers import BY_CLI_NAME
from ahcgen.errors import InputError


class ControllerAdapter:
    """Controller adapter: one ``step(k, q, dq, lam, des, est)`` for all three kinds."""

    def __init__(self, pkg, opts):
        md = pkg.model
        self.md = md
        self.kind = opts.controller
        self.defn = BY_CLI_NAME[opts.controller]
        self.ctrl = _make_controller(pkg, opts, self.defn)
        self.table = self.ctrl.table if self.defn.uses_table else None
        self.n = md.N_JOINTS
        self.dt = float(self.table.dt) if self.table is not None else float(md.DT)
        pi = np.asarray(md.PI_NOMINAL, dtype=float)
        # joint friction and rotor inertia (docs/theory.md section 10): scaled like pi
        fric = md.FRICTION_NOMINAL if getattr(md, "FRICTION_COLUMNS", ()) else None
        self.block = 10 if fric is None else 13
        if self.defn.estimate_is_matrix:
            true = pi if fric is None else np.hstack([pi.reshape(self.n, 10), fric]).ravel()
            self.true = true.copy()
            self.initial = opts.param_scale * true
        elif fric is None:
            self.true = np.concatenate(md.theta_from_pi(pi))
            self.initial = np.concatenate(md.theta_from_pi(opts.param_scale * pi))
        else:
            self.true = np.concatenate(md.theta_from_pi(pi, fric))
            self.initial = np.concatenate(md.theta_from_pi(opts.param_scale * pi, opts.param_scale * fric))
        blocks = [np.linalg.inv(b) for b in np.asarray(self.ctrl.Gamma_inv)]
        self.Gamma = _block_diag(blocks)
        self.Kf = np.atleast_2d(np.asarray(self.ctrl.Kf, dtype=float))
        self.kr = float(self.ctrl.kr)
        self.Kp = np.asarray(self.ctrl.Kp, dtype=float) if hasattr(self.ctrl, "Kp") else None
        # the integral force law (docs/theory.md section 9.3): step takes z and returns dz
        self.force_law = getattr(md, "FORCE_LAW", "paper")
        self.integral = self.force_law == "integral"
        self.nz = md.N_JOINTS - md.N_INDEPENDENT if self.integral else 0

    def initial_force_state(self) -> np.ndarray:
        """z at t = 0: no accumulated force error."""
        return np.zeros(self.nz)

    def desired(self, k: int):
        if self.table is not None:
            return tuple(np.array(x) for x in self.table.row(k)[:4])
        return self.md.desired(k * self.dt)

    def step(self, k, q, dq, lam, des, est, z):
        """(tau, the estimate's rate, z's rate); z and its rate are empty for the paper law."""
        if self.defn.estimate_is_matrix:
            est = est.reshape(self.n, self.block)
        extra = (z,) if self.integral else ()
        if self.defn.uses_table:
            out = self.ctrl.step(k, q, dq, lam, est, *extra)
        else:
            out = self.ctrl.step(q, dq, lam, *des[:3], des[3], est, *extra)
        dz = np.asarray(out[2], dtype=float) if self.integral else np.zeros(0)
        return np.asarray(out[0], dtype=float), np.asarray(out[1], dtype=float).reshape(-1), dz

    def V(self, Mbar, q2t, dq2t, est):
        s = dq2t + self.kr * q2t
        pt = est - self.true
        v = 0.5 * s @ Mbar @ s + 0.5 * pt @ self.Gamma @ pt
        if self.Kp is not None:
            v += 0.5 * q2t @ self.Kp @ q2t
        return float(v)


def _make_controller(pkg, opts, defn):
    """The generated controller of ``opts.controller`` (its class from the registry) with
    the options' gains (those its constructor takes)."""
    import inspect

    gains = dict(opts.gains)
    if opts.kf is not None:
        gains["Kf"] = opts.kf
    cls = getattr(pkg, defn.class_name)
    accepted = inspect.signature(cls).parameters
    gains = {k: v for k, v in gains.items() if k in accepted}
    try:
        return cls(backend=opts.backend, **gains)
    except (ValueError, TypeError) as exc:
        raise InputError(pkg.model.NAME, "gains", str(exc)) from None


def _block_diag(blocks):
    size = sum(b.shape[0] for b in blocks)
    out = np.zeros((size, size))
    i = 0
    for b in blocks:
        out[i:i + b.shape[0], i:i + b.shape[0]] = b
        i += b.shape[0]
    return out


__all__ = ["ControllerAdapter"]
