"""Symbolic kinematics of a serial chain: one Transform per joint, from the RobotSpec's
placements and axes and the joint variables."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.schema import PRISMATIC, REVOLUTE, Joint
from .spatial import Transform, axis_rotation, const_matrix, const_vector, snap


@dataclass(frozen=True)
class ChainLink:
    """Joint i of the chain at a given q_i: its pose in the previous joint frame and its
    motion subspace s_i = (angular, linear) in its own frame."""

    kind: str
    transform: Transform
    subspace: tuple[ca.SX, ca.SX]


def joint_transform(joint: Joint, qi: ca.SX) -> Transform:
    """^{i-1}T_i(q_i) = placement_i * motion(q_i)."""
    rp = const_matrix(joint.rotation)
    pp = const_vector(joint.translation)
    axis = [snap(x) for x in joint.axis]
    if joint.kind == REVOLUTE:
        rj = axis_rotation(axis, ca.cos(qi), ca.sin(qi))
        return Transform(ca.mtimes(rp, rj), pp)
    if joint.kind == PRISMATIC:
        return Transform(rp, pp + ca.mtimes(rp, const_vector(axis)) * qi)
    raise ValueError(f"unknown joint kind {joint.kind!r}")


def motion_subspace(joint: Joint) -> tuple[ca.SX, ca.SX]:
    axis = const_vector(joint.axis)
    zero = ca.SX.zeros(3, 1)
    return (axis, zero) if joint.kind == REVOLUTE else (zero, axis)


def chain_links(joints: tuple[Joint, ...], q: ca.SX) -> list[ChainLink]:
    return [ChainLink(j.kind, joint_transform(j, q[i]), motion_subspace(j))
            for i, j in enumerate(joints)]


def gravity_acceleration(gravity) -> tuple[ca.SX, ca.SX]:
    """a_0 = -g as a spatial acceleration of the base: propagating it outward adds g_i,
    minus the gravitational acceleration in each link frame, to every a_ir (section 5)."""
    return ca.SX.zeros(3, 1), const_vector(-np.asarray(gravity, dtype=float))
