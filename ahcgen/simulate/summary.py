"""The summary of a run (errors, the parameter error, the Lyapunov function against its
sample-and-hold tolerance, the residual of (2.3)) and its human-readable form."""
from __future__ import annotations

import numpy as np

from .limits import format_limits, limit_report

#: V may rise over tick k by at most its sample-and-hold bound (see ``recorder.hold_bound``)
#: times V_TOL_FACTOR, plus V_TOL_REL * V(0) for rounding
V_TOL_FACTOR = 2.0
V_TOL_REL = 1e-12


def summarize(a, opts, spec, Kf, dt, basis, wall, complete, setup=0.0):
    """The summary of the series ``a`` (a dict of arrays, see recorder.SERIES).  ``wall``: the
    seconds of the closed loop; ``setup``: those of constructing the controller before it
    (the C backend's compile on first use, ~0 once cached)."""
    t = a["t"]
    N = len(t)
    out = {
        "robot": spec.name, "plant": getattr(opts, "plant", "rigid"), "controller": opts.controller,
        "backend": opts.backend,
        "force_feedback": opts.force_feedback, "force_law": spec.force_law.law, "complete": complete,
        "dt": dt, "duration": float(t[-1]) if N else 0.0, "ticks": N,
        "initial_error": opts.initial_error, "param_scale": opts.param_scale,
        "Kf": Kf.tolist() if Kf.size > 1 else float(Kf[0, 0]),
        "wall_seconds": wall, "compile_seconds": setup,
    }
    if N == 0:
        return out
    out |= _errors(a, basis)
    out["V"] = _lyapunov(a["V"], a["hold"], opts.controller)
    if out["plant"] == "rigid":  # (2.3) and the algebraic loop exist on the rigid plant only
        tau_scale = 1.0 + float(np.abs(a["tau"]).max())
        out["residual_2_3"] = {"max": float(a["residual"].max()), "relative": float(a["residual"].max() / tau_scale)}
        out["force_loop_mismatch"] = float(a["loop"].max())
    if spec.constraint.kind == "surface":
        out["surface"] = _surface(a)
        # the rigid plant never lifts off; where it pulls (f < 0) a real contact would have
        out["contact_lost_s"] = out["surface"]["pulling_ticks"] * dt
    else:
        out["contact_lost_s"] = 0.0  # a joint-space constraint is bilateral
    if getattr(spec, "motion", None) is not None:  # a task trajectory: path_err, orientation_err
        from .task_space import task_errors

        out |= task_errors(a, spec)
    out["limits"] = limit_report(a, spec)  # docs/limits.md
    out["limits_given"] = any(lim.any() for lim in spec.limits or ())
    return out


def _surface(a) -> dict:
    """On a surface: lambda is the contact force f in newtons; how far q left the surface;
    the ticks where f < 0 (the rigid plant pulls; a real contact would lift off there)."""
    t, f = a["t"], a["lam"].reshape(len(a["t"]), -1)
    pulling = (f < 0).any(axis=1)
    return {"force_unit": "N", "max_abs_phi": float(a["phi"].max()),
            "pulling_ticks": int(pulling.sum()),
            "pulling_first_t": float(t[pulling][0]) if pulling.any() else None,
            "pulling_last_t": float(t[pulling][-1]) if pulling.any() else None,
            "force_min": float(f.min()), "force_max": float(f.max())}


def _errors(a, basis) -> dict:
    """Position, velocity, force and parameter errors: initial, max, final."""
    t = a["t"]
    N = len(t)

    def norms(x):
        return np.linalg.norm(x.reshape(N, -1), axis=1)

    q2n, dq2n = norms(a["q2t"]), norms(a["dq2t"])
    lamn = norms(a["lam"] - a["lam_d"])
    tail = t >= 0.8 * t[-1]
    out = {}
    out["q2_err"] = {"initial": float(q2n[0]), "max": float(q2n.max()), "final": float(q2n[-1]),
                     "final_over_initial": float(q2n[-1] / q2n[0]) if q2n[0] > 0 else None}
    out["dq2_err"] = {"initial": float(dq2n[0]), "max": float(dq2n.max()), "final": float(dq2n[-1])}
    out["lambda_err"] = {"initial": float(lamn[0]), "max": float(lamn.max()), "final": float(lamn[-1]),
                         "steady_max": float(lamn[tail].max()),
                         "steady_rms": float(np.sqrt(np.mean(lamn[tail] ** 2))), "steady_window_s": [float(0.8 * t[-1]), float(t[-1])],
                         # the desired force's own size over the same window, for the warning below
                         "steady_desired_rms": float(np.sqrt(np.mean(norms(a["lam_d"])[tail] ** 2)))}
    out["param_err"] = {"initial": float(a["perr"][0]), "final": float(a["perr"][-1])}
    if basis is not None:
        out["param_err"] |= {"identifiable_initial": float(a["perr_id"][0]),
                             "identifiable_final": float(a["perr_id"][-1]),
                             "identifiable_dimension": int(basis.shape[1]), "dimension": int(basis.shape[0])}
    return out


