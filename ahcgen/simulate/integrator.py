"""From tick k to tick k+1 under the zero-order hold: the torque tau_k drives a classical
RK4 step of the plant (q2, dq2), and the estimate is integrated over the tick with the held
rate, theta_{k+1} = theta_k + h dtheta_k (what a digital controller running the
adaptation law at the control period does).

A plant with joint friction faster than the tick (``Plant.damping_rate``: a URDF's damping
on a light wrist joint can damp it in a few microseconds) takes that tick in several RK4
steps of h / k, the torque held, so that each step times the rate is at most RK4_DAMPING:
RK4 with a step beyond 2.79 / rate diverges on the friction alone, which the real plant
does not.  Without friction, or with slow friction, a tick is one step as before."""
from __future__ import annotations

import math

import numpy as np

from .failures import first_bad
from .plant import PlantError


def rk4(accel, q2, dq2, a1, h):
    """One classical RK4 step of (q2, dq2)' = (dq2, accel(q2, dq2)); ``a1`` is accel at
    the start (already known from the tick)."""
    k1q, k1v = dq2, a1
    k2q, k2v = dq2 + 0.5 * h * k1v, accel(q2 + 0.5 * h * k1q, dq2 + 0.5 * h * k1v)
    k3q, k3v = dq2 + 0.5 * h * k2v, accel(q2 + 0.5 * h * k2q, dq2 + 0.5 * h * k2v)
    k4q, k4v = dq2 + h * k3v, accel(q2 + h * k3q, dq2 + h * k3v)
    return (q2 + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
            dq2 + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v))


#: the largest RK4 step times the plant's friction damping rate (RK4 is stable on the real
#: axis up to 2.79; at 1 the step's damping factor is within 1e-3 of exp(-1))
RK4_DAMPING = 1.0
#: the most RK4 steps in one tick
MAX_SUBSTEPS = 10000


def substeps(rate: float, h: float) -> int:
    """RK4 steps for one tick of length ``h`` under friction damping at ``rate`` (1/s)."""
    if not rate > 0.0 or not math.isfinite(rate):
        return 1
    return int(min(MAX_SUBSTEPS, max(1, math.ceil(h * rate / RK4_DAMPING))))


def hold_step(k, plant, tick, q2, dq2, est, z, h, diag):
    """(q2, dq2, estimate, z) at tick k+1, with tick k's torque and the rates of the
    estimate and of the integral force state held (z_{k+1} = z_k + h dz_k, docs/theory.md
    section 9.3)."""
    def accel(q2s, dq2s):
        try:
            return plant.evaluate(q2s, dq2s, tick.tau).ddq2
        except PlantError as exc:
            raise diag.plant(k, exc, q2s, " (during the RK4 step to the next tick)")

    steps = substeps(plant.damping_rate(tick.plant), h)
    q2, dq2 = rk4(accel, q2, dq2, tick.plant.ddq2, h / steps)
    for _ in range(steps - 1):
        q2, dq2 = rk4(accel, q2, dq2, accel(q2, dq2), h / steps)
    est = est + h * tick.dest
    z = z + h * tick.dz
    if not (np.isfinite(q2).all() and np.isfinite(dq2).all()):
        raise diag.failure(k + 1, first_bad(q2, dq2, diag.independent), "not a number after the RK4 step")
    return q2, dq2, est, z
