"""robot.yaml ``constraint``: the dependent joints and either an explicit Omega
(q1 = Omega(q2), (2.1)) or a surface phi(p(q)) = 0 on a frame of the chain."""
from __future__ import annotations

from collections.abc import Mapping

from ahcgen.description.bounds import MAX_SURFACE_POINT
from ahcgen.description.reader import Reader, join, kind_of
from ahcgen.description.schema import X, Y, Z, Constraint, Surface, freeze_mat
from ahcgen.description.sections.lock import locked_message

KEY = "constraint"


def read_constraint(r: Reader, value, names: tuple[str, ...], symbols, locked: Mapping[str, float],
                    frames: Mapping[str, tuple]) -> Constraint:
    c = r.mapping(value, KEY, required=("dependent",), optional=("omega", "surface", "min_conditioning"))
    if ("omega" in c) == ("surface" in c):
        r.fail(KEY, "give exactly one of omega (q1 = Omega(q2)) / surface (phi(p(q)) = 0)")
    threshold = (r.number(c["min_conditioning"], join(KEY, "min_conditioning"), minimum=0.0, limit=1.0)
                 if "min_conditioning" in c else Constraint.min_conditioning)
    auto = c["dependent"] == "auto"
    dependent = _auto_dependent(r, c, names) if auto else read_dependent_joints(r, c["dependent"], names)
    independent = tuple(i for i in range(len(names)) if i not in dependent)
    dep_names = [names[i] for i in dependent]
    if "surface" in c:
        if auto and c["surface"].get("guess"):
            r.fail(join(KEY, "surface.guess"), "not with dependent: auto (the task's posture "
                                               "seeds the solve)")
        return Constraint(dependent=dependent, independent=independent, omega=(),
                          joint_symbols=symbols,
                          surface=read_surface(r, c["surface"], join(KEY, "surface"), dep_names, names, frames),
                          auto_dependent=auto, min_conditioning=threshold)
    omega = _read_omega(r, c["omega"], names, symbols, dependent, independent, locked)
    return Constraint(dependent=dependent, independent=independent, omega=omega,
                      joint_symbols=symbols, min_conditioning=threshold)


def _auto_dependent(r: Reader, c: dict, names: tuple[str, ...]) -> tuple[int, ...]:
    """``dependent: auto``: provisional (the last joints); the build chooses them
    (ahcgen/motion/resolve.py)."""
    if "surface" not in c:
        r.fail(join(KEY, "dependent"), "auto needs a surface constraint (constraint.surface) "
                                       "and a task trajectory (trajectory.task)")
    phi = c["surface"].get("phi") if isinstance(c["surface"], dict) else None
    count = len(phi) if isinstance(phi, list) and phi else 1
    if count >= len(names):
        r.fail(join(KEY, "surface.phi"), f"{count} surface equations for {len(names)} joints: "
                                         "at least one joint must be independent")
    return tuple(range(len(names) - count, len(names)))


def _read_omega(r: Reader, value, names: tuple[str, ...], symbols, dependent: tuple[int, ...],
                independent: tuple[int, ...], locked: Mapping[str, float]) -> tuple:
    """constraint.omega: one expression in the independent joints per dependent joint."""
    dep_names = [names[i] for i in dependent]
    ind_names = [names[i] for i in independent]
    omega_raw = read_joint_mapping(r, value, join(KEY, "omega"), dep_names, ind_names, locked,
                                   "dependent", "omega gives only the dependent joints")
    ind_symbols = {names[i]: symbols[i] for i in independent}
    forbidden = {n: f"{n} is a dependent joint; omega may use only the independent joints "
                    f"({', '.join(ind_names)})" for n in dep_names}
    forbidden["t"] = "omega cannot depend on time t (the constraint is q1 = Omega(q2))"
    forbidden |= {n: locked_message(n) for n in locked}
    return tuple(r.expression(omega_raw[n], join(join(KEY, "omega"), n), ind_symbols, forbidden)
                 for n in dep_names)


