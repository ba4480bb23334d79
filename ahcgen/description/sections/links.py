"""robot.yaml ``links`` (DH robots): one mass, centre of mass and inertia per joint; each
inertia physical (positive definite, triangle inequalities)."""
from __future__ import annotations

import numpy as np

from ahcgen.description.bounds import MAX_INERTIA, MAX_LENGTH, MAX_MASS, MIN_MASS, TOLERANCE
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import Inertia, freeze_mat


def read_links(r: Reader, value, n: int) -> list[Inertia]:
    items = r.sequence(value, "links")
    if len(items) != n:
        r.fail("links", f"expected {n} entries (one per joint), got {len(items)}")
    return [read_link(r, item, join("links", i)) for i, item in enumerate(items)]


def read_link(r: Reader, value, key: str) -> Inertia:
    link = r.mapping(value, key, required=("mass", "com", "inertia"))
    mass = r.number(link["mass"], join(key, "mass"), positive=True, limit=MAX_MASS,
                    minimum=MIN_MASS, unit=" kg")
    com = r.vector(link["com"], join(key, "com"), 3, limit=MAX_LENGTH, unit=" m")
    inertia = read_inertia_matrix(r, link["inertia"], join(key, "inertia"))
    return Inertia(mass=mass, com=com, inertia_com=freeze_mat(inertia))


def read_inertia_matrix(r: Reader, value, key: str) -> np.ndarray:
    """Inertia about the COM; xy, xz, yz are the matrix entries (URDF's ixy...).
    Must be physical: positive definite and the principal moments satisfy the
    triangle inequalities."""
    entries = r.mapping(value, key, required=("xx", "yy", "zz"), optional=("xy", "xz", "yz"))
    e = {k: r.number(entries.get(k, 0.0), join(key, k), limit=MAX_INERTIA, unit=" kg m^2")
         for k in ("xx", "yy", "zz", "xy", "xz", "yz")}
    inertia = np.array([[e["xx"], e["xy"], e["xz"]],
                        [e["xy"], e["yy"], e["yz"]],
                        [e["xz"], e["yz"], e["zz"]]])
    moments = np.linalg.eigvalsh(inertia)
    if moments[0] <= 0:
        r.fail(key, "not positive definite (principal moments "
                    f"{', '.join(f'{x:.6g}' for x in moments)})")
    a, b, c = moments
    if a + b < c * (1 - TOLERANCE):
        r.fail(key, f"not physical: principal moments {a:.6g} + {b:.6g} < {c:.6g} "
                    "(triangle inequality)")
    return inertia


__all__ = ["read_links", "read_link", "read_inertia_matrix"]
