"""robot.yaml ``contact: {stiffness: N/m, damping_ratio, friction: mu}`` (the simulated
contact), each optional and bounded (CONTACT_BOUNDS)."""
from __future__ import annotations

from ahcgen.description.bounds import CONTACT_BOUNDS
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import Contact


def read_contact(r: Reader, value) -> Contact:
    c = r.mapping(value, "contact", optional=tuple(CONTACT_BOUNDS))
    out = {}
    for k, (low, high) in CONTACT_BOUNDS.items():
        if k in c:
            x = r.number(c[k], join("contact", k), positive=low > 0)
            if not low <= x <= high:
                r.fail(join("contact", k), f"must be in [{low:g}, {high:g}], got {x:g}")
            out[k] = x
    return Contact(**out)


__all__ = ["read_contact"]