def read_surface(r: Reader, value, key: str, dep_names: list[str], names: tuple[str, ...],
                 frames: Mapping[str, tuple]) -> Surface:
    """constraint.surface: frame, point, phi (one per dependent joint, in x, y, z), guess."""
    s = r.mapping(value, key, required=("frame", "phi"), optional=("point", "guess"))
    frame = r.string(s["frame"], join(key, "frame"))
    if frame not in frames:
        shown = ", ".join(sorted(frames)[:12]) + (", ..." if len(frames) > 12 else "")
        r.fail(join(key, "frame"), f"unknown frame {frame!r} (frames moving with the chain: {shown})")
    joint, rotation, translation = frames[frame]
    point = r.vector(s["point"], join(key, "point"), 3) if "point" in s else (0.0, 0.0, 0.0)
    for i, x in enumerate(point):
        if abs(x) > MAX_SURFACE_POINT:
            r.fail(join(join(key, "point"), i), f"|{x:g}| m exceeds the limit of {MAX_SURFACE_POINT:g} m")
    phi = _read_phi(r, s["phi"], join(key, "phi"), dep_names, names)
    guess = _read_guess(r, s.get("guess", {}), join(key, "guess"), dep_names)
    return Surface(frame=frame, joint=int(joint), rotation=freeze_mat(rotation),
                   translation=tuple(float(x) for x in translation), point=point, phi=tuple(phi),
                   guess=guess)


def _read_phi(r: Reader, value, key: str, dep_names: list[str], names: tuple[str, ...]) -> list:
    """constraint.surface.phi: one expression in x, y, z per dependent joint."""
    items = r.sequence(value, key)
    if len(items) != len(dep_names):
        r.fail(key, f"{len(items)} surface equations for {len(dep_names)} dependent "
                    f"joints ({', '.join(dep_names)}): give one phi per dependent joint")
    xyz = {"x": X, "y": Y, "z": Z}
    only = "phi may use only x, y, z (the contact point in base coordinates)"
    forbidden = {n: f"{only}, not the joint {n}" for n in names if n not in xyz}
    forbidden["t"] = "phi cannot depend on time t (the surface is fixed in the base frame)"
    phi = []
    for i, item in enumerate(items):
        k = join(key, i)
        expr = r.expression(r.string(item, k), k, xyz, forbidden)
        if not expr.free_symbols & {X, Y, Z}:
            r.fail(k, "phi does not depend on x, y or z")
        phi.append(expr)
    return phi


def _read_guess(r: Reader, value, key: str, dep_names: list[str]) -> tuple[float, ...]:
    """constraint.surface.guess: dependent joint -> the first solve's start (0 when absent)."""
    if not isinstance(value, dict):
        r.fail(key, f"expected a mapping of dependent joint -> number, got {kind_of(value)}")
    for k in value:
        if k not in dep_names:
            r.fail(join(key, str(k)), f"not a dependent joint (dependent: {', '.join(dep_names)})")
    return tuple(r.number(value[n], join(key, n)) if n in value else 0.0 for n in dep_names)


def read_dependent_joints(r: Reader, value, names: tuple[str, ...]) -> tuple[int, ...]:
    key = "constraint.dependent"
    items = r.sequence(value, key)
    seen: list[str] = []
    for i, item in enumerate(items):
        name = r.string(item, join(key, i))
        if name not in names:
            r.fail(join(key, i), f"unknown joint {name!r} (joints: {', '.join(names)})")
        if name in seen:
            r.fail(join(key, i), f"joint {name!r} listed twice")
        seen.append(name)
    if len(seen) >= len(names):
        r.fail(key, f"{len(seen)} dependent joints but only {len(names)} joints; "
                    "at least one joint must be independent")
    return tuple(sorted(names.index(n) for n in seen))


def read_joint_mapping(r: Reader, value, key: str, wanted: list[str], others: list[str],
                       locked: Mapping[str, float], wanted_kind: str, why: str) -> dict:
    """A mapping whose keys are exactly the ``wanted`` joints (constraint.omega, and
    trajectory.q2d and lambda_d)."""
    if not isinstance(value, dict):
        r.fail(key, f"expected a mapping of joint name -> expression, got {kind_of(value)}")
    for k in value:
        sub = join(key, str(k))
        if k in locked:
            r.fail(sub, locked_message(k))
        if k in others:
            other_kind = "independent" if wanted_kind == "dependent" else "dependent"
            r.fail(sub, f"{k} is {other_kind}; {why}")
        if k not in wanted:
            r.fail(sub, f"unknown joint {k!r} (expected {', '.join(wanted)})")
    for k in wanted:
        if k not in value:
            r.fail(join(key, k), f"missing: {why}")
    return value


__all__ = ["read_constraint", "read_surface", "read_dependent_joints", "read_joint_mapping"]
