"""The requested task at the control ticks: the contact point p_d(t) and, when the task
fixes it, the contact frame's roll, pitch, yaw rpy_d(t), each with its first two time
derivatives (docs/surfaces.md, "Task-space motion").

- expressions in t: differentiated symbolically (sympy), evaluated by one casadi map;
- waypoints: straight segments, each traversed from rest to rest with the 9th-order
  polynomial time law s(tau) = 126 tau^5 - 420 tau^6 + 540 tau^7 - 315 tau^8 + 70 tau^9
  (zero velocity, acceleration, jerk and snap at both ends, so the motion is four times
  continuously differentiable through the stops, and the desired accelerations are
  smooth); each segment's duration is the shortest that keeps |v| <= speed and
  |a| <= accel;
- a CSV of sampled poses: an interpolating spline of degree 5 (scipy) through the
  positions and the unwrapped roll, pitch, yaw of the quaternions.

After the last waypoint (or sample) the target rests where it ended.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import sympy

from ..description.schema import T
from ..description.task import EXPRESSIONS, FILE, WAYPOINTS, Task
from ..functions import to_casadi

#: the rest-to-rest law: peak of ds/dtau (at tau = 1/2) and of |d2s/dtau2| (at
#: tau = 1/2 -+ sqrt(7)/14, where the jerk vanishes) on tau in [0, 1]
PEAK_VELOCITY = 630.0 / 256.0
_TAU_A = 0.5 - np.sqrt(7.0) / 14.0
PEAK_ACCEL = float(abs(2520.0 * _TAU_A ** 3 * (_TAU_A - 1.0) ** 3 * (2.0 * _TAU_A - 1.0)))


@dataclass(frozen=True)
class TargetSamples:
    """(N, 3) arrays at the ticks t (N,); rpy and its derivatives None when free."""

    t: np.ndarray
    p: np.ndarray
    dp: np.ndarray
    ddp: np.ndarray
    rpy: np.ndarray | None = None
    drpy: np.ndarray | None = None
    ddrpy: np.ndarray | None = None


def _expressions(exprs, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ts = ca.SX.sym("t")
    d1 = [sympy.diff(e, T) for e in exprs]
    d2 = [sympy.diff(e, T) for e in d1]
    cols = [ca.vertcat(*[to_casadi(e, {T: ts}) for e in es]) for es in (exprs, d1, d2)]
    f = ca.Function("target", [ts], cols).map(len(t))
    return tuple(np.asarray(x.full()).T.reshape(len(t), len(exprs)) for x in f(t[None, :]))


def segment_durations(task: Task) -> np.ndarray:
    """Each waypoint segment's duration: the shortest rest-to-rest law within speed and accel."""
    pts = np.asarray(task.waypoints, dtype=float)
    L = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    return np.maximum(PEAK_VELOCITY * L / task.speed, np.sqrt(PEAK_ACCEL * L / task.accel))


def waypoint_duration(task: Task) -> float:
    return float(segment_durations(task).sum())


def rest_to_rest(tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """s, ds/dtau, d2s/dtau2 of the rest-to-rest law (tau clipped to [0, 1])."""
    x = np.clip(tau, 0.0, 1.0)
    s = x ** 5 * (126 - 420 * x + 540 * x ** 2 - 315 * x ** 3 + 70 * x ** 4)
    ds = 630 * x ** 4 * (1 - x) ** 4
    dds = 2520 * x ** 3 * (x - 1) ** 3 * (2 * x - 1)
    return s, ds, dds


def _waypoints(task: Task, t: np.ndarray):
    pts = np.asarray(task.waypoints, dtype=float)
    Ts = segment_durations(task)
    starts = np.r_[0.0, np.cumsum(Ts)[:-1]]
    p = np.repeat(pts[-1][None, :], len(t), axis=0)
    dp, ddp = np.zeros_like(p), np.zeros_like(p)
    for i, (t0, Ti) in enumerate(zip(starts, Ts)):
        last = i == len(Ts) - 1
        sel = (t >= t0) & ((t < t0 + Ti) | last & (t <= t0 + Ti))
        if not sel.any():
            continue
        s, ds, dds = rest_to_rest((t[sel] - t0) / Ti)
        d = pts[i + 1] - pts[i]
        p[sel] = pts[i] + s[:, None] * d
        dp[sel] = (ds / Ti)[:, None] * d
        ddp[sel] = (dds / Ti ** 2)[:, None] * d
    return p, dp, ddp


def quaternion_rpy(qx, qy, qz, qw) -> np.ndarray:
    """(N, 3) roll, pitch, yaw with R = Rz(y) Ry(p) Rx(r), unwrapped along the rows."""
    x, y, z, w = (np.asarray(a, dtype=float) for a in (qx, qy, qz, qw))
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.unwrap(np.stack([roll, pitch, yaw], axis=1), axis=0)


def _spline(ts: np.ndarray, values: np.ndarray, t: np.ndarray):
    from scipy.interpolate import make_interp_spline

    k = 5 if len(ts) >= 6 else 3
    sp = make_interp_spline(ts, values, k=k, axis=0)
    tt = np.minimum(t, ts[-1])
    hold = t > ts[-1] + 1e-9 * max(1.0, ts[-1])  # after the last sample (not its rounding)
    out = [sp(tt), sp(tt, 1), sp(tt, 2)]
    out[1][hold] = 0.0
    out[2][hold] = 0.0
    return tuple(np.asarray(o, dtype=float) for o in out)


def target_samples(task: Task, t: np.ndarray) -> TargetSamples:
    """The task at the times t (the ticks of the trajectory)."""
    t = np.asarray(t, dtype=float)
    rpy = None
    if task.kind == EXPRESSIONS:
        p, dp, ddp = _expressions(task.position, t)
    elif task.kind == WAYPOINTS:
        p, dp, ddp = _waypoints(task, t)
    else:
        assert task.kind == FILE
        rows = np.asarray(task.samples, dtype=float)
        p, dp, ddp = _spline(rows[:, 0], rows[:, 1:4], t)
        if rows.shape[1] == 8:
            rpy = _spline(rows[:, 0], quaternion_rpy(*rows[:, 4:8].T), t)
    if task.rpy is not None:
        rpy = _expressions(task.rpy, t)
    if rpy is None:
        return TargetSamples(t, p, dp, ddp)
    return TargetSamples(t, p, dp, ddp, *rpy)


__all__ = ["TargetSamples", "target_samples", "waypoint_duration", "segment_durations", "quaternion_rpy", "rest_to_rest"]
