"""The sampled-loop check of ``ahcgen build`` (docs/gains.md, "The sampled loop").

With the torque held over the control period h, the velocity loop of joint j,
Mbar_jj ds_j = -Kv_jj s_j + ..., advances as s_j <- (1 - h Kv_jj / Mbar_jj) s_j per tick:
stable only for h Kv_jj / Mbar_jj < 2.  Coupled through Mbar the condition is on the
eigenvalues of h Mbar^-1 Kv.  The Newton-Euler law C1)-C3) feeds back -rho Mbar_hat s
(3.16), its per-joint gain rho Mbar_jj: the ratio is rho h on every joint."""
from __future__ import annotations

import math

import numpy as np

from ..description.schema import gain_matrix
from ..errors import InputError
from .along import check_inertia

#: the sampled velocity loop diverges at h Kv_jj / Mbar_jj = 2 (period-2 oscillation)
SAMPLING_LIMIT = 2.0
#: the smaller dt a refusal suggests is this fraction of the largest h at the checked ticks
DT_MARGIN = 0.8


def round_down(x: float, digits: int = 3) -> str:
    """x rounded down to ``digits`` significant digits (a bound that passes as printed)."""
    if not x > 0 or not math.isfinite(x):
        return f"{x:.3g}"
    e = math.floor(math.log10(x)) - digits + 1
    return f"{math.floor(x / 10 ** e * (1 - 1e-12)) * 10 ** e:.{max(-e, 0)}f}"


