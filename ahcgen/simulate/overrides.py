"""Numbers of the true plant that robot.yaml holds, changed for one run without rebuilding
the controller (``ahcgen simulate --set``, ``ahcgen sweep --vary``).

The controller keeps what it was built from (its nominal model, and for the integral force
law its Ki designed from robot.yaml's ``contact``); only the plant it runs against changes:

    contact.stiffness            N/m, > 0       (the MuJoCo plant's contact)
    contact.damping_ratio        >= 0
    contact.friction             Coulomb mu, >= 0
    joint.<NAME>.viscous         N m s/rad, >= 0 (both plants; <NAME> a joint of the robot)
    joint.<NAME>.coulomb         N m, >= 0
    joint.<NAME>.armature        kg m^2, >= 0
    payload.mass                 kg, >= 0: a point mass at the contact point (surface
                                 robots) or at the last joint frame's origin (omega robots)

The run's ``param_err`` is still measured against the nominal parameters."""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ahcgen.errors import InputError

CONTACT_KEYS = ("stiffness", "damping_ratio", "friction")
JOINT_KEYS = ("viscous", "coulomb", "armature")
#: the largest value any plant number may take (README, "Input limits")
MAX_PLANT_NUMBER = 1e9


def plant_names(spec) -> tuple[str, ...]:
    """Every name ``apply`` accepts for this robot."""
    names = [f"contact.{k}" for k in CONTACT_KEYS]
    names += [f"joint.{j.name}.{k}" for j in spec.joints for k in JOINT_KEYS]
    return tuple(names) + ("payload.mass",)


def is_plant_name(name: str) -> bool:
    return name.startswith(("contact.", "joint.", "payload."))


def check(spec, name: str, value: float, key: str = "--set") -> None:
    """InputError unless ``name`` is a plant number of this robot and ``value`` is in range."""
    if name not in plant_names(spec):
        raise InputError(spec.source, key, f"unknown plant number {name!r}; one of: contact.stiffness, "
                                           f"contact.damping_ratio, contact.friction, joint.<NAME>.viscous|coulomb|"
                                           f"armature (NAME a joint of {spec.name}), payload.mass")
    if not math.isfinite(value) or value < 0 or (name == "contact.stiffness" and value <= 0):
        bound = "> 0" if name == "contact.stiffness" else ">= 0"
        raise InputError(spec.source, key, f"{name}: must be finite and {bound}, got {value!r}")
    if value > MAX_PLANT_NUMBER:
        raise InputError(spec.source, key, f"{name}: {value:g} is out of range (<= {MAX_PLANT_NUMBER:g})")


def check_plant(spec, name: str, plant: str, key: str = "--set") -> None:
    """The contact's numbers exist on the MuJoCo plant only (the rigid plant's contact is
    the constraint itself)."""
    if name.startswith("contact.") and plant != "mujoco":
        raise InputError(spec.source, key, f"{name}: the rigid plant has no contact stiffness, damping or "
                                           f"friction (its contact is the constraint); use --plant mujoco")


def apply(spec, values: dict):
    """``spec`` with the plant numbers ``values`` ({name: float}) changed; checked first."""
    for name, value in values.items():
        check(spec, name, float(value))
    contact = {k.split(".", 1)[1]: float(v) for k, v in values.items() if k.startswith("contact.")}
    if contact:
        spec = dataclasses.replace(spec, contact=dataclasses.replace(spec.contact, **contact))
    joints = list(spec.joints)
    for name, value in values.items():
        if name.startswith("joint."):
            _, jname, kind = name.split(".")
            i = next(i for i, j in enumerate(joints) if j.name == jname)
            joints[i] = dataclasses.replace(joints[i], **{kind: float(value)})
    if "payload.mass" in values and float(values["payload.mass"]) > 0:
        i, point = _payload_site(spec)
        joints[i] = dataclasses.replace(joints[i], inertia=with_point_mass(joints[i].inertia, point,
                                                                           float(values["payload.mass"])))
    return dataclasses.replace(spec, joints=tuple(joints)) if joints != list(spec.joints) else spec


def _payload_site(spec):
    """(joint index, point in that joint's frame) where the payload sits."""
    surface = spec.constraint.surface
    if surface is not None:
        return surface.joint, surface.point_in_joint_frame()
    return len(spec.joints) - 1, np.zeros(3)


def with_point_mass(inertia, point, mass: float):
    """The body's inertia with a point mass at ``point`` (parallel-axis theorem): the new
    centre of mass and the inertia about it."""
    m0, c0 = float(inertia.mass), np.asarray(inertia.com, dtype=float)
    p = np.asarray(point, dtype=float)
    m = m0 + mass
    c = (m0 * c0 + mass * p) / m

    def shift(mm, d):
        return mm * (float(d @ d) * np.eye(3) - np.outer(d, d))

    I_c = np.asarray(inertia.inertia_com, dtype=float) + shift(m0, c0 - c) + shift(mass, p - c)
    return dataclasses.replace(inertia, mass=m, com=tuple(float(x) for x in c),
                               inertia_com=tuple(tuple(float(x) for x in row) for row in I_c))


__all__ = ["apply", "check", "check_plant", "plant_names", "is_plant_name", "with_point_mass", "CONTACT_KEYS", "JOINT_KEYS"]