def _lyapunov(V, hold, controller: str) -> dict:
    """V's rises per tick against the sample-and-hold tolerance (recorder.hold_bound)."""
    dV = np.diff(V)
    tol = V_TOL_FACTOR * hold[:dV.size] + V_TOL_REL * V[0]
    excess = dV - tol
    return {"initial": float(V[0]), "final": float(V[-1]),
            "max_rise_per_tick": float(dV.max()) if dV.size else 0.0,
            "max_excess_over_tolerance": float(excess.max()) if dV.size else 0.0,
            "tolerance": f"per tick: {V_TOL_FACTOR:g} x the first-order sample-and-hold bound "
                         f"h/2 |s'X' dtau| + h/2 |theta~' Gamma d(dtheta)| + h^2/2 dtheta' Gamma dtheta, "
                         f"+ {V_TOL_REL:g} V(0)",
            "tolerance_max": float(tol.max()) if dV.size else 0.0,
            "rose": bool(dV.size and excess.max() > 0),
            "ticks_rising_beyond_tolerance": int(np.sum(excess > 0)),
            "ticks_rising": int(np.sum(dV > 0)),
            # Theorems 3.2 and 3.5: V non-increasing for the Lagrange and Newton-Euler laws
            "claimed_non_increasing": controller in ("lagrange", "newton-euler")}


def format_summary(s: dict) -> str:
    """The human-readable summary printed by ``ahcgen simulate``."""
    lines = _header_lines(s)
    if "q2_err" not in s:
        return "\n".join(lines)
    lines += _tracking_lines(s)
    if "residual_2_3" in s:
        r = s["residual_2_3"]
        lines.append(f"  residual of (2.3) M ddq + C dq + G - tau - A' lambda: max {r['max']:.3g} "
                     f"({r['relative']:.3g} relative to max |tau|)")
    if "path_err" in s:
        from .task_space import format_task

        lines += format_task(s)
    if "limits" in s:
        lines += format_limits(s["limits"], s.get("limits_given", True))
    if "surface" in s:
        lines += _surface_lines(s)
    if "strict" in s:
        v = s["strict"]
        lines.append("  --strict: passes" if v["passed"] else f"  --strict would fail: {v['reason']}")
    return "\n".join(lines)


def _header_lines(s: dict) -> list[str]:
    """What ran: robot, controller, backend, feedback, force law, plant, ticks and times."""
    return [f"{s['robot']}: {s['controller']} controller ({s['backend']} backend), "
            f"{s['force_feedback']} force feedback, {s.get('force_law', 'paper')} force law, Kf = {s['Kf']}"
            + (f", {s['plant']} plant" if s.get("plant", "rigid") != "rigid" else ""),
            f"  {s['ticks'] - 1} ticks of {s['dt']:g} s = {s['duration']:g} s simulated in {s['wall_seconds']:.2f} s"
            + (f" (+ {s['compile_seconds']:.2f} s compiling or loading the C backend)"
               if s.get("backend") == "c" and s.get("compile_seconds", 0.0) >= 0.5 else "") + ";"
            f" initial error {s['initial_error']:g} per joint, estimate = parameters of {s['param_scale']:g} x nominal"]


#: a steady force error beyond this fraction of the desired force is a warning in the summary
STEADY_FORCE_WARNING = 0.25
#: a final position error beyond this fraction of the initial one is a warning in the summary
POSITION_WARNING = 0.5


