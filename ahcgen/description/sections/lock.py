"""robot.yaml ``lock: {joint: value}`` (docs/limits.md): the values, and the checks against
the joints once they are known (DH: folded here; URDF: sections/urdf_chain.py)."""
from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ahcgen.description import locking
from ahcgen.description.bounds import MAX_ANGLE, MAX_LENGTH
from ahcgen.description.reader import Reader, join, kind_of
from ahcgen.description.schema import PRISMATIC, Joint
from ahcgen.fixed_order import matmul as mm


def read_lock(r: Reader, value) -> dict[str, float]:
    """lock: {joint: value}: numbers, checked against the joints once they are known."""
    if not isinstance(value, dict):
        r.fail("lock", f"expected a mapping of joint name -> value (rad or m), got {kind_of(value)}")
    out = {}
    for k, v in value.items():
        if not isinstance(k, str):
            r.fail("lock", f"keys must be joint names, got {k!r}")
        out[k] = r.number(v, join("lock", k), limit=MAX_ANGLE, unit=" rad or m")
    return out


def lock_dh(r: Reader, joints: tuple[Joint, ...], frames: dict,
            locked: Mapping[str, float]) -> tuple[tuple[Joint, ...], dict]:
    """Fold the locked DH joints into constants (locking.fold_locked); the frames riding
    on them move to the nearest moving joint before them (or are fixed, then dropped)."""
    names = [j.name for j in joints]
    for name, value in locked.items():
        if name not in names:
            r.fail(join("lock", name), f"unknown joint {name!r} (joints: {', '.join(names)})")
        if joints[names.index(name)].kind == PRISMATIC and abs(value) > MAX_LENGTH:
            r.fail(join("lock", name), f"{value:g} is out of range (|x| <= {MAX_LENGTH:g} m)")
    if len(locked) == len(joints):
        r.fail("lock", "every joint is locked; at least one must move")
    kept, carriers = locking.fold_locked(joints, {names.index(n): v for n, v in locked.items()})
    moved = {}
    for name, (i, rotation, translation) in frames.items():
        carrier, pose = carriers[i]
        if carrier < 0:
            continue  # rides on the base: fixed
        frame = np.eye(4)
        frame[:3, :3], frame[:3, 3] = rotation, translation
        h = mm(pose, frame)  # fixed order: printed constants
        moved[name] = (carrier, h[:3, :3], h[:3, 3])
    return kept, moved


def check_locked_not_dependent(r: Reader, constraint, locked: Mapping[str, float]) -> None:
    """A locked joint cannot be a dependent joint of the constraint (nor appear anywhere
    else: it is no longer a joint of the model)."""
    dependent = constraint.get("dependent") if isinstance(constraint, dict) else None
    for name in locked:
        if isinstance(dependent, list) and name in dependent:
            r.fail(join("lock", name), f"{name} is a dependent joint (constraint.dependent); "
                                       "a locked joint is fixed and cannot satisfy the constraint")


def locked_message(name: str) -> str:
    """The refusal of a locked joint named where a joint of the model is expected."""
    return f"{name} is locked (lock.{name}); it is no longer a joint of the model"


__all__ = ["read_lock", "lock_dh", "check_locked_not_dependent", "locked_message"]