def loop_ratios(Kv: np.ndarray, Mbar: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-joint ratios h Kv_jj / Mbar_jj (S, m) and the coupled loop's largest eigenvalue
    of h Mbar^-1 Kv (S,), for Mbar (S, m, m)."""
    diag = np.einsum("sjj->sj", Mbar)
    per_joint = h * np.diag(Kv)[None, :] / diag
    # one stacked LAPACK call each (the same routine per sample as a loop, ~10x less overhead)
    coupled = np.linalg.eigvals(np.linalg.solve(Mbar, Kv)).real.max(axis=1) * h
    return per_joint, coupled


def passing_gain(Kv: np.ndarray, j: int, Mbar: np.ndarray, h: float, steps: int = 30) -> float:
    """The largest Kv_jj (the rest of Kv kept) with h Kv_jj / Mbar_jj < 2 and every
    eigenvalue of h Mbar^-1 Kv < 2 along the samples: bisection below the per-joint bound
    2 min_t Mbar_jj / h (the eigenvalues grow with Kv_jj)."""
    hi = SAMPLING_LIMIT * float(np.einsum("sjj->sj", Mbar)[:, j].min()) / h

    def ok(x):
        K = Kv.copy()
        K[j, j] = x
        return loop_ratios(K, Mbar, h)[1].max() < SAMPLING_LIMIT

    if ok(hi * (1 - 1e-9)):
        return hi
    lo = 0.0
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def _no_single_gain(Kv: np.ndarray, per_joint: np.ndarray, coupled: np.ndarray, h: float) -> str:
    """The advice when no positive Kv_jj passes (the other joints break the limit too):
    every ratio scales with h and with Kv, so the factor on the whole Kv that passes at
    these ticks, and a smaller h (with DT_MARGIN: a new dt samples other ticks)."""
    worst = max(float(per_joint.max()), float(coupled.max()))
    factor = SAMPLING_LIMIT / worst
    return (f"no positive Kv for this joint alone passes (the other joints' loops break the limit too): "
            f"trajectory.dt <= {round_down(DT_MARGIN * h * factor)} s passes with these gains, or Kv scaled "
            f"by {round_down(factor)}")


def check_sampled_loops(spec, along, controllers, origin) -> list[str]:
    """InputError for the first controller (registry order) whose gains break the sampled
    loop somewhere along the trajectory; else one progress line per checked gain."""
    h = float(spec.trajectory.dt)
    if len(along.t) == 0:  # nowhere finite: the table refuses the trajectory, naming the tick
        return []
    check_inertia(spec, along)
    names = [spec.joint_names[j] for j in spec.constraint.independent]
    m = spec.m
    notes = []
    diag = along.diagonal
    for d in controllers:
        g = spec.gains.for_controller(d.name)
        if "Kv" in d.constructor_gains:
            key = origin(spec.gains, d.name, "Kv")
            Kv = gain_matrix(g.Kv, m)
            per_joint, coupled = loop_ratios(Kv, along.Mbar, h)
            k, j = np.unravel_index(int(np.argmax(per_joint)), per_joint.shape)
            r = float(per_joint[k, j])
            if not r < SAMPLING_LIMIT:
                bound = passing_gain(Kv, j, along.Mbar, h)
                head = (f"{d.name}: joint {names[j]}'s velocity loop Kv h / Mbar_jj = {r:.3g} at t = "
                        f"{along.t[k]:.6g} s exceeds the sampling limit 2 (h = trajectory.dt = {h:g} s); ")
                if bound > 0:
                    raise InputError(spec.source, key, head + f"Kv <= {round_down(bound)} for this joint passes")
                raise InputError(spec.source, key, head + _no_single_gain(Kv, per_joint, coupled, h))
            kc = int(np.argmax(coupled))
            c = float(coupled[kc])
            if not c < SAMPLING_LIMIT:
                M = along.Mbar[kc]
                w, V = np.linalg.eig(np.linalg.solve(M, Kv))
                vec = np.abs(V[:, int(np.argmax(w.real))])
                jc = int(np.argmax(vec * np.sqrt(np.diag(M))))
                raise InputError(spec.source, key,
                                 f"{d.name}: the coupled velocity loop h Mbar^-1 Kv has the eigenvalue {c:.3g} "
                                 f"at t = {along.t[kc]:.6g} s, mostly joint {names[jc]}, beyond the sampling "
                                 f"limit 2 (every h Kv_jj / Mbar_jj < 2, but Mbar couples the joints); "
                                 f"Kv scaled by {round_down(SAMPLING_LIMIT / c)} passes")
            notes.append(f"{d.name}: sampled velocity loop max h Kv_jj / Mbar_jj = {r:.3g} (joint {names[j]}), "
                         f"coupled max eig(h Mbar^-1 Kv) = {c:.3g}, limit 2")
        if "rho" in d.constructor_gains:
            key = origin(spec.gains, d.name, "rho")
            r = float(g.rho) * h  # (rho Mbar_jj) h / Mbar_jj: every joint, every time
            j = int(np.argmin(diag.min(axis=0)))
            if not r < SAMPLING_LIMIT:
                raise InputError(spec.source, key,
                                 f"{d.name}: joint {names[j]}'s velocity loop (rho Mbar_jj) h / "
                                 f"Mbar_jj = rho h = {r:.3g} at t = {along.t[0]:.6g} s exceeds the "
                                 f"sampling limit 2 (the same on every joint: C2) feeds back rho Mbar_hat s); "
                                 f"rho < {SAMPLING_LIMIT / h:.6g} passes")
            notes.append(f"{d.name}: sampled velocity loop rho h = {r:.3g} on every joint, limit 2")
    return notes + friction_notes(spec, along, names)


def friction_notes(spec, along, names) -> list[str]:
    """A warning where an independent joint's viscous friction damps it faster than the tick,
    h Fv_j / Mbar_jj >= SAMPLING_LIMIT somewhere along the trajectory: a digital controller
    compensating Fv dq with the velocity held over the tick destabilizes that joint once its
    estimate exceeds the true Fv (the plant damps within the tick, the compensation does
    not), and `ahcgen simulate` integrates such ticks in several RK4 steps (docs/simulate.md).
    A warning, not an error: the friction is the robot's (a URDF's <dynamics damping>)."""
    h = float(spec.trajectory.dt)
    fv = spec.friction_nominal()[list(spec.constraint.independent), 0]
    if not fv.any():
        return []
    ratio = h * fv[None, :] / along.diagonal  # (S, m)
    k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
    r = float(ratio[k, j])
    if r < SAMPLING_LIMIT:
        return []
    return [f"warning: joint {names[j]}'s viscous friction damps it faster than the tick: h Fv / Mbar_jj = "
            f"{r:.3g} at t = {along.t[k]:.6g} s (>= {SAMPLING_LIMIT:g}); friction compensation that "
            f"over-estimates Fv destabilizes this joint at h = {h:g} s, and simulate integrates its ticks "
            f"in several steps (friction: {{from_urdf: false}} or joints.{names[j]}.viscous to change it)"]


__all__ = ["SAMPLING_LIMIT", "check_sampled_loops", "friction_notes", "loop_ratios", "passing_gain", "round_down"]
