"""Denavit-Hartenberg tables -> schema.Joint (Pinocchio-style joint frames).

Every joint moves about / along its own z axis, so in both conventions the joint frame
is a frame whose z is the joint axis, and ``placement`` holds the constant part of the
DH transform that precedes the joint motion:

* ``modified`` (Craig): ^{i-1}T_i = RotX(alpha) TransX(a) RotZ(theta) TransZ(d).
  The motion is last, so placement_i = RotX(alpha) TransX(a) RotZ(theta0) TransZ(d0),
  and the link frame *is* the joint frame (the inertia needs no transform).
* ``standard``: ^{i-1}T_i = RotZ(theta) TransZ(d) TransX(a) RotX(alpha).  The motion
  comes first, so the constant tail C_i = TransX(a_i) RotX(alpha_i) moves to the next
  joint: placement_i = C_{i-1} RotZ(theta0_i) TransZ(d0_i) (C_0 = I; RotZ and TransZ
  commute).  Link frame i = joint frame i * C_i, so the link inertia is carried into the
  joint frame through C_i.

theta0/d0 are the constant parts: revolute theta = q + offset (+ theta, normally 0),
prismatic d = q + offset (+ d, normally 0).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from ahcgen.fixed_order import matmul as mm  # printed constants: the same bits on every CPU
from ahcgen.description.schema import (Inertia, Joint, PRISMATIC, REVOLUTE, freeze_mat,
                                       freeze_vec)

CONVENTIONS = ("modified", "standard")
Z_AXIS = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class DHRow:
    """One validated DH row (lengths in m, angles in rad)."""

    name: str
    kind: str  # REVOLUTE or PRISMATIC
    a: float = 0.0
    alpha: float = 0.0
    d: float = 0.0
    theta: float = 0.0
    offset: float = 0.0

    def theta0(self) -> float:
        return self.theta + (self.offset if self.kind == REVOLUTE else 0.0)

    def d0(self) -> float:
        return self.d + (self.offset if self.kind == PRISMATIC else 0.0)


def rot_x(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)  # libm, not numpy's SIMD kernels
    return _homogeneous(np.array([[1, 0, 0], [0, c, -s], [0, s, c]]), np.zeros(3))


def rot_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return _homogeneous(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), np.zeros(3))


def trans(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> np.ndarray:
    return _homogeneous(np.eye(3), np.array([x, y, z]))


def _homogeneous(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    h = np.eye(4)
    h[:3, :3] = rotation
    h[:3, 3] = translation
    return h


def dh_placements(convention: str, rows: Sequence[DHRow]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per joint: (placement of joint frame i in joint frame i-1, link-to-joint transform
    of link i), both 4x4.  The second is the identity for the modified convention."""
    if convention not in CONVENTIONS:
        raise ValueError(f"unknown DH convention {convention!r}")
    out = []
    previous_tail = np.eye(4)
    for row in rows:
        motion_const = mm(rot_z(row.theta0()), trans(z=row.d0()))
        if convention == "modified":
            out.append((mm(mm(rot_x(row.alpha), trans(x=row.a)), motion_const), np.eye(4)))
        else:
            tail = mm(trans(x=row.a), rot_x(row.alpha))
            out.append((mm(previous_tail, motion_const), tail))
            previous_tail = tail
    return out


def inertia_in_joint_frame(inertia: Inertia, link_to_joint: np.ndarray) -> Inertia:
    """Re-express an inertia given in the link frame in the joint frame
    (com: rotate and shift; inertia about the COM: rotate)."""
    r, p = link_to_joint[:3, :3], link_to_joint[:3, 3]
    com = mm(r, inertia.com) + p
    i_com = mm(mm(r, inertia.inertia_com), r.T)
    i_com = 0.5 * (i_com + i_com.T)  # keep it exactly symmetric
    return Inertia(mass=float(inertia.mass), com=freeze_vec(com), inertia_com=freeze_mat(i_com))


def _snap(a: np.ndarray) -> np.ndarray:
    """Round-off like cos(pi/2) = 6e-17 to exact zero, so generated code has no
    spurious 1e-17 terms."""
    return np.where(np.abs(a) < 1e-15, 0.0, a)


def dh_joints(convention: str, rows: Sequence[DHRow], link_inertias: Sequence[Inertia]
              ) -> tuple[Joint, ...]:
    """The schema joints of a DH robot; ``link_inertias`` are in the DH link frames."""
    if len(rows) != len(link_inertias):
        raise ValueError("one inertia per DH row expected")
    joints = []
    for row, inertia, (placement, link_to_joint) in zip(
            rows, link_inertias, dh_placements(convention, rows)):
        joints.append(Joint(name=row.name, kind=row.kind, axis=Z_AXIS,
                            rotation=freeze_mat(_snap(placement[:3, :3])),
                            translation=freeze_vec(_snap(placement[:3, 3])),
                            inertia=inertia_in_joint_frame(inertia, link_to_joint)))
    return tuple(joints)


__all__ = ["DHRow", "CONVENTIONS", "dh_joints", "dh_placements", "inertia_in_joint_frame",
           "rot_x", "rot_z", "trans"]
