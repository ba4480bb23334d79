"""Roll-pitch-yaw rotations and rotation angles of the task-space solve (docs/surfaces.md,
"Task-space motion"): symbolic (casadi) for the task equations, numpy for the checks."""
from __future__ import annotations

import casadi as ca
import numpy as np


def rpy_matrix(rpy: ca.SX) -> ca.SX:
    """R = Rz(y) Ry(p) Rx(r)."""
    r, p, y = rpy[0], rpy[1], rpy[2]
    cr, sr, cp, sp, cy, sy = ca.cos(r), ca.sin(r), ca.cos(p), ca.sin(p), ca.cos(y), ca.sin(y)
    return ca.vertcat(ca.horzcat(cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
                      ca.horzcat(sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
                      ca.horzcat(-sp, cp * sr, cp * cr))


def rpy_matrices(rpy: np.ndarray) -> np.ndarray:
    """(N, 3, 3) Rz(y) Ry(p) Rx(r) of (N, 3) angles."""
    r, p, y = rpy[:, 0], rpy[:, 1], rpy[:, 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.stack([np.stack([cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr], -1),
                     np.stack([sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr], -1),
                     np.stack([-sp, cp * sr, cp * cr], -1)], 1)


def vee(S: ca.SX) -> ca.SX:
    """The axial vector of a skew-symmetric 3 x 3 matrix S."""
    return ca.vertcat(S[2, 1], S[0, 2], S[1, 0])


def rotation_angle(R: np.ndarray) -> np.ndarray:
    """(N,) the angle of rotations (N, 3, 3), accurate near 0 (atan2 of the sine and cosine)."""
    s = 0.5 * np.linalg.norm(np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0],
                                       R[:, 1, 0] - R[:, 0, 1]], axis=1), axis=1)
    c = 0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0)
    return np.arctan2(s, c)


__all__ = ["rpy_matrix", "rpy_matrices", "vee", "rotation_angle"]
