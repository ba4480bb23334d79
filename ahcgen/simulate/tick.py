"""One control tick: the controller evaluated on the sampled state, with the force loop
closed (docs/theory.md section 6).

tau is affine in the measured lambda, with slope [Kf - I; -E'(Kf - I)], and X' times that
slope vanishes, so ddq2 of (2.6) does not depend on lambda.  ``algebraic`` (the paper's
continuous-time loop) evaluates the controller at lambda = lambda_d, gets tau^0 and from
it the plant's force lambda^0 of (2.5); the loop closes at

    lambda = lambda_d + Kf^-1 (lambda^0 - lambda_d)

and the controller is evaluated again at that lambda for the torque actually applied.
``delayed`` feeds back the force sampled at the previous tick instead; the force error
then obeys e_k = (I - Kf) e_{k-1} + ..., unstable once an eigenvalue of Kf exceeds 2.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .plant import PlantError, PlantState


@dataclass
class Tick:
    """What tick k computed: the plant at the sampled state, the torque applied and the
    estimate's rate (both held over the tick), and the force fed back."""

    X: np.ndarray  # (n, m) of the sampled state
    plant: PlantState  # its ddq2 is the RK4 step's first stage
    tau: np.ndarray
    dest: np.ndarray  # d theta_hat / dt
    dz: np.ndarray  # d z / dt of the integral force law (empty for the paper law)
    lam: np.ndarray  # the force the controller was given
    lam_plant: np.ndarray  # the plant's force under tau


def control_tick(k, q2, dq2, des, est, z, lam_prev, ctrl, plant, algebraic: bool, Kf_inv, diag) -> Tick:
    """Tick k at the sampled state (q2, dq2) with desired ``des`` = (q2d, dq2d, ddq2d,
    lambda_d); ``lam_prev`` is the force of the previous tick (delayed feedback)."""
    try:
        con = plant.constraint(q2, dq2)
    except PlantError as exc:
        raise diag.plant(k, exc, q2)
    q, dq, _, _, X = con
    try:
        if algebraic:
            st, tau0, tau, dest, dz, lam, lam_plant = _algebraic(k, q, dq, q2, dq2, des, est, z, ctrl, plant, con,
                                                                 Kf_inv)
            if np.abs(X.T @ (tau - tau0)).max() > 1e-9 * (1 + np.abs(tau).max()):
                raise diag.failure(k, "X' tau", "the controller's torque is not affine in lambda with "
                                                "X' (d tau / d lambda) = 0 as docs/theory.md section 6 requires")
        else:
            tau, dest, dz = ctrl.step(k, q, dq, lam_prev, des, est, z)
            st = plant.evaluate(q2, dq2, tau, check_condition=True, con=con)
            lam = lam_plant = st.lam
    except PlantError as exc:
        raise diag.plant(k, exc, q2)
    except (ValueError, ArithmeticError) as exc:
        raise diag.at(k, f"{ctrl.kind} controller", f"{type(exc).__name__}: {exc}", q2)
    return Tick(X, st, tau, dest, dz, lam, lam_plant)


def _algebraic(k, q, dq, q2, dq2, des, est, z, ctrl, plant, con, Kf_inv):
    """The controller at lambda_d (tau0), the plant's force under tau0, the loop closed
    algebraically, and the controller at the closed-loop force."""
    lam_d = des[3]
    tau0, _, _ = ctrl.step(k, q, dq, lam_d, des, est, z)
    st = plant.evaluate(q2, dq2, tau0, check_condition=True, con=con)
    lam = lam_d + Kf_inv @ (st.lam - lam_d)
    tau, dest, dz = ctrl.step(k, q, dq, lam, des, est, z)
    lam_plant = plant.measured(q, st.lam_joint - (tau - tau0)[plant.dep])  # the plant's force under tau
    return st, tau0, tau, dest, dz, lam, lam_plant
