"""A run against a task trajectory (docs/surfaces.md, "Task-space motion"): the contact
point of the simulated q against the requested path, in metres (``path_err``), the contact
frame's orientation against the requested one in rad (``orientation_err``), and the
figure's panel of the path on the surface."""
from __future__ import annotations

import numpy as np


def _kinematics(spec):
    from ..motion.task_solve import Kinematics

    cache = spec.motion.__dict__.setdefault("_kinematics", {})
    if "kin" not in cache:
        cache["kin"] = Kinematics(spec)
    return cache["kin"]


def realised(spec, q: np.ndarray, t: np.ndarray):
    """(p (K, 3) realised, p_d (K, 3) requested, angle (K,) between the realised contact
    frame and the requested one (orientation free: the planned one, the frame along the
    solved motion)) at the run's ticks; after the trajectory's end the last pose."""
    from ..motion.task_solve import rotation_angle, rpy_matrices

    kin = _kinematics(spec)
    sol = spec.motion.solution
    K = len(t)
    k = np.minimum(np.rint(np.asarray(t) / spec.trajectory.dt).astype(int), len(sol.t) - 1)
    p, R = kin.fk.map(K)(np.asarray(q, dtype=float).reshape(K, -1).T)
    p = np.asarray(p.full()).T
    R = np.asarray(R.full()).reshape(3, K, 3).transpose(1, 0, 2)
    target = sol.target
    if target.rpy is not None:
        Rd = rpy_matrices(target.rpy[k])
    else:  # orientation free: against the planned one, the contact frame along the solution
        _, Rd = kin.fk.map(K)(sol.q[k].T)
        Rd = np.asarray(Rd.full()).reshape(3, K, 3).transpose(1, 0, 2)
    return p, target.p[k], rotation_angle(np.einsum("nji,njk->nik", Rd, R))


def task_errors(a, spec) -> dict:
    """{"path_err": {initial, final, steady_rms, max} (m), "orientation_err": the same (rad)};
    steady: the last 20 % of the run, as lambda_err's."""
    t = a["t"]
    p, pd, angle = realised(spec, a["q"], t)
    a["task_p"], a["task_pd"], a["task_angle"] = p, pd, angle  # for the figure's panels
    tail = t >= 0.8 * t[-1]

    def stats(e):
        return {"initial": float(e[0]), "final": float(e[-1]),
                "steady_rms": float(np.sqrt(np.mean(e[tail] ** 2))), "max": float(e.max())}

    out = {"path_err": stats(np.linalg.norm(p - pd, axis=1))}
    out["orientation_err"] = stats(angle)
    return out


def format_task(s: dict) -> list[str]:
    if "path_err" not in s:
        return []
    e, o = s["path_err"], s["orientation_err"]
    lines = [f"  path (contact point - requested, m)  initial {e['initial']:.4g}  max {e['max']:.4g}  "
             f"final {e['final']:.4g}  steady (last 20%) rms {e['steady_rms']:.4g}"]
    lines.append(f"  orientation (rad)  initial {o['initial']:.4g}  max {o['max']:.4g}  final {o['final']:.4g}  "
                 f"steady rms {o['steady_rms']:.4g}")
    return lines


def plot_path(ax, result) -> None:
    """The contact point's path on the surface, requested against realised, in the two
    principal directions of the requested path (metres)."""
    a = result.series
    p, pd = a["task_p"], a["task_pd"]
    centre = pd.mean(axis=0)
    _, _, vt = np.linalg.svd(pd - centre, full_matrices=False)
    if vt.shape[0] < 2:
        vt = np.eye(3)[:2]
    u, v = vt[0], vt[1]
    ax.plot((pd - centre) @ u, (pd - centre) @ v, "--", color="k", lw=1.2, label="requested")
    ax.plot((p - centre) @ u, (p - centre) @ v, color="C1", lw=1.0, label="realised")
    ax.plot([(p[0] - centre) @ u], [(p[0] - centre) @ v], "o", color="C1", ms=4)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("contact point on the surface (m)", fontsize=10)
    ax.set_xlabel(f"along ({u[0]:.2f}, {u[1]:.2f}, {u[2]:.2f})")
    ax.set_ylabel(f"along ({v[0]:.2f}, {v[1]:.2f}, {v[2]:.2f})")
    ax.legend(fontsize=8)


def plot_path_error(ax, result) -> None:
    a = result.series
    p, pd, angle = a["task_p"], a["task_pd"], a["task_angle"]
    ax.semilogy(a["t"], np.maximum(np.linalg.norm(p - pd, axis=1), 1e-12), lw=1.0, label="|p - p_d| (m)")
    ax.semilogy(a["t"], np.maximum(angle, 1e-12), lw=1.0, label="orientation (rad)")
    ax.set_title("task-space errors", fontsize=10)
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=8)


__all__ = ["realised", "task_errors", "format_task", "plot_path", "plot_path_error"]