def _tracking_lines(s: dict) -> list[str]:
    """The errors of motion, force and estimate, and V against its tolerance."""
    q, d, lm, p, V = s["q2_err"], s["dq2_err"], s["lambda_err"], s["param_err"], s["V"]
    ratio = q["final_over_initial"]
    lines = [
        f"  |q2~|     initial {q['initial']:.4g}  max {q['max']:.4g}  final {q['final']:.4g}"
        + (f"  ({100 * ratio:.3g}% of initial)" if ratio is not None else ""),
        f"  |dq2~|    max {d['max']:.4g}  final {d['final']:.4g}",
        f"  |{'f~| (N)' if 'surface' in s else 'lambda~|'} max {lm['max']:.4g}  final {lm['final']:.4g}  "
        f"steady (last 20%) max {lm['steady_max']:.4g}  rms {lm['steady_rms']:.4g}",
        f"  |theta~|  initial {p['initial']:.4g}  final {p['final']:.4g}",
    ]
    if ratio is not None and ratio > POSITION_WARNING:
        lines.append(f"  warning: the motion has not converged: the final position error is "
                     f"{100 * ratio:.3g}% of the initial one; a longer run, or the estimate, gains and "
                     f"friction (docs/simulate.md)")
    desired = lm["steady_desired_rms"]
    if desired > 0 and lm["steady_rms"] > STEADY_FORCE_WARNING * desired:
        unit = " N" if "surface" in s else ""
        lines.append(f"  warning: the force has not settled: its error over the last 20% (rms "
                     f"{lm['steady_rms']:.4g}{unit}) is {100 * lm['steady_rms'] / desired:.3g}% of the desired "
                     f"force (rms {desired:.4g}{unit}); a longer run, or the estimate and gains (docs/simulate.md)")
    if "identifiable_initial" in p:
        lines.append(f"  |theta~| in the {p['identifiable_dimension']} identifiable of {p['dimension']} directions: "
                     f"initial {p['identifiable_initial']:.4g}  final {p['identifiable_final']:.4g}")
    claim = "" if V["claimed_non_increasing"] else (" (not claimed monotone on the soft-contact plant)" if "mujoco" in s
                                                    else " (not claimed monotone for this controller)")
    lines.append(f"  V         initial {V['initial']:.6g}  final {V['final']:.6g}; rose on {V['ticks_rising']} ticks, "
                 f"largest rise {V['max_rise_per_tick']:.3g}; beyond the sample-and-hold tolerance: "
                 + ("ON %d TICKS" % V["ticks_rising_beyond_tolerance"] if V["rose"] else "never") + claim)
    return lines


def _surface_lines(s: dict) -> list[str]:
    """The contact force on a surface, and the soft contact's numbers on the MuJoCo plant."""
    su = s["surface"]
    lines = [f"  contact force f in [{su['force_min']:.4g}, {su['force_max']:.4g}] N; "
             f"max |phi| {su['max_abs_phi']:.3g}"]
    if "mujoco" in s:
        mj = s["mujoco"]
        lines.append(f"  MuJoCo contact k = {mj['stiffness']:g} N/m, zeta = {mj['damping_ratio']:g}, "
                     f"mu = {mj['friction']:g}; {mj['substeps']} steps of {mj['timestep']:g} s per tick; "
                     f"force noise {mj['force_noise']:g} N")
        lines.append(f"  steady force error (mean, signed) {', '.join(f'{x:.4g}' for x in mj['force_steady_mean_error'])} N; "
                     f"penetration steady {mj['penetration_steady_mean']:.3g} m (f/k = {mj['penetration_f_over_k']:.3g} m)")
        lines.append(f"  contact lost on {mj['liftoff_ticks']} ticks ({mj['contact_lost_s']:g} s"
                     + (f", t = {mj['liftoff_first_t']:g} .. {mj['liftoff_last_t']:g} s)" if mj["liftoff_ticks"] else ")")
                     + f"; {mj['liftoff_ticks_after_0.2s']} after t = 0.2 s")
    elif su["pulling_ticks"]:
        lines.append(f"  warning: f < 0 on {su['pulling_ticks']} ticks (t = {su['pulling_first_t']:g} .. "
                     f"{su['pulling_last_t']:g} s): the rigid plant pulls the robot onto the surface there; "
                     f"a real contact would lift off")
    return lines


__all__ = ["summarize", "format_summary", "V_TOL_FACTOR", "V_TOL_REL"]
