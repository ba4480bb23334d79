"""The joint limits the closed loop crosses (docs/limits.md): the recorded q, dq and tau of
a run against the robot's position, velocity and effort limits, for the summary."""
from __future__ import annotations

from ahcgen.description.limits import crossings, units


def limit_report(a: dict, spec) -> list[dict]:
    """``[{"joint", "kind", "first_s", "worst", "worst_s", "limit", "bound", "source"}]`` in joint
    order (empty when nothing is crossed or the robot has no limits)."""
    if not spec.limits or not any(lim.any() for lim in spec.limits) or not len(a["t"]):
        return []
    N = len(a["t"])

    def series(key):
        x = a.get(key)
        if x is None or x.dtype == object or x.size != N * spec.n:
            return None
        return x.reshape(N, spec.n)

    found = crossings(list(spec.joint_names), spec.limits, a["t"], series("q"), series("dq"), series("tau"))
    for c in found:
        c["unit"] = units(spec.joints[spec.joint_names.index(c["joint"])].kind)[c["kind"]]
    return found


def format_limits(report: list[dict], given: bool) -> list[str]:
    """Lines of the text summary (none when the robot has no limits)."""
    if not report:
        return ["  joint limits: none crossed"] if given else []
    lines = [f"  joint limits CROSSED ({len(report)}):"]
    for c in report:
        unit = c["unit"]
        bound = {"lower": "lower limit", "upper": "upper limit", "abs": "limit"}[c["bound"]]
        lines.append(f"    {c['joint']} {c['kind']}: first at t = {c['first_s']:.6g} s; worst {c['worst']:.6g} {unit} "
                     f"at t = {c['worst_s']:.6g} s ({bound} {c['limit']:.6g} {unit}, {c['source']})")
    return lines


__all__ = ["limit_report", "format_limits"]
