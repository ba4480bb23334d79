"""From tick k to tick k+1 under the zero-order hold: the torque tau_k drives a classical
RK4 step of the plant (q2, dq2), and the estimate is integrated over the tick with the held
rate, theta_{k+1} = theta_k + h dtheta_k (what a digital controller running the
adaptation law at the control period does)."""
from __future__ import annotations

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


def hold_step(k, plant, tick, q2, dq2, est, z, h, diag):
    """(q2, dq2, estimate, z) at tick k+1, with tick k's torque and the rates of the
    estimate and of the integral force state held (z_{k+1} = z_k + h dz_k, docs/theory.md
    section 9.3)."""
    def accel(q2s, dq2s):
        try:
            return plant.evaluate(q2s, dq2s, tick.tau).ddq2
        except PlantError as exc:
            raise diag.plant(k, exc, q2s, " (during the RK4 step to the next tick)")

    q2, dq2 = rk4(accel, q2, dq2, tick.plant.ddq2, h)
    est = est + h * tick.dest
    z = z + h * tick.dz
    if not (np.isfinite(q2).all() and np.isfinite(dq2).all()):
        raise diag.failure(k + 1, first_bad(q2, dq2, diag.independent), "not a number after the RK4 step")
    return q2, dq2, est, z
