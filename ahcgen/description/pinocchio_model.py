"""schema.RobotSpec -> pinocchio.Model: the independent "truth" model for tests and the
simulator's plant.  One DOF per joint (nq == nv == n, continuous joints as plain
revolute), so q, v are the robot's joint vectors as they are.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ahcgen.description.schema import Joint, PRISMATIC, REVOLUTE, RobotSpec

_ALIGNED = {
    (REVOLUTE, 0): pin.JointModelRX, (REVOLUTE, 1): pin.JointModelRY,
    (REVOLUTE, 2): pin.JointModelRZ,
    (PRISMATIC, 0): pin.JointModelPX, (PRISMATIC, 1): pin.JointModelPY,
    (PRISMATIC, 2): pin.JointModelPZ,
}


def to_pinocchio(spec: RobotSpec) -> pin.Model:
    """A Pinocchio model of the spec's serial chain, with the spec's gravity."""
    return joints_to_pinocchio(spec.joints, spec.gravity, name=spec.name)


def joints_to_pinocchio(joints: Sequence[Joint], gravity=(0.0, 0.0, -9.81),
                        name: str = "robot") -> pin.Model:
    """The same from bare joints (useful before a whole RobotSpec exists)."""
    model = pin.Model()
    model.name = name
    parent = 0
    for joint in joints:
        placement = pin.SE3(np.asarray(joint.rotation, dtype=float),
                            np.asarray(joint.translation, dtype=float))
        jid = model.addJoint(parent, joint_model(joint), placement, joint.name)
        inertia = joint.inertia
        model.appendBodyToJoint(jid, pin.Inertia(float(inertia.mass),
                                                 np.asarray(inertia.com, dtype=float),
                                                 np.asarray(inertia.inertia_com, dtype=float)),
                                pin.SE3.Identity())
        parent = jid
    model.gravity.linear = np.asarray(gravity, dtype=float)
    return model


def joint_model(joint: Joint):
    """RX/RY/RZ/PX/PY/PZ for a positive coordinate axis (exactly), else the unaligned
    model (negative or skew axes keep their sign that way)."""
    axis = np.asarray(joint.axis, dtype=float)
    hits = np.flatnonzero(axis == 1.0)
    if len(hits) == 1 and np.count_nonzero(axis) == 1:
        return _ALIGNED[(joint.kind, int(hits[0]))]()
    if joint.kind == REVOLUTE:
        return pin.JointModelRevoluteUnaligned(*axis)
    if joint.kind == PRISMATIC:
        return pin.JointModelPrismaticUnaligned(*axis)
    raise ValueError(f"unknown joint kind {joint.kind!r}")


__all__ = ["to_pinocchio", "joints_to_pinocchio", "joint_model"]
