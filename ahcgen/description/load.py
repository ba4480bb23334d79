"""robot.yaml -> RobotSpec: the only reader of robot.yaml, and the place it is validated.

Every problem is an :class:`ahcgen.errors.InputError` ``(file, key, problem)`` with ``key``
a dotted path into the document (``kinematics.dh.joints[2].type``, ``gains.Kv``), so the
CLI can print one line and exit 2.  Unknown keys are errors everywhere (typos would
otherwise silently fall back to defaults).

This module calls one reader per section of robot.yaml (description/sections/), in the
document's order, passing each what the sections before it produced; the primitive readers
are description/reader.py, the limits description/bounds.py (all re-exported here).
"""
from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os

import numpy as np
import sympy

from ahcgen.description.bounds import *  # noqa: F401,F403  (the input limits, re-exported)
from ahcgen.description.bounds import DEFAULT_GRAVITY, MAX_DURATION, MAX_JOINTS, MAX_TICKS
from ahcgen.description.document import ROBOT_NAME, read_bytes, read_document, read_gravity, read_name  # noqa: F401
from ahcgen.description.reader import Reader
from ahcgen.description.schema import FORCE_LAWS, PAPER, Contact, ForceLaw, Friction, RobotSpec
from ahcgen.description.sections.constraint import read_constraint
from ahcgen.description.sections.contact import read_contact
from ahcgen.description.sections.force_law import default_lift_off, read_force_law
from ahcgen.description.sections.friction import read_friction, read_joint_friction
from ahcgen.description.sections.gains import read_gains
from ahcgen.description.sections.joint_names import JOINT_NAME  # noqa: F401 (re-exported)
from ahcgen.description.sections.joints import read_joint_limits
from ahcgen.description.sections.kinematics import read_kinematics
from ahcgen.description.sections.lock import check_locked_not_dependent
from ahcgen.description.sections.trajectory import read_trajectory
from ahcgen.errors import InputError

#: exceptions of the libraries that read the input (numpy, sympy, casadi, Pinocchio) that
#: :func:`load_robot` reports as one line on the section being read: every input problem
#: should have its own message, so the line asks for a report; AHCGEN_DEBUG=1 re-raises
UNEXPECTED_IN_LOADING = (ArithmeticError, ValueError, TypeError, RuntimeError, LookupError, AttributeError,
                         RecursionError, MemoryError, np.linalg.LinAlgError)


def load_robot(path) -> RobotSpec:
    """Read, validate and freeze one robot.yaml.  A task trajectory is solved here, once
    (ahcgen/motion/resolve.py: the joints' path, the choice of ``dependent: auto``)."""
    r = Reader.of(path)
    # every value is checked explicitly (finite, bounded): numpy's overflow and invalid
    # warnings would only add lines to the one-line refusal
    with np.errstate(all="ignore"):
        spec = _read_spec(r)
        if spec.trajectory.task is not None:
            from ahcgen.motion.resolve import resolve_task  # the solver sits above description/

            with _reading(r, "trajectory.task"):
                spec = resolve_task(spec)
    return spec


@contextlib.contextmanager
def _reading(r: Reader, section: str):
    """The last-resort guard: an unexpected library exception while ``section`` (a top-level
    key) is read becomes one InputError line naming it."""
    try:
        yield
    except UNEXPECTED_IN_LOADING as exc:
        if os.environ.get("AHCGEN_DEBUG"):
            raise
        detail = " ".join(str(exc).split())[:160]
        raise InputError(r.file, section, f"cannot be read ({type(exc).__name__}: {detail}); "
                                          "an input case without its own message: please report it") from None


def _read_spec(r: Reader) -> RobotSpec:
    """Every section in the document's order, each given what the earlier ones produced."""
    with _reading(r, "<file>"):
        raw = read_bytes(r)
    with _reading(r, "<yaml>"):
        doc = read_document(r, raw)
    with _reading(r, "name"):
        name = read_name(r, doc["name"])
    with _reading(r, "gravity"):
        gravity = read_gravity(r, doc)
    with _reading(r, "kinematics"):
        chain = read_kinematics(r, doc)
    with _reading(r, "friction"):
        friction, from_urdf = read_friction(r, doc["friction"]) if "friction" in doc else (Friction(), True)
    with _reading(r, "joints"):
        joints = read_joint_friction(r, doc.get("joints"), chain.joints, chain.locked, from_urdf)
        if "urdf" in doc["kinematics"]:  # DH links are checked one by one (positive masses, inertias)
            from ahcgen.description.sections.urdf_chain import check_urdf_inertia

            check_urdf_inertia(r, joints)
        check_locked_not_dependent(r, doc.get("constraint"), chain.locked)
        limits = read_joint_limits(r, doc.get("joints", {}), joints, chain.locked, chain.urdf_limits)
        names = tuple(j.name for j in joints)
        symbols = tuple(sympy.Symbol(n, real=True) for n in names)
    with _reading(r, "constraint"):
        constraint = read_constraint(r, doc["constraint"], names, symbols, chain.locked, chain.frames)
    with _reading(r, "trajectory"):
        trajectory, task_bytes = read_trajectory(r, doc["trajectory"], names, constraint, chain.locked)
    n_dep = len(constraint.dependent)
    with _reading(r, "gains"):
        gains = read_gains(r, doc.get("gains", {}), len(names) - n_dep, n_dep)
    with _reading(r, "contact"):
        contact = read_contact(r, doc["contact"]) if "contact" in doc else Contact()
    with _reading(r, "force_law"):
        force_law = read_force_law(r, doc.get("force_law", PAPER), n_dep, constraint)
        digest = hashlib.sha256(raw)
        digest.update(chain.source_bytes)  # the URDF
        digest.update(task_bytes)  # a task's CSV (description/task.py)
        return RobotSpec(name=name, source=r.file, input_hash=digest.hexdigest(),
                         gravity=gravity, joints=joints, constraint=constraint,
                         trajectory=trajectory, gains=gains, contact=contact, limits=limits,
                         locked=tuple(chain.locked.items()), force_law=force_law, friction=friction)


def with_force_law(spec: RobotSpec, law: str) -> RobotSpec:
    """``spec`` with the force law ``law`` (``ahcgen simulate --force-law``): robot.yaml's own
    force_law when it is that law, else that law with its defaults (docs/theory.md 9.4).  The
    input hash changes with the law, so a generated package is never reused for the other."""
    if law not in FORCE_LAWS:
        raise InputError(spec.source, "--force-law", f"must be one of {', '.join(FORCE_LAWS)}, got {law!r}")
    if spec.force_law.law == law:
        return spec
    lift_off = default_lift_off(spec.constraint)
    digest = hashlib.sha256(f"{spec.input_hash}\0force_law={law}".encode()).hexdigest()
    return dataclasses.replace(spec, force_law=ForceLaw(law=law, lift_off=lift_off), input_hash=digest)


__all__ = ["load_robot", "with_force_law", "default_lift_off", "UNEXPECTED_IN_LOADING",
           "MAX_TICKS", "MAX_JOINTS", "MAX_DURATION", "DEFAULT_GRAVITY"]
