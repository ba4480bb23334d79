"""What ``ahcgen simulate --strict`` fails on, for sweeps and CI: the contact lost after the
settling window, a joint limit crossed, or a run that stopped (diverged, a NaN, the state
left the constraint's region, a singular Mbar, MuJoCo unstable).  ``verdict`` gives the
summary's ``strict`` block; the command line exits 1 on ``passed: false`` with ``--strict``."""
from __future__ import annotations

import numpy as np

#: the start's transient may open the contact before this time [s] without failing --strict
SETTLE_S = 0.2


def contact_lost(series: dict, summary: dict) -> np.ndarray:
    """Per tick, whether the contact is lost: MuJoCo, the tool not touching its surface; the
    rigid plant on a surface, f < 0 (the plant pulls, where a real contact would lift off);
    never for a joint-space constraint (bilateral)."""
    t = np.asarray(series["t"])
    if "touching" in series and len(series["touching"]) == len(t):
        return ~np.asarray(series["touching"], dtype=bool)
    if "surface" in summary and len(t):
        return (np.asarray(series["lam"]).reshape(len(t), -1) < 0).any(axis=1)
    return np.zeros(len(t), dtype=bool)


def verdict(result, settle_s: float = SETTLE_S, failure=None) -> dict:
    """``{"passed", "reason", "settle_s", "contact_lost_after_settle_s", "contact_lost_after_settle_first_t",
    "limits_crossed", "stopped"}``; ``reason`` is one line (the reasons joined by "; "),
    None when the run passes.  ``failure``: the SimulationFailure that stopped the run."""
    s, a = result.summary, result.series
    t = np.asarray(a.get("t", ()), dtype=float)
    dt = float(s.get("dt", 0.0))
    reasons = []
    if failure is not None:
        reasons.append(" ".join(f"the run stopped: {failure}".split()))  # one line
    late = contact_lost(a, s) & (t > settle_s) if len(t) else np.zeros(0, dtype=bool)
    lost_s = float(late.sum() * dt)
    first = float(t[late][0]) if late.any() else None
    if late.any():
        what = ("the contact was lost" if "touching" in a
                else "the rigid plant pulled the robot onto the surface (f < 0; a real contact would lift off)")
        reasons.append(f"{what} for {lost_s:.6g} s after the settling window of {settle_s:g} s, "
                       f"first at t = {first:.6g} s")
    limits = s.get("limits") or []
    if limits:
        c = min(limits, key=lambda c: c["first_s"])
        more = f" (and {len(limits) - 1} more)" if len(limits) > 1 else ""
        limit = abs(c["limit"]) if c["bound"] == "abs" else c["limit"]  # |dq|, |tau| <= limit
        bound = {"lower": "lower ", "upper": "upper "}.get(c["bound"], "")
        reasons.append(f"joint {c['joint']} crossed its {bound}{c['kind']} limit {limit:.6g} {c['unit']} at "
                       f"t = {c['first_s']:.6g} s (worst {c['worst']:.6g} {c['unit']}){more}")
    return {"passed": not reasons, "reason": "; ".join(reasons) if reasons else None, "settle_s": float(settle_s),
            "contact_lost_after_settle_s": lost_s, "contact_lost_after_settle_first_t": first,
            "limits_crossed": len(limits), "stopped": failure is not None}


__all__ = ["SETTLE_S", "contact_lost", "verdict"]
