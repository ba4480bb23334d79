"""The closed loop on the MuJoCo plant (``ahcgen simulate --plant mujoco``; the plant and its
start: ahcgen/simulate/mujoco_plant.py).

The loop, per control tick k (period h = the trajectory's dt, or the table's):

1. the state q, dq is read from MuJoCo as it is (q is *not* projected on the surface: the
   soft contact lets the point sink in, and |phi(q)| is recorded);
2. the contact force is sensed at the tick: ``mj_forward`` under the torque still held from
   tick k-1, the normal forces of the tool's contacts with the surface geoms, turned into
   f (the multiplier of phi, newtons for a unit gradient) by ``f = (N'N)^-1 N' F``,
   N = grad phi at the contact point, F the normal contact force on the tool; 0 when not
   touching.  Optional Gaussian noise (``--force-noise`` sigma, seeded by ``--seed``);
   ``--force-feedback delayed`` gives the controller the measurement of tick k-1;
3. the controller's torque is held over ``substeps`` MuJoCo steps of h / substeps
   (``implicitfast``), the estimate integrated with the held rate as on the rigid plant.

The recorded force ``lam`` is the true (noise-free) contact force at the tick; the force
error of the summary is that against f_d, in newtons.  V is evaluated with MuJoCo's M(q) at
the measured q; the paper's theorems are for the rigid plant, so V is reported, not claimed
monotone.
"""
from __future__ import annotations

import time

import numpy as np

from ahcgen.errors import InputError

from .adapter import ControllerAdapter
from .failures import Diagnosis, SimulationFailure, check_limits
from .identifiable import identifiable_basis
from .mujoco_plant import TOOL_RADIUS, MujocoPlant, start_state, surfaces_of
from .ordering import robot_order_X
from .recorder import Recorder, Result, Row, series_names
from .setup import tick_count
from .summary import summarize


def simulate_mujoco(spec, pkg, opts, csv_path=None, progress: bool | None = None, identifiable: bool = True):
    """The closed loop on the MuJoCo plant; a Result, or SimulationFailure with the partial
    Result (the same contract as ``run.simulate``)."""
    from .run import _progress_bar  # run imports this module when asked for the MuJoCo plant


    opts.validate(spec.source)
    surfaces_of(spec)
    loop = _MujocoLoop(spec, pkg, opts, csv_path, identifiable)
    ctrl, plant = loop.ctrl, loop.plant
    est = ctrl.initial.copy()
    z = ctrl.initial_force_state()
    tau = np.zeros(pkg.model.N_JOINTS)  # nothing applied before t = 0
    bar = _progress_bar(loop.K, f"{spec.name} {opts.controller} mujoco", progress)
    err_state = np.seterr(invalid="ignore", divide="ignore", over="ignore")
    plant.capture_warnings(True)
    try:
        for k in range(loop.K + 1):
            tau, dest, dz = loop.tick(k, tau, est, z)
            if k == loop.K:
                break
            why = plant.advance(tau)
            if why is not None:
                raise loop.diag.failure(k + 1, "MuJoCo", why)
            est = est + loop.dt * dest
            z = z + loop.dt * dz  # docs/theory.md section 9.3
            if bar is not None:
                bar.update(1)
    except SimulationFailure as exc:
        exc.result = loop.result(complete=False)
        raise
    finally:
        plant.capture_warnings(False)
        np.seterr(**err_state)
        if bar is not None:
            bar.close()
        loop.rec.close()
    return loop.result(complete=True)


