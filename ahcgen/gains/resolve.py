"""robot.yaml's gains -> every controller's own gains (docs/gains.md, "Which value wins"):
a per-controller key, else a shared key written in robot.yaml, else ``auto``'s value, else
the default.  Controller names and their gains are checked against the registry here (the
loader does not know the controllers)."""
from __future__ import annotations

from dataclasses import fields, replace

import numpy as np

from ..controllers import CONTROLLERS, BY_NAME
from ..description.schema import GAIN_NAMES, Gains, RobotSpec
from ..errors import InputError

#: the value fields of Gains (not the bookkeeping ones)
VALUE_FIELDS = GAIN_NAMES  # the value fields of Gains (description/schema.py)


def check_sections(spec: RobotSpec) -> None:
    """Every ``gains.<controller>`` names a controller and only gains it takes."""
    shared = VALUE_FIELDS + ("auto",)
    for name, values in spec.gains.per_controller:
        if name not in BY_NAME:
            allowed = ", ".join(shared + tuple(c.name for c in CONTROLLERS))
            raise InputError(spec.source, f"gains.{name}", f"unknown key (allowed: {allowed})")
        takes = BY_NAME[name].constructor_gains
        for k, _ in values:
            if k not in takes:
                raise InputError(spec.source, f"gains.{name}.{k}",
                                 f"the {name} controller has no gain {k} (its gains: {', '.join(takes)})")


def origin(gains: Gains, controller: str, key: str) -> str:
    """The robot.yaml key a controller's gain came from, for messages."""
    if key in dict(dict(gains.per_controller).get(controller, ())):
        return f"gains.{controller}.{key}"
    if gains.auto is not None and key not in gains.given:
        return "gains.auto"
    return f"gains.{key}"


def gamma_diagonal(spec: RobotSpec, c) -> np.ndarray:
    """Controller ``c``'s Gamma diagonal in its block layout (``c.gamma_blocks``): a scalar
    fits every controller; a list has one entry per parameter, or, for a controller with
    several equal blocks (Newton-Euler's one per link), one block's entries for all.
    InputError naming the key the value came from otherwise."""
    gamma = np.asarray(spec.gains.for_controller(c.name).Gamma, dtype=float).ravel()
    total = sum(c.gamma_blocks)
    if gamma.size == 1:
        return np.full(total, float(gamma[0]))
    if gamma.size == c.gamma_blocks[0] and len(c.gamma_blocks) > 1:
        return np.tile(gamma, len(c.gamma_blocks))
    if gamma.size != total:
        raise InputError(spec.source, origin(spec.gains, c.name, "Gamma"),
                         f"a list must have {total} entries for the {c.name} controller "
                         f"(or be a scalar), it has {gamma.size}")
    return gamma


def bandwidths_used(spec: RobotSpec, designed: dict[str, float], bandwidth) -> str:
    """The bandwidths the automatic gains were designed at (``designed``: auto_gains'
    second result), where the sampled-loop limit lowered the one asked for (docs/gains.md):
    what `ahcgen build` prints."""
    from .auto import DEFAULT_BANDWIDTH

    asked, h = float(bandwidth or DEFAULT_BANDWIDTH), float(spec.trajectory.dt)
    parts = []
    for laws, w in (("Lagrange, table and computed torque", designed["lagrange"]),
                    ("Newton-Euler", designed["newton_euler"])):
        parts.append(f"{laws} at {w:.4g} rad/s" + ("" if w >= asked else
                                                   f" (lowered from {asked:g}: the sampled loop at dt = {h:g} s)"))
    return "automatic gains designed for " + "; ".join(parts)


def resolve_gains(spec: RobotSpec, cm, reg, progress=lambda _m: None, along=None) -> RobotSpec:
    """The spec with ``gains.resolved`` filled (unchanged when robot.yaml has neither
    ``auto`` nor per-controller sections).  ``along``: the derivation's AlongTrajectory with
    the regressors (computed here when not given)."""
    g = spec.gains
    check_sections(spec)
    if g.auto is None and not g.per_controller:
        return spec
    auto: dict[str, dict] = {}
    if g.auto is not None:
        from .along import along_trajectory
        from .auto import DEFAULT_BANDWIDTH, auto_gains

        progress(f"{spec.name}: automatic gains at the bandwidth "
                 f"{g.auto.bandwidth or DEFAULT_BANDWIDTH:g} rad/s (Mbar along the trajectory)")
        if along is None or along.W is None:
            along = along_trajectory(spec, cm, reg, regressors=True)
        along = along.finite()
        if len(along.t) == 0:
            raise InputError(spec.source, "gains.auto", "Mbar is not finite anywhere along the desired "
                             "trajectory (trajectory.q2d): nothing to compute the gains from")
        from .along import check_inertia

        check_inertia(spec, along)
        auto, designed = auto_gains(spec, along, reg, CONTROLLERS, g.auto.bandwidth)
        _check_auto(spec, auto)
        progress(f"{spec.name}: {bandwidths_used(spec, designed, g.auto.bandwidth)}")
    per = {name: dict(values) for name, values in g.per_controller}
    resolved = []
    for d in CONTROLLERS:
        vals = {}
        for k in VALUE_FIELDS:
            if k in per.get(d.name, {}):
                vals[k] = per[d.name][k]
            elif k in g.given:
                vals[k] = getattr(g, k)
            elif k in auto.get(d.name, {}):
                vals[k] = auto[d.name][k]
            else:
                vals[k] = getattr(g, k)
        resolved.append((d.name, Gains(**vals, given=tuple(VALUE_FIELDS))))
    return replace(spec, gains=replace(g, resolved=tuple(resolved)))


def _check_auto(spec: RobotSpec, auto: dict[str, dict]) -> None:
    """Every automatic gain entry is finite and > 0 (the generated code divides by Gamma);
    a degenerate model (a parameter the trajectory never excites, a zero inertia) is
    refused in one line instead of printing an infinite constant."""
    import math

    for name, vals in auto.items():
        for k, v in vals.items():
            entries = v if isinstance(v, tuple) else (v,)
            bad = [x for x in entries if not (math.isfinite(x) and x > 0)]
            if bad:
                raise InputError(spec.source, "gains.auto", f"{name}: the automatic {k} has the entry {bad[0]:g} "
                                 "(not a finite positive number: the model is degenerate along the trajectory); "
                                 "give the gains in robot.yaml")


def shared_defaults(gains: Gains) -> dict:
    """model.DEFAULT_GAINS: each gain of the first controller (registry order) that takes
    it; robot.yaml's shared values when nothing is per-controller or automatic."""
    out = {}
    for k in VALUE_FIELDS:
        for d in CONTROLLERS:
            if k in d.constructor_gains:
                out[k] = getattr(gains.for_controller(d.name), k)
                break
        else:
            out[k] = getattr(gains, k)
    return out


def controller_defaults(gains: Gains) -> dict:
    """model.CONTROLLER_GAINS: {controller: {gain: default}} for the gains each takes."""
    return {d.name: {k: getattr(gains.for_controller(d.name), k) for k in d.constructor_gains}
            for d in CONTROLLERS}


assert set(VALUE_FIELDS) <= {f.name for f in fields(Gains)}

__all__ = ["check_sections", "origin", "resolve_gains", "shared_defaults", "controller_defaults", "VALUE_FIELDS"]
