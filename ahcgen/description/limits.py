"""Joint limits: position, velocity and effort per joint (docs/limits.md).

Two sources, merged key by key: the URDF's ``<limit lower upper velocity effort>`` (read
here from the XML: Pinocchio's model holds defaults for joints without one, and no
source), and robot.yaml's ``joints: {NAME: {lower, upper, velocity, effort}}``, which
overrides the URDF.  A DH robot has limits only from robot.yaml.  Every limit is optional;
a continuous URDF joint has no position limit.  Units: rad, rad/s, N m for revolute
joints; m, m/s, N for prismatic ones.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ahcgen.description.schema import PRISMATIC

#: robot.yaml ``joints.<NAME>`` keys this module reads
LIMIT_KEYS = ("lower", "upper", "velocity", "effort")
#: where a limit came from, as messages name it
URDF, YAML = "URDF", "robot.yaml"
KINDS = ("position", "velocity", "effort")


@dataclass(frozen=True)
class JointLimits:
    """The limits of one joint; None = no limit.  ``sources`` names, per key of
    LIMIT_KEYS that is set, where it came from (URDF or robot.yaml)."""

    lower: float | None = None
    upper: float | None = None
    velocity: float | None = None  # |dq| <= velocity
    effort: float | None = None  # |tau| <= effort
    sources: tuple[tuple[str, str], ...] = ()

    def source(self, key: str) -> str:
        return dict(self.sources).get(key, "")

    def any(self) -> bool:
        return any(getattr(self, k) is not None for k in LIMIT_KEYS)

    def as_dict(self) -> dict:
        return {k: getattr(self, k) for k in LIMIT_KEYS}


def merge(urdf: dict | None, yaml: dict | None) -> JointLimits:
    """One joint's limits: the URDF's values (``{key: float}``), overridden key by key by
    robot.yaml's."""
    values, sources = {}, {}
    for origin, given in ((URDF, urdf or {}), (YAML, yaml or {})):
        for k, v in given.items():
            values[k], sources[k] = v, origin
    return JointLimits(**values, sources=tuple(sorted(sources.items())))


def units(kind: str) -> dict[str, str]:
    """Units of a joint's position, velocity and effort (revolute or prismatic)."""
    if kind == PRISMATIC:
        return {"position": "m", "velocity": "m/s", "effort": "N"}
    return {"position": "rad", "velocity": "rad/s", "effort": "N m"}


def crossings(names, limits, t, q=None, dq=None, tau=None) -> list[dict]:
    """Where the series (ticks x joints, robot order; None = not recorded) cross the joints'
    limits: one entry per joint and kind, in joint order then position, velocity, effort:
    ``{"joint", "kind", "first_s", "worst", "worst_s", "limit", "bound", "source", "unit"}`` with
    ``bound`` "lower", "upper" or "abs" (|x| above the limit), ``worst`` the value furthest
    beyond it (signed), ``limit`` the limit crossed there."""
    import numpy as np

    t = np.asarray(t, dtype=float)
    out = []
    for j, (name, lim) in enumerate(zip(names, limits)):
        checks = []
        if q is not None:
            x = np.asarray(q, dtype=float)[:, j]
            if lim.lower is not None:
                checks.append(("position", "lower", lim.lower, lim.lower - x, x))
            if lim.upper is not None:
                checks.append(("position", "upper", lim.upper, x - lim.upper, x))
        for kind, series in (("velocity", dq), ("effort", tau)):
            limit = getattr(lim, kind)
            if series is not None and limit is not None:
                x = np.asarray(series, dtype=float)[:, j]
                checks.append((kind, "abs", limit, np.abs(x) - limit, x))
        for kind, bound, limit, excess, x in checks:
            over = excess > 0
            if not over.any():
                continue
            k_first, k_worst = int(np.argmax(over)), int(np.argmax(excess))
            key = {"lower": "lower", "upper": "upper"}.get(bound, kind)
            out.append({"joint": name, "kind": kind, "bound": bound, "first_s": float(t[k_first]),
                        "worst": float(x[k_worst]), "worst_s": float(t[k_worst]),
                        "limit": float(limit if bound != "abs" else np.copysign(limit, x[k_worst])),
                        "source": lim.source(key)})
    order = {k: i for i, k in enumerate(KINDS)}
    return sorted(out, key=lambda c: (names.index(c["joint"]), order[c["kind"]]))


def describe(crossing: dict, unit: str) -> str:
    """``j4 reaches -3.12 rad at t = 2.35 s, below its lower limit -3.0718 rad (URDF)``."""
    c = crossing
    what = {"lower": "below its lower limit", "upper": "above its upper limit",
            "abs": f"beyond its {c['kind']} limit"}[c["bound"]]
    first = f"; first crossed at t = {c['first_s']:.6g} s" if c["first_s"] != c["worst_s"] else ""
    value = "" if c["kind"] == "position" else f"{c['kind']} " if c["kind"] == "velocity" else "torque "
    return (f"{c['joint']} reaches {value}{c['worst']:.6g} {unit} at t = {c['worst_s']:.6g} s, {what} "
            f"{c['limit']:.6g} {unit} ({c['source']}{first})")


class LimitSyntaxError(ValueError):
    """A URDF ``<limit>`` attribute that is not a finite number: (joint, attribute, text)."""

    def __init__(self, joint: str, attribute: str, text: str):
        self.joint, self.attribute, self.text = joint, attribute, text
        super().__init__(f"joint {joint!r}: <limit {attribute}={text!r}>: not a finite number")


def urdf_limits(text: str) -> dict[str, dict[str, float]]:
    """``{joint name: {key: value}}`` from the URDF's ``<limit>`` elements.  Revolute and
    prismatic joints give lower/upper when written (a missing one is no limit, not urdfdom's
    default 0), except lower = upper = 0 (a joint that could not move: "not given", as
    many published URDFs write it); continuous joints never have a position limit.
    velocity and effort are taken when > 0 (a zero means "not given" likewise)."""
    import xml.etree.ElementTree as ET

    out: dict[str, dict[str, float]] = {}
    root = ET.fromstring(text)  # urdf.check_numbers parsed it already
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        element = joint.find("limit")
        if name is None or element is None or kind not in ("revolute", "prismatic", "continuous"):
            continue
        given = {}
        for attr in LIMIT_KEYS:
            raw = element.get(attr)
            if raw is None:
                continue
            try:
                x = float(raw)
            except ValueError:
                raise LimitSyntaxError(name, attr, raw) from None
            if not math.isfinite(x):
                raise LimitSyntaxError(name, attr, raw)
            if attr in ("lower", "upper") and kind == "continuous":
                continue
            if attr in ("velocity", "effort") and x <= 0:
                continue
            given[attr] = x
        if given.get("lower") == 0.0 and given.get("upper") == 0.0:  # lower = upper = 0: not given
            del given["lower"], given["upper"]
        out[name] = given
    return out


__all__ = ["JointLimits", "LIMIT_KEYS", "KINDS", "URDF", "YAML", "merge", "units", "urdf_limits", "crossings", "describe",
           "LimitSyntaxError"]
