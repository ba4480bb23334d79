"""What the build says about a task trajectory, and the samples file of the generated
package (docs/surfaces.md, "Task-space motion")."""
from __future__ import annotations

import io

import numpy as np


def motion_file(path) -> bytes:
    """motion.npy: (N, 3n + n-m) float64 rows [q, dq, ddq (robot order), lam_d] (numpy's
    .npy format, version 1.0; the same input gives the same bytes)."""
    rows = np.hstack([path.q, path.dq, path.ddq, path.lam_d]).astype("<f8")
    out = io.BytesIO()
    np.lib.format.write_array(out, np.ascontiguousarray(rows), version=(1, 0), allow_pickle=False)
    return out.getvalue()


def closest_limit(spec, q: np.ndarray, t: np.ndarray) -> tuple[str, float, float] | None:
    """(joint, distance to its nearer position limit, time) of the closest approach."""
    best = None
    for j, lim in enumerate(spec.limits or ()):
        for bound, sign in ((lim.lower, 1.0), (lim.upper, -1.0)):
            if bound is None:
                continue
            d = sign * (q[:, j] - bound)
            k = int(np.argmin(d))
            if best is None or d[k] < best[1]:
                best = (spec.joint_names[j], float(d[k]), float(t[k]))
    return best


def task_report(spec, path) -> list[str]:
    sol = spec.motion.solution
    lines = [f"task: the largest error of the solved path {sol.position_error:.3g} m"
             + (f", {sol.orientation_error:.3g} rad" if sol.target.rpy is not None else " (orientation free)")]
    if spec.motion.ranking:
        shown = "; ".join(f"{names} {rel:.3g}" for names, rel in spec.motion.ranking[:6])
        more = len(spec.motion.ranking) - 6
        lines.append(f"dependent: auto: by sigma_min(J1)/sigma_max(J) along the path: {shown}"
                     + (f"; {more} more" if more > 0 else "") + f" -> {spec.motion.ranking[0][0]}")
    near = closest_limit(spec, sol.q, sol.t)
    if near is not None:
        lines.append(f"task: closest approach to a joint limit: {near[0]}, {near[1]:.4g} at t = {near[2]:.6g} s")
    return lines
