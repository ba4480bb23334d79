"""``ahcgen build``'s joint-limit check along the desired trajectory (docs/limits.md).

At every tick t_k = k dt of the desired trajectory: q2d from the trajectory, q1d from Omega
(2.1) or the surface's Newton continuation, dq = P [E dq2d; dq2d] and
ddq = P [E ddq2d + F dq2d; ddq2d] (2.2), and the torque the exact model needs for that motion
under the desired force, tau_d = M ddq + C dq + G - A' lambda_d (2.3), with Pinocchio's
rnea on the nominal parameters (A' lambda = P [lambda; -E' lambda], lambda = J1' f_d on a
surface).  Each is compared with the joints' position, velocity and effort limits.
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from ahcgen.description.limits import crossings, describe, units
from ahcgen.description.schema import RobotSpec
from ahcgen.errors import InputError


@dataclass(frozen=True)
class DesiredStates:
    """The full desired joint motion and torque along the trajectory, (ticks, n) each."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray


def desired_states(spec: RobotSpec) -> DesiredStates:
    """q, dq, ddq and tau_d (2.3) at every tick of the desired trajectory."""
    import casadi as ca
    import pinocchio as pin

    from ahcgen.description.pinocchio_model import to_pinocchio
    from ahcgen.gains.along import desired_path
    from ahcgen.symbolic.constraint import constraint_form

    tr, c = spec.trajectory, spec.constraint
    N, n = tr.n_ticks, spec.n
    dep, ind = list(c.dependent), list(c.independent)
    t = np.arange(N) * tr.dt
    form = constraint_form(spec)
    path = desired_path(form)  # InputError where the constraint fails; shared with the build
    config = path.config
    q2d, dq2d, ddq2d, lam_d = path.desired(slice(None))
    f = ca.Function("states", [form.config, form.dq2],
                    [form.q, ca.vec(form.E), ca.vec(form.F), ca.vec(form.force_map)]).map(N)
    qs, Es, Fs, maps = (np.asarray(x.full()) for x in f(config.T, dq2d.T))
    nd, m = len(dep), len(ind)
    model = to_pinocchio(spec)
    data = model.createData()
    q, dq, ddq, tau = (np.zeros((N, n)) for _ in range(4))
    for k in range(N):
        E = Es[:, k].reshape(nd, m, order="F")
        F = Fs[:, k].reshape(nd, m, order="F")
        lam = maps[:, k].reshape(nd, nd, order="F") @ lam_d[k]  # lambda = J1' f (surface)
        q[k] = qs[:, k]
        dq[k, ind], dq[k, dep] = dq2d[k], E @ dq2d[k]  # (2.2)
        ddq[k, ind], ddq[k, dep] = ddq2d[k], E @ ddq2d[k] + F @ dq2d[k]
        At_lam = np.zeros(n)
        At_lam[dep], At_lam[ind] = lam, -E.T @ lam  # A' = P [I; -E']
        tau[k] = pin.rnea(model, data, q[k], dq[k], ddq[k]) - At_lam  # (2.3)
    if not np.isfinite(tau).all():
        k = int(np.argmax(~np.isfinite(tau).all(axis=1)))
        raise InputError(spec.source, "trajectory", f"the desired joint torque is not finite at t = {t[k]:.6g} s")
    return DesiredStates(t, q, dq, ddq, tau)


def trajectory_crossings(spec: RobotSpec) -> list[dict]:
    """Every limit the desired trajectory crosses (description.limits.crossings)."""
    if not any(lim.any() for lim in spec.limits):
        return []
    d = desired_states(spec)
    return crossings(list(spec.joint_names), spec.limits, d.t, d.q, d.dq, d.tau)


def message(spec: RobotSpec, found: list[dict]) -> str:
    """One line: the earliest crossing, and how many more there are."""
    first = min(found, key=lambda c: (c["first_s"], spec.joint_names.index(c["joint"])))
    kind = spec.joints[spec.joint_names.index(first["joint"])].kind
    text = describe(first, units(kind)[first["kind"]])
    others = [c for c in found if c is not first]
    if others:
        text += f"; {len(others)} more: " + ", ".join(f"{c['joint']} {c['kind']}" for c in others[:4]) \
                + (", ..." if len(others) > 4 else "")
    return text


def enforce_trajectory_limits(spec: RobotSpec, allow: bool = False, warn=None) -> list[dict]:
    """InputError (exit 2) naming the first crossing; with ``allow``, a warning instead."""
    found = trajectory_crossings(spec)
    if not found:
        return found
    text = message(spec, found)
    if not allow:
        raise InputError(spec.source, "trajectory", f"{text}; pass --allow-limits to build anyway")
    (warn or _stderr)(f"{spec.source}: trajectory: {text} (building anyway: --allow-limits)")
    return found


def _stderr(text: str) -> None:
    print(f"ahcgen: warning: {text}", file=sys.stderr, flush=True)


__all__ = ["DesiredStates", "desired_states", "trajectory_crossings", "enforce_trajectory_limits", "message"]
