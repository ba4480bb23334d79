"""robot.yaml ``force_law``: paper | integral | {law, Kf, Ki, f_max, lift_off} (docs/theory.md
section 9)."""
from __future__ import annotations

from ahcgen.description.bounds import FORCE_LAW_KEYS, MAX_GAIN
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import FORCE_LAWS, PAPER, SURFACE, Constraint, ForceLaw
from ahcgen.description.sections.gains import read_gain_matrix, read_positive_diagonal


def default_lift_off(constraint: Constraint) -> float | None:
    """The integral force law's lift-off force when robot.yaml gives none: 0 N on a surface
    (a unilateral contact), none for an explicit Omega (bilateral; docs/theory.md 9.6)."""
    return 0.0 if constraint.kind == SURFACE else None


def read_force_law(r: Reader, value, n_dep: int, constraint: Constraint) -> ForceLaw:
    """Ki and f_max: a positive scalar or one per dependent joint; lift_off: a force (null:
    a bilateral constraint, never frozen; default 0 on a surface)."""
    if isinstance(value, str):
        value = {"law": value}
    f = r.mapping(value, "force_law", required=("law",), optional=FORCE_LAW_KEYS)
    law = r.string(f["law"], "force_law.law")
    if law not in FORCE_LAWS:
        r.fail("force_law.law", f"must be one of {', '.join(FORCE_LAWS)}, got {law!r}")
    if law == PAPER and set(f) - {"law"}:
        extra = sorted(set(f) - {"law"})[0]
        r.fail(join("force_law", extra), "only the integral law has gains (the paper law's Kf is gains.Kf)")
    out = {"law": law}
    if "Kf" in f:
        out["Kf"] = read_gain_matrix(r, f["Kf"], "force_law.Kf", n_dep)
    for k in ("Ki", "f_max"):
        if k in f and f[k] != "auto":
            out[k] = read_positive_diagonal(r, f[k], join("force_law", k), n_dep)
    if "lift_off" in f:
        out["lift_off"] = (None if f["lift_off"] is None else
                           r.number(f["lift_off"], "force_law.lift_off", limit=MAX_GAIN))
    else:
        out["lift_off"] = default_lift_off(constraint)
    return ForceLaw(**out)


__all__ = ["read_force_law", "default_lift_off"]
