"""Joint locking on a chain of schema.Joint (docs/limits.md, "Locking").

A joint locked at a value becomes a fixed joint: its constant transform
placement_i * motion_i(value) is folded into the placement of the next moving joint, and the
body it moved is carried (parallel-axis theorem) into the body of the nearest moving joint
before it, or into the base (where it no longer moves and drops out of the dynamics).  This
is what ``pinocchio.buildReducedModel`` does for a URDF (urdf.py uses that); DH robots,
which are built as schema joints directly, use this module.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
import math

import numpy as np

from ahcgen.fixed_order import dot, matmul as mm  # printed constants: the same bits on every CPU

from ahcgen.description.schema import Inertia, Joint, REVOLUTE, freeze_mat, freeze_vec


def motion(joint: Joint, value: float) -> np.ndarray:
    """4x4 transform of the joint's motion at ``value``: a rotation by value about its axis
    (Rodrigues) or a translation by value along it."""
    axis = np.asarray(joint.axis, dtype=float)
    h = np.eye(4)
    if joint.kind == REVOLUTE:
        k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        h[:3, :3] = np.eye(3) + math.sin(value) * k + (1 - math.cos(value)) * mm(k, k)
    else:
        h[:3, 3] = value * axis
    return h


def _carry(inertia: Inertia, pose: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, com, inertia about the com) of ``inertia`` re-expressed in the frame in which
    its own frame has the 4x4 ``pose``."""
    r, p = pose[:3, :3], pose[:3, 3]
    return (inertia.mass, mm(r, inertia.com) + p, mm(mm(r, inertia.inertia_com), r.T))


def combine(parts: Sequence[tuple[float, np.ndarray, np.ndarray]]) -> Inertia:
    """One rigid body from several (mass, com, inertia about the com) in the same frame."""
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    total = np.zeros((3, 3))
    for m, c, i in parts:
        d = c - com
        total += i + m * (dot(d, d) * np.eye(3) - np.outer(d, d))
    total = 0.5 * (total + total.T)
    return Inertia(mass=float(mass), com=freeze_vec(com), inertia_com=freeze_mat(total))


def fold_locked(joints: Sequence[Joint], values: Mapping[int, float]
                ) -> tuple[tuple[Joint, ...], list[tuple[int, np.ndarray]]]:
    """The chain with joints ``values`` (index -> value) locked.  Returns the moving joints
    and, for every original joint i, (index of the moving joint whose frame carries joint
    frame i after its motion, -1 for the base; the 4x4 pose of that frame in the carrier's),
    so that frames riding on a locked joint can be re-attached."""
    kept: list[dict] = []
    carriers: list[tuple[int, np.ndarray]] = []
    pre = np.eye(4)  # pose of the current attachment frame in the carrier's frame
    for i, joint in enumerate(joints):
        placement = mm(pre, joint.placement())
        if i not in values:
            kept.append({"joint": joint, "placement": placement,
                         "parts": [_carry(joint.inertia, np.eye(4))]})
            pre = np.eye(4)
            carriers.append((len(kept) - 1, np.eye(4)))
            continue
        pose = mm(placement, motion(joint, float(values[i])))
        if kept:  # the body rides on the nearest moving joint before it
            kept[-1]["parts"].append(_carry(joint.inertia, pose))
        carriers.append((len(kept) - 1, pose))
        pre = pose
    out = []
    for k in kept:
        j, h = k["joint"], k["placement"]
        out.append(Joint(name=j.name, kind=j.kind, axis=j.axis, rotation=freeze_mat(_snap(h[:3, :3])),
                         translation=freeze_vec(_snap(h[:3, 3])),
                         inertia=j.inertia if len(k["parts"]) == 1 else combine(k["parts"])))
    return tuple(out), carriers


def _snap(a: np.ndarray) -> np.ndarray:
    """Round-off such as cos(pi/2) = 6e-17 to exact zero (as dh.py does)."""
    return np.where(np.abs(a) < 1e-15, 0.0, a)


__all__ = ["fold_locked", "motion", "combine"]
