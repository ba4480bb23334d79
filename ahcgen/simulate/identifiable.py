"""The parameter directions a run can identify (the row space of the motion regressor)."""
from __future__ import annotations

from ahcgen.controllers import BY_CLI_NAME

import numpy as np

from .plant import Plant, PlantError


def identifiable_basis(pkg, spec, controller: str, samples: int | None = None, seed: int = 0):
    """Orthonormal basis (p x r) of the parameter directions the adaptation can see: the row
    space of the motion regressor over random constrained states near the trajectory.
    Lagrange / table: w = [E' w1, w2] (m x (p1+p2)); Newton-Euler: X' Y (m x 10n), Y
    Pinocchio's joint-torque regressor.  The adaptation only moves the estimate inside this
    space (d theta_hat = -Gamma^-1 w' s), so its orthogonal complement keeps its error."""
    import pinocchio as pin

    md = pkg.model
    m, n = md.N_INDEPENDENT, md.N_JOINTS
    rng = np.random.default_rng(seed)
    plant = Plant(spec, md)
    rows = []
    fric = md.FRICTION_NOMINAL if getattr(md, "FRICTION_COLUMNS", ()) else None  # friction: m_hat is n x 13
    block = 10 if fric is None else 13
    p = block * n if BY_CLI_NAME[controller].estimate_is_matrix else md.N_THETA1 + md.N_THETA2
    target = samples or max(4 * p // max(m, 1), 20)
    tries = 0
    while len(rows) < target and tries < 50 * target:
        tries += 1
        q2 = md.desired(rng.uniform(0, md.DURATION))[0] + rng.normal(scale=0.1, size=m)
        dq2, v, u = rng.normal(size=(3, m))
        try:
            q, dq, E, F, X = plant.constraint(q2, dq2)
            if BY_CLI_NAME[controller].estimate_is_matrix:
                a = X @ u
                a[plant.dep] += F @ dq2
                Y = pin.computeJointTorqueRegressor(plant.pin, plant.data, q, dq, a)
                if fric is not None:
                    Y = _with_friction(Y, md, dq, a, n)
                rows.append(X.T @ Y)
            else:
                config = q if plant.surface else q2  # what the model functions take
                rows.append(np.hstack([E.T @ md.w1(config, dq2, v, u), md.w2(config, dq2, v, u)]))
        except (PlantError, ValueError, ArithmeticError):
            continue
    if not rows:
        raise ArithmeticError("no valid constrained state near the trajectory for the identifiable basis")
    W = np.vstack(rows)
    _, sv, vt = np.linalg.svd(W, full_matrices=False)
    r = int(np.sum(sv > 1e-9 * sv[0]))
    return vt[:r].T


def _with_friction(Y, md, dq, a, n):
    """Y (n x 10n) -> (n x 13n) in m_hat's per-joint layout: link j's 10 columns, then
    e_j [dq_j, sgn(dq_j), a_j] for the joint's adapted kinds (md.FRICTION_COLUMNS)."""
    from ahcgen.symbolic.friction import coulomb_law_numeric

    out = np.zeros((n, 13 * n))
    for j in range(n):
        out[:, 13 * j:13 * j + 10] = Y[:, 10 * j:10 * j + 10]
    for j, kind in md.FRICTION_COLUMNS:
        out[j, 13 * j + 10 + kind] = (dq[j], coulomb_law_numeric(dq[j], md.COULOMB_SMOOTHING), a[j])[kind]
    return out


__all__ = ["identifiable_basis"]
