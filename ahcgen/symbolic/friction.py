"""Joint friction and rotor inertia as regressor columns (docs/theory.md
section 10).

The joint-space model gains per-joint terms beside the rigid body dynamics (2.3):

    M ddq + C dq + G + Ia ddq + Fv dq + Fc sgn(dq) = tau + A' lambda

Ia, Fv, Fc are diagonal (one armature, viscous and Coulomb coefficient per joint), so they
are linear in their own parameters: joint j's column of each kind is the unit vector e_j
times a_j (armature), v_j (viscous) or sgn(dq_j) (Coulomb).  In the Slotine-Li regressors
w(q2, dq2, v, u) of (3.1)-(3.3) the velocity slot is the reference velocity v (as C v) and
the acceleration slot the reference acceleration (X u + Xdot v), but Coulomb friction reads
the measured velocity dq = X dq2: with v = dq2, u = ddq2 the columns times the true
coefficients are the model's terms exactly.  sgn may be smoothed to tanh(dq / eps)
(robot.yaml ``friction.coulomb_smoothing``); the plant of ``ahcgen simulate`` uses the
same law.

Only the (joint, kind) pairs of ``RobotSpec.friction_columns()`` get columns: a robot
without friction derives exactly the rigid model.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..description.schema import RobotSpec
from ..functions import _sign

VISCOUS, COULOMB, ARMATURE = 0, 1, 2  # FRICTION_KINDS order, the columns of FRICTION_NOMINAL


def coulomb_law(x, eps: float):
    """sgn(x) (exact; 0 at rest) or tanh(x / eps) when eps > 0."""
    return ca.tanh(x / eps) if eps > 0 else _sign(x)


def coulomb_law_numeric(x: np.ndarray, eps: float) -> np.ndarray:
    """The same in numpy (the simulated plant)."""
    return np.tanh(x / eps) if eps > 0 else np.sign(x)


def regressor(spec: RobotSpec, dq, v, a) -> ca.SX:
    """(n, nf) columns in robot order, one per ``spec.friction_columns()`` entry: e_j times
    v_j (viscous), coulomb(dq_j) (Coulomb) or a_j (armature)."""
    n, eps = spec.n, spec.friction.coulomb_smoothing
    cols = []
    for j, kind in spec.friction_columns():
        x = (v[j], coulomb_law(dq[j], eps), a[j])[kind]
        col = ca.SX.zeros(n)
        col[j] = x
        cols.append(col)
    return ca.horzcat(*cols) if cols else ca.SX.zeros(n, 0)


def nominal(spec: RobotSpec) -> np.ndarray:
    """(nf,) the nominal coefficients of the columns of :func:`regressor`."""
    f = spec.friction_nominal()
    return np.array([f[j, k] for j, k in spec.friction_columns()], dtype=float)


def select(spec: RobotSpec, friction) -> np.ndarray:
    """(nf,) the coefficients of the columns from a full (n, 3) friction table."""
    f = np.asarray(friction, dtype=float).reshape(spec.n, 3)
    return np.array([f[j, k] for j, k in spec.friction_columns()], dtype=float)


def has_armature(spec: RobotSpec) -> bool:
    return any(j.armature != 0.0 for j in spec.joints)


def armature(spec: RobotSpec) -> ca.SX:
    """(n,) nominal rotor inertias (robot order), the diagonal added to M."""
    return ca.SX(ca.DM([j.armature for j in spec.joints]))




def parameters(spec: RobotSpec, pi=None, friction=None) -> np.ndarray:
    """(10n + nf,) the standard parameters the columns of w1_std, w2_std multiply: pi, then
    the friction coefficients of the columns (defaults: the nominal values)."""
    pi = spec.pi_nominal() if pi is None else np.asarray(pi, dtype=float).ravel()
    f = nominal(spec) if friction is None else select(spec, friction)
    return np.concatenate([pi, f])


def link_block(spec: RobotSpec) -> int:
    """Columns of the Newton-Euler estimate m_hat: 10 (Pinocchio's per-link parameters), or
    13 with per joint [viscous, coulomb, armature] appended when the robot has friction."""
    return 13 if spec.friction_columns() else 10


def m_hat_nominal(spec: RobotSpec, pi=None, friction=None) -> np.ndarray:
    """(n, link_block) the Newton-Euler estimate of pi (and friction (n, 3))."""
    pi = spec.pi_nominal() if pi is None else np.asarray(pi, dtype=float).ravel()
    rows = pi.reshape(spec.n, 10)
    if link_block(spec) == 10:
        return rows
    f = spec.friction_nominal() if friction is None else np.asarray(friction, dtype=float).reshape(spec.n, 3)
    return np.hstack([rows, f])


__all__ = ["VISCOUS", "COULOMB", "ARMATURE", "coulomb_law", "coulomb_law_numeric", "regressor",
           "nominal", "select", "has_armature", "armature", "parameters", "link_block", "m_hat_nominal"]
