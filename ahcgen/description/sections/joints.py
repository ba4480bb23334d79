"""robot.yaml ``joints: {NAME: {...}}``: per-joint options of the model's joints; here the
limits (the URDF's overridden by robot.yaml's, docs/limits.md).  The friction keys of the
same entries: sections/friction.py."""
from __future__ import annotations

from collections.abc import Mapping

from ahcgen.description import limits as limits_module
from ahcgen.description.bounds import JOINT_KEYS, MAX_ANGLE, MAX_LENGTH, MAX_RATE_LIMIT
from ahcgen.description.limits import LIMIT_KEYS
from ahcgen.description.reader import Reader, join, kind_of
from ahcgen.description.schema import PRISMATIC, Joint
from ahcgen.description.sections.lock import locked_message


def read_joint_options(r: Reader, value, joints: tuple[Joint, ...],
                       locked: Mapping[str, float]) -> dict[str, dict]:
    """joints: {NAME: {key: ...}}: NAME a joint of the model, keys from JOINT_KEYS, each
    optional."""
    names = [j.name for j in joints]
    if not isinstance(value, dict):
        r.fail("joints", f"expected a mapping of joint name -> options, got {kind_of(value)}")
    out = {}
    for name, entry in value.items():
        key = join("joints", str(name))
        if name in locked:
            r.fail(key, locked_message(name))
        if name not in names:
            r.fail(key, f"unknown joint {name!r} (joints: {', '.join(names)})")
        out[name] = r.mapping(entry, key, optional=JOINT_KEYS)
    return out


def read_joint_limits(r: Reader, value, joints: tuple[Joint, ...], locked: Mapping[str, float],
                      urdf_limits: Mapping[str, dict[str, float]]) -> tuple:
    """Per joint (robot order): the URDF's limits overridden by robot.yaml's."""
    options = read_joint_options(r, value, joints, locked)
    out = []
    for joint in joints:
        key = join("joints", joint.name)
        yaml_values = _yaml_limits(r, options.get(joint.name, {}), key, joint.kind)
        lim = limits_module.merge(urdf_limits.get(joint.name), yaml_values)
        if lim.lower is not None and lim.upper is not None and not lim.lower < lim.upper:
            where = "upper" if "upper" in yaml_values else "lower"
            r.fail(join(key, where), f"lower limit {lim.lower:g} ({lim.source('lower')}) is not below "
                                     f"the upper limit {lim.upper:g} ({lim.source('upper')})")
        out.append(lim)
    return tuple(out) if any(lim.any() for lim in out) else ()  # (): none given


def _yaml_limits(r: Reader, given: dict, key: str, kind: str) -> dict[str, float]:
    """The limit keys robot.yaml gives one joint: positions bounded, rates and efforts > 0."""
    unit = limits_module.units(kind)
    bound = MAX_LENGTH if kind == PRISMATIC else MAX_ANGLE
    values = {}
    for k in LIMIT_KEYS:
        if k not in given:
            continue
        if k in ("lower", "upper"):
            values[k] = r.number(given[k], join(key, k), limit=bound, unit=" " + unit["position"])
        else:
            values[k] = r.number(given[k], join(key, k), positive=True, limit=MAX_RATE_LIMIT,
                                 unit=" " + unit[k])
    return values


__all__ = ["read_joint_options", "read_joint_limits"]
