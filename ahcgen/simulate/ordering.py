"""Joint orders: the generated model's ``X(q)`` stacks its rows as [q1; q2] (docs: "X = [E; I]"),
while q, dq, tau, M(q) and MuJoCo's qpos/qvel are in the robot's joint order.  Everything
the simulator multiplies with a robot-order vector or matrix takes X from here."""
from __future__ import annotations

import numpy as np


def robot_order_X(md, config) -> np.ndarray:
    """X (n x m) in robot order: the rows of the independent joints are I, those of the
    dependent joints E, so that dq = X dq2 (2.2) and Mbar = X' M X (2.6) with the robot-order
    M.  ``config``: what the model's E takes (q2 for an explicit Omega, the full q on a
    surface)."""
    X = np.zeros((md.N_JOINTS, md.N_INDEPENDENT))
    X[list(md.INDEPENDENT)] = np.eye(md.N_INDEPENDENT)
    X[list(md.DEPENDENT)] = np.asarray(md.E(config), dtype=float)
    return X


__all__ = ["robot_order_X"]