class _MujocoLoop:
    """What one MuJoCo closed loop holds: the controller, the plant started on the
    trajectory, the recorder, the sensed force's feedback path, and the contact flags."""

    def __init__(self, spec, pkg, opts, csv_path, identifiable: bool):

        self.spec, self.opts, self.md = spec, opts, pkg.model
        setup0 = time.perf_counter()
        self.ctrl = ctrl = ControllerAdapter(pkg, opts)  # the C backend compiles here on its first use
        self.setup = time.perf_counter() - setup0
        self.wall0 = time.perf_counter()
        self.dt = ctrl.dt
        self.K = tick_count(spec, opts, self.dt, ctrl.table)
        self.names = series_names(self.md, opts.controller, ctrl.true)
        self.basis = identifiable_basis(pkg, spec, opts.controller) if identifiable else None
        self.diag = Diagnosis(spec, self.names["independent"], self.dt)
        des = ctrl.desired(0)
        try:
            q0, dq0 = start_state(self.md, des, opts.initial_error, spec.contact.stiffness)
        except (ValueError, ArithmeticError) as exc:
            raise InputError(spec.source, "--initial-error",
                             f"the start configuration cannot be projected on the surface: {exc}") from None
        self.plant = MujocoPlant(spec, self.md, self.dt, opts.substeps, q0)
        self.plant.reset(q0, dq0)
        self.rec = Recorder(self.names, self.basis, ctrl.Gamma, ctrl.true, self.dt, csv_path)
        self.touching, self.fed = [], []
        self.ind = list(self.md.INDEPENDENT)
        self.rng = np.random.default_rng(opts.seed)
        self.delayed = opts.force_feedback == "delayed"
        self.lam_scale = 1.0 + float(np.abs(des[3]).max(initial=0.0))
        self.true_scale = 1.0 + float(np.abs(ctrl.true).max(initial=0.0))
        self.prev_meas = None

    def fed_force(self, f):
        """The force the controller is given: the sensed f, with noise, one tick late when
        the feedback is delayed."""
        opts = self.opts
        meas = f + opts.force_noise * self.rng.standard_normal(f.shape) if opts.force_noise > 0 else f.copy()
        lam = self.prev_meas if (self.delayed and self.prev_meas is not None) else meas
        self.prev_meas = meas
        return lam

    def tick(self, k, tau, est, z):
        """Sense, step the controller, record tick k, check the limits; (tau, dest, dz)."""

        ctrl, md, ind, opts = self.ctrl, self.md, self.ind, self.opts
        des = ctrl.desired(k)
        q, dq = self.plant.state()
        f, touch, M = self.plant.sense(tau)
        lam = self.fed_force(f)
        try:
            tau, dest, dz = ctrl.step(k, q, dq, lam, des, est, z)
            X = robot_order_X(md, q)  # robot order, like M and qvel
            phi = float(np.abs(md.phi(q)).max())
        except (ValueError, ArithmeticError) as exc:
            raise self.diag.at(k, f"{opts.controller} controller", f"{type(exc).__name__}: {exc}", q[ind])
        q2d, dq2d, _, lam_d = des
        q2t, dq2t = q[ind] - q2d, dq[ind] - dq2d
        perr = est - ctrl.true
        basis = self.basis
        row = Row(k=k, t=k * self.dt, q2t=q2t, dq2t=dq2t, lam=f, lam_d=np.array(lam_d, dtype=float), tau=tau,
                  est=est.copy(), V=ctrl.V(X.T @ M @ X, q2t, dq2t, est), perr_vec=perr,
                  perr=float(np.linalg.norm(perr)),
                  perr_id=float(np.linalg.norm(basis.T @ perr)) if basis is not None else np.nan,
                  residual=np.nan, loop=float(np.abs(lam - f).max()), sX=X @ (dq2t + ctrl.kr * q2t),
                  dest=dest, q=q, phi=phi, dq=dq)
        self.rec.record(row)
        self.touching.append(touch)
        self.fed.append(np.array(lam, dtype=float))
        check_limits(k, self.diag, q[ind], q2t, dq[ind], f - row.lam_d, tau, perr, row.V, self.names,
                     self.lam_scale, self.true_scale)
        return tau, dest, dz

    def result(self, complete: bool):
        """The Result so far: simulate's summary, the soft contact's, the contact flags."""

        arrays = self.rec.arrays()
        opts, spec, dt = self.opts, self.spec, self.dt
        summary = summarize(arrays, opts, spec, self.ctrl.Kf, dt, self.basis, time.perf_counter() - self.wall0,
                            complete, setup=self.setup)
        summary |= _mujoco_summary(arrays, np.array(self.touching, dtype=bool), self.plant, opts, spec, dt)
        if "V" in summary:
            summary["V"]["claimed_non_increasing"] = False  # the theorems are for the rigid plant
        arrays["touching"] = np.array(self.touching, dtype=bool)
        arrays["lam_fed"] = np.array(self.fed)
        return Result(summary, arrays, self.names)


def _mujoco_summary(a, touching, plant, opts, spec, dt) -> dict:
    """What only the soft contact has: the contact's parameters, the penetration against
    f/k, the ticks without contact (lift-off), the force error's steady bias."""
    c = spec.contact
    out = {"plant": "mujoco",
           "force_feedback": "delayed" if opts.force_feedback == "delayed" else "sampled"}
    info = {"stiffness": float(c.stiffness), "damping_ratio": float(c.damping_ratio),
            "friction": float(c.friction), "substeps": plant.substeps, "timestep": plant.timestep,
            "tool_radius": TOOL_RADIUS, "force_noise": float(opts.force_noise), "seed": int(opts.seed)}
    t = a["t"]
    N = len(t)
    if N == 0:
        return out | {"mujoco": info}
    f = a["lam"].reshape(N, -1)
    fd = a["lam_d"].reshape(N, -1)
    tail = t >= 0.8 * t[-1]
    lost = ~touching[:N]
    pen = np.asarray([float(-np.min(plant.md.phi(q))) for q in a["q"][tail]])
    info |= {
        "liftoff_ticks": int(lost.sum()),
        "liftoff_ticks_after_0.2s": int((lost & (t > 0.2)).sum()),
        "contact_lost_s": float(lost.sum() * dt),
        "liftoff_first_t": float(t[lost][0]) if lost.any() else None,
        "liftoff_last_t": float(t[lost][-1]) if lost.any() else None,
        "force_steady_mean_error": (f[tail] - fd[tail]).mean(axis=0).tolist(),
        "penetration_steady_mean": float(pen.mean()),
        "penetration_f_over_k": float(np.abs(f[tail]).mean() / c.stiffness),
        "penetration_fd_over_k": float(np.abs(fd[tail]).mean() / c.stiffness),
        "force_measurement_error_max": float(a["loop"].max()),
    }
    out["contact_lost_s"] = info["contact_lost_s"]
    return out | {"mujoco": info}


__all__ = ["simulate_mujoco"]
