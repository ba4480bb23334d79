"""robot.yaml ``kinematics.urdf: {file, root, tip}``: the chain between root and tip read
from the URDF (description/urdf.py), its frames and limits, the locks checked against its
joints, and (once robot.yaml's rotor inertias are in) its mass matrix."""
from __future__ import annotations

from collections.abc import Mapping

from ahcgen.description import limits as limits_module
from ahcgen.description.bounds import MAX_JOINTS, MAX_LENGTH
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import Joint
from ahcgen.description.sections.joint_names import check_joint_names
from ahcgen.description.urdf import (UrdfError, chain_frames, check_mass_matrix, check_numbers, read_urdf_text,
                                     urdf_chain_from_text, urdf_joint_types)
from ahcgen.description.urdf_text import urdf_mimics

KEY = "kinematics.urdf"


def read_urdf_chain(r: Reader, value, locked: Mapping[str, float]) -> tuple[tuple[Joint, ...], dict, dict, str]:
    """The joints, the frames on the chain, the URDF's limits and the URDF's text."""
    spec = r.mapping(value, KEY, required=("file", "root", "tip"))
    file = r.string(spec["file"], join(KEY, "file"))
    root = r.string(spec["root"], join(KEY, "root"))
    tip = r.string(spec["tip"], join(KEY, "tip"))
    locked = dict(locked)
    try:
        text = read_urdf_text(r.path.parent / file)
        check_numbers(text)
        limits = limits_module.urdf_limits(text)
        check_urdf_locks(r, urdf_joint_types(text), locked, limits)
        joints = urdf_chain_from_text(text, root, tip, locked)
        frames = chain_frames(text, root, tip, locked)
    except UrdfError as exc:
        r.fail("lock" if exc.field == "lock" else join(KEY, exc.field), exc.problem)
    except limits_module.LimitSyntaxError as exc:
        r.fail(join(KEY, "file"), str(exc))
    if len(joints) > MAX_JOINTS:
        r.fail(join(KEY, "tip"), f"{len(joints)} moving joints between {root!r} and {tip!r} exceed the "
                                 f"limit of {MAX_JOINTS} joints (lock some: robot.yaml lock)")
    names = [j.name for j in joints]
    check_joint_names(r, names, [join(KEY, "file")] * len(names))
    check_no_mimic(r, names, urdf_mimics(text))
    return joints, frames, limits, text


def check_no_mimic(r: Reader, moving: list[str], mimics: Mapping[str, str]) -> None:
    """A moving joint of the chain that mimics another (URDF ``<mimic>``) is coupled to it,
    not independent: the model would be wrong, so it is refused (a locked one is fine)."""
    for name in moving:
        if name in mimics:
            r.fail(join(KEY, "file"), f"joint {name!r} mimics {mimics[name]!r} (<mimic>): coupled joints are "
                                      "not modelled; lock it (robot.yaml lock) or end the chain before it")


def check_urdf_locks(r: Reader, types: dict[str, str], locked: Mapping[str, float],
                     urdf_limits: Mapping[str, dict[str, float]]) -> None:
    """Each lock names a moving joint of the URDF, at a value inside its URDF limits."""
    moving = [n for n, t in types.items() if t in ("revolute", "continuous", "prismatic")]
    for name, value in locked.items():
        key = join("lock", name)
        if name not in moving:
            what = f"a {types[name]} joint" if name in types else "unknown joint"
            r.fail(key, f"{what} {name!r} (moving joints of the URDF: {', '.join(moving)})")
        lim = urdf_limits.get(name, {})
        unit = "m" if types[name] == "prismatic" else "rad"
        if types[name] == "prismatic" and abs(value) > MAX_LENGTH:
            r.fail(key, f"{value:g} is out of range (|x| <= {MAX_LENGTH:g} m)")
        if "lower" in lim and value < lim["lower"]:
            r.fail(key, f"{value:g} {unit} is below the joint's lower limit {lim['lower']:g} {unit} (URDF)")
        if "upper" in lim and value > lim["upper"]:
            r.fail(key, f"{value:g} {unit} is above the joint's upper limit {lim['upper']:g} {unit} (URDF)")


def check_urdf_inertia(r: Reader, joints: tuple[Joint, ...]) -> None:
    """The chain's mass matrix (with robot.yaml's rotor inertias) is positive definite."""
    try:
        check_mass_matrix(joints)
    except UrdfError as exc:
        r.fail(join(KEY, exc.field), exc.problem)


__all__ = ["read_urdf_chain", "check_no_mimic", "check_urdf_locks", "check_urdf_inertia"]
