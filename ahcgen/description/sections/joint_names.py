"""Joint names (DH rows, a URDF's moving joints): identifiers, not reserved, not repeated."""
from __future__ import annotations

import keyword
import re

from ahcgen.description.expressions import RESERVED_NAMES
from ahcgen.description.reader import Reader

JOINT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def check_joint_names(r: Reader, names: list[str], keys: list[str]) -> None:
    """Each joint name an identifier, not reserved, not repeated."""
    seen = set()
    for name, key in zip(names, keys):
        if not JOINT_NAME.match(name) or keyword.iskeyword(name):
            r.fail(key, f"joint name {name!r} is not a valid identifier")
        if name in RESERVED_NAMES:
            r.fail(key, f"joint name {name!r} is reserved (t, pi and function names)")
        if name in seen:
            r.fail(key, f"duplicate joint name {name!r}")
        seen.add(name)


__all__ = ["check_joint_names", "JOINT_NAME"]
