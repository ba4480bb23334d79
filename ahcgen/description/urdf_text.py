"""A URDF's text, before Pinocchio reads it: the file (size, UTF-8), every number the
chain uses (finite, bounded, no negative mass or moment of inertia, no zero axis on a
moving joint) and the joints' types.  No Pinocchio here (description/urdf.py parses)."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ahcgen.errors import AhcgenError

#: largest URDF file read (README, "Input limits")
MAX_URDF_BYTES = 2_000_000
#: bounds of URDF numbers (the same as robot.yaml's, README "Input limits")
MAX_MASS, MAX_INERTIA, MAX_LENGTH, MAX_ANGLE = 1e5, 1e6, 1e3, 1e3
#: |component| of a joint axis (a direction: it is normalised) and the smallest length
MAX_AXIS, MIN_AXIS = 1e6, 1e-9
#: joint types whose <axis> means nothing (a fixed joint's axis is ignored)
AXISLESS = frozenset({"fixed", "floating"})
#: a negative moment within INERTIA_ROUNDING of the largest (or MIN_INERTIA_ROUNDING, kg m^2)
#: is rounding in the file, taken as 0
INERTIA_ROUNDING, MIN_INERTIA_ROUNDING = 1e-9, 1e-15
#: element -> attribute -> (number of values, |x| bound or None for "any finite number")
_NUMERIC = {
    "mass": {"value": (1, MAX_MASS)},
    "inertia": {k: (1, MAX_INERTIA) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    "origin": {"xyz": (3, MAX_LENGTH), "rpy": (3, MAX_ANGLE)},
    "axis": {"xyz": (3, MAX_AXIS)},
    "dynamics": {"damping": (1, 1e6), "friction": (1, 1e6)},
}


class UrdfError(AhcgenError):
    """A problem with the URDF or the root/tip choice; ``field`` is one of
    ``file``, ``root``, ``tip`` (the loader turns it into ``kinematics.urdf.<field>``)."""

    def __init__(self, field: str, problem: str):
        self.field, self.problem = field, problem
        super().__init__(f"{field}: {problem}")


def read_urdf_text(path: str | os.PathLike) -> str:
    """The URDF file's text (missing / unreadable / not UTF-8 -> UrdfError)."""
    p = Path(path)
    try:
        if not p.is_file():
            raise UrdfError("file", f"URDF file {str(path)!r} not found" if not p.exists() else
                            f"URDF {str(path)!r} is not a regular file")
        if p.stat().st_size > MAX_URDF_BYTES:
            raise UrdfError("file", f"URDF {str(path)!r} is larger than the limit of {MAX_URDF_BYTES} bytes")
        with p.open("rb") as f:  # a regular file (checked): open does not block
            data = f.read(MAX_URDF_BYTES + 1)
        if len(data) > MAX_URDF_BYTES:
            raise UrdfError("file", f"URDF {str(path)!r} is larger than the limit of {MAX_URDF_BYTES} bytes")
        return data.decode("utf-8")
    except OSError as exc:  # a name too long, permissions, ...
        raise UrdfError("file", f"cannot read URDF {str(path)!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise UrdfError("file", f"URDF {str(path)!r} is not UTF-8 text") from None


def check_numbers(text: str) -> None:
    """Every numeric attribute the chain uses must be finite numbers, within the bounds
    of :data:`_NUMERIC`, masses not negative, the axes
    of moving joints not zero (a fixed joint's axis is ignored), no negative moment of inertia."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise UrdfError("file", f"malformed URDF: {one_line(str(exc))}") from None
    for owner in root.iter():
        if owner.tag not in ("link", "joint"):
            continue
        where = f"{owner.tag} {owner.get('name')!r}"
        for element in owner.iter():
            for attr, (count, bound) in _NUMERIC.get(element.tag, {}).items():
                raw = element.get(attr)
                if raw is None:
                    continue
                label = f"{where}: <{element.tag} {attr}={raw!r}>"
                try:
                    values = [float(x) for x in raw.split()]
                except ValueError:
                    raise UrdfError("file", f"{label}: not a number") from None
                if len(values) != count:
                    raise UrdfError("file", f"{label}: expected {count} number(s)")
                if not all(np.isfinite(values)):
                    raise UrdfError("file", f"{label}: not finite")
                if bound is not None and max(abs(v) for v in values) > bound:
                    raise UrdfError("file", f"{label}: out of range (|x| <= {bound:g})")
                if element.tag == "mass" and values[0] < 0:
                    raise UrdfError("file", f"{label}: negative mass")
                if element.tag == "dynamics" and values[0] < 0:  # viscous / Coulomb friction
                    raise UrdfError("file", f"{label}: negative (friction is >= 0)")
                if (element.tag == "axis" and owner.tag == "joint" and owner.get("type") not in AXISLESS
                        and not max(abs(v) for v in values) > MIN_AXIS):
                    raise UrdfError("file", f"{label}: the axis is zero")
            if element.tag == "inertia":
                _check_inertia(element, where)


def _check_inertia(element, where: str) -> None:
    """No negative moment of inertia ixx, iyy, izz (Pinocchio refuses them with a
    traceback) beyond rounding (icub writes -5.4e-20; :func:`_joint` clamps those to 0).
    Off-diagonal products are taken as written: real robots' files carry slightly
    indefinite inertias that Pinocchio accepts."""
    moments = {k: float(element.get(k, "0")) for k in ("ixx", "iyy", "izz")}
    tolerance = max(INERTIA_ROUNDING * max(abs(x) for x in moments.values()), MIN_INERTIA_ROUNDING)
    for k, x in moments.items():
        if x < -tolerance:
            raise UrdfError("file", f"{where}: <inertia {k}={element.get(k)!r}>: a negative moment of inertia")


def urdf_joint_types(text: str) -> dict[str, str]:
    """URDF joint name -> its type attribute (revolute, continuous, prismatic, fixed, ...)."""
    import xml.etree.ElementTree as ET

    return {j.get("name"): j.get("type") for j in ET.fromstring(text).iter("joint") if j.get("name")}


def urdf_mimics(text: str) -> dict[str, str]:
    """URDF joint name -> the joint its ``<mimic joint=...>`` follows (joints with a mimic only)."""
    import xml.etree.ElementTree as ET

    out = {}
    for j in ET.fromstring(text).iter("joint"):
        m = j.find("mimic")
        if j.get("name") and m is not None:
            out[j.get("name")] = m.get("joint") or "?"
    return out


def one_line(text: str, limit: int = 200) -> str:
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


__all__ = ["UrdfError", "read_urdf_text", "check_numbers", "urdf_joint_types", "urdf_mimics", "one_line", "MAX_URDF_BYTES",
           "MAX_AXIS", "MIN_AXIS", "AXISLESS", "INERTIA_ROUNDING", "MIN_INERTIA_ROUNDING"]
