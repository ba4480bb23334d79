"""robot.yaml ``friction: {coulomb_smoothing, columns, from_urdf}`` and the friction keys of
``joints.<NAME>`` (viscous, coulomb, armature; docs/theory.md section 10)."""
from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from ahcgen.description.bounds import FRICTION_COLUMNS, MAX_FRICTION, SMOOTHING_BOUNDS
from ahcgen.description.reader import Reader, join, kind_of
from ahcgen.description.schema import FRICTION_KINDS, Friction, Joint
from ahcgen.description.sections.joints import read_joint_options


def read_friction(r: Reader, value) -> tuple[Friction, bool]:
    """friction: {coulomb_smoothing: eps, columns: nonzero|all, from_urdf: true|false}."""
    f = r.mapping(value, "friction", optional=("coulomb_smoothing", "columns", "from_urdf"))
    out = {}
    if "coulomb_smoothing" in f:
        key = "friction.coulomb_smoothing"
        eps = r.number(f["coulomb_smoothing"], key, minimum=0.0)
        low, high = SMOOTHING_BOUNDS
        if eps != 0.0 and not low <= eps <= high:
            r.fail(key, f"must be 0 (exact sign) or in [{low:g}, {high:g}], got {eps:g}")
        out["coulomb_smoothing"] = eps
    if "columns" in f:
        if f["columns"] not in FRICTION_COLUMNS:
            r.fail("friction.columns", f"must be one of {', '.join(FRICTION_COLUMNS)}, got {f['columns']!r}")
        out["columns"] = f["columns"]
    from_urdf = f.get("from_urdf", True)
    if not isinstance(from_urdf, bool):
        r.fail("friction.from_urdf", f"expected true or false, got {kind_of(from_urdf)}")
    return Friction(**out), from_urdf


def read_joint_friction(r: Reader, value, joints: tuple[Joint, ...], locked: Mapping[str, float],
                        from_urdf: bool) -> tuple[Joint, ...]:
    """joints: {NAME: {viscous, coulomb, armature}}: each >= 0, overriding the URDF's
    <dynamics damping friction> (which ``friction.from_urdf: false`` ignores)."""
    names = [j.name for j in joints]
    if not from_urdf:
        joints = tuple(dataclasses.replace(j, viscous=0.0, coulomb=0.0) for j in joints)
    if value is None:
        return joints
    out = list(joints)
    for name, e in read_joint_options(r, value, joints, locked).items():  # the limit keys: sections/joints.py
        key = join("joints", name)
        values = {kind: r.number(e[kind], join(key, kind), minimum=0.0, limit=MAX_FRICTION[kind])
                  for kind in FRICTION_KINDS if kind in e}
        i = names.index(name)
        out[i] = dataclasses.replace(out[i], **values)
    return tuple(out)


__all__ = ["read_friction", "read_joint_friction"]
