"""Why a run stops: the failure raised, the divergence limits, and the diagnosis of a state
that left the constraint's valid region."""
from __future__ import annotations

import math

import numpy as np

#: a run is declared divergent when one of these is exceeded (inf-norms)
LIMITS = {
    "q2~": 100.0,          # rad or m: far beyond any workspace
    "dq2": 1e4,            # rad/s or m/s
    "lambda~": 1e5,        # times (1 + max |lambda_d|)
    "tau": 1e7,            # N m or N
    "estimate~": 1e9,      # times (1 + max |true parameter|)
}


class SimulationFailure(RuntimeError):
    """The run stopped: ``t``, ``tick``, ``where`` (the quantity / joint), ``why``.
    ``result`` holds the partial time series and summary."""

    def __init__(self, t: float, tick: int, where: str, why: str, result=None):
        self.t, self.tick, self.where, self.why, self.result = t, tick, where, why, result
        super().__init__(f"simulation stopped at t = {t:.6g} s (tick {tick}): {where}: {why}")

    def summary(self) -> dict:
        """The partial run's summary with its ``failure``: when, where and why (what
        ``ahcgen simulate --json`` prints for a run that stopped)."""
        return self.result.summary | {"failure": {"t": self.t, "tick": self.tick, "where": self.where, "why": self.why}}


class Diagnosis:
    """Builds the SimulationFailure of a tick: the time from the tick, the state's joint
    values in ``where`` for plant errors, and the constraint diagnosis appended to ``why``."""

    def __init__(self, spec, independent: list[str], dt: float):
        self.spec, self.independent, self.dt = spec, independent, dt

    def failure(self, k: int, where: str, why: str) -> SimulationFailure:
        return SimulationFailure(k * self.dt, k, where, why)

    def at(self, k: int, where: str, why: str, q2) -> SimulationFailure:
        """A failure at state q2, with what the constraint says about q2."""
        return self.failure(k, where, why + hint(self.spec, q2))

    def plant(self, k: int, exc, q2, note: str = "") -> SimulationFailure:
        """The plant could not be evaluated at q2 (a PlantError)."""
        return self.at(k, where(exc.quantity, q2, self.independent), exc.why + note, q2)


def check_limits(k, diag: Diagnosis, q2, q2t, dq2, lamt, tau, perr, V, names, lam_scale, true_scale) -> None:
    """NaN and divergence checks on what tick k recorded (state q2 for the diagnosis)."""
    checks = (
        ("q2~", q2t, LIMITS["q2~"], names["independent"], "position error"),
        ("dq2", dq2, LIMITS["dq2"], names["independent"], "joint velocity"),
        ("lambda~", lamt, LIMITS["lambda~"] * lam_scale, names["dependent"], "contact force error"),
        ("tau", tau, LIMITS["tau"], names["joints"], "joint torque"),
        ("estimate~", perr, LIMITS["estimate~"] * true_scale, names["parameters"], "parameter error"),
    )
    for label, x, limit, labels, what in checks:
        x = np.asarray(x).reshape(-1)
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            raise diag.at(k, f"{label}[{labels[bad[0]]}]", f"{what} is not a number", q2)
        j = int(np.argmax(np.abs(x))) if x.size else 0
        if x.size and abs(x[j]) > limit:
            raise diag.at(k, f"{label}[{labels[j]}]", f"diverged: {what} {x[j]:.4g} beyond the limit {limit:.3g}", q2)
    if not math.isfinite(V):
        raise diag.at(k, "V", "the Lyapunov function is not a number", q2)


def first_bad(q2, dq2, ind) -> str:
    """The first non-finite entry of the state, as ``q2[joint]`` or ``dq2[joint]``."""
    for label, x in (("q2", q2), ("dq2", dq2)):
        bad = np.flatnonzero(~np.isfinite(x))
        if bad.size:
            return f"{label}[{ind[bad[0]]}]"
    return "state"


def where(quantity, q2, ind) -> str:
    vals = ", ".join(f"{j}={float(v):.6g}" for j, v in zip(ind, np.asarray(q2).reshape(-1)))
    return f"{quantity} at q2 = [{vals}]"


def hint(spec, q2) -> str:
    """Which function of Omega left its domain (sympy on the robot.yaml expressions)."""
    try:
        msg = diagnose_constraint(spec, q2)
    except Exception:  # the diagnosis must never hide the original failure
        return ""
    return f"; {msg}" if msg else ""


def diagnose_constraint(spec, q2) -> str | None:
    import sympy

    c = spec.constraint
    subs = {c.joint_symbols[j]: float(v) for j, v in zip(c.independent, np.asarray(q2).reshape(-1))}
    notes, edge = [], []
    for dep, expr in zip(c.dependent, c.omega):
        name = spec.joint_names[dep]
        for node in sympy.preorder_traversal(expr):
            if isinstance(node, (sympy.acos, sympy.asin)):
                v = complex(node.args[0].evalf(subs=subs))
                fn = type(node).__name__
                if abs(v.real) > 1:
                    notes.append(f"the argument of {fn} in Omega[{name}] is {v.real:.6g}, outside [-1, 1]")
                elif abs(v.real) > 1 - 1e-2:
                    edge.append(f"the argument of {fn} in Omega[{name}] is {v.real:.6g}, near the edge of [-1, 1] "
                                f"(E grows without bound there)")
            elif isinstance(node, sympy.log):
                v = complex(node.args[0].evalf(subs=subs)).real
                if v <= 0:
                    notes.append(f"the argument of log in Omega[{name}] is {v:.6g} <= 0")
            elif isinstance(node, sympy.Pow) and not node.exp.is_integer:
                v = complex(node.base.evalf(subs=subs)).real
                if v < 0:
                    notes.append(f"a fractional power in Omega[{name}] has the negative base {v:.6g}")
    if notes:
        return "the state left the constraint's valid region: " + "; ".join(notes)
    if edge:
        return "the state is at the edge of the constraint's valid region: " + "; ".join(edge)
    return None


# ---- which joint's loop diverged first, and why (docs/gains.md, "When a run diverges") ------

#: a joint's velocity error oscillating tick to tick with a growing amplitude this many
#: ticks in a row is the signature of a sampled loop beyond its limit
OSCILLATION_TICKS = 4
#: the sampled velocity loop diverges at h Kv_jj / Mbar_jj = 2 (ahcgen/gains/sampled.py)
SAMPLING_LIMIT = 2.0


def oscillation_onsets(dq2t) -> list[int | None]:
    """Per joint, the first tick from which its velocity error's tick-to-tick increment
    alternates in sign and grows in magnitude OSCILLATION_TICKS times in a row (None: never)."""
    x = np.asarray(dq2t, dtype=float)
    x = x.reshape(len(x), -1)
    out: list[int | None] = []
    for j in range(x.shape[1]):
        inc = np.diff(x[:, j])
        ok = np.isfinite(inc[1:]) & np.isfinite(inc[:-1])
        floor = 1e-9 * (1.0 + float(np.abs(inc[np.isfinite(inc)]).max(initial=0.0)))  # not rounding noise
        good = ok & (inc[1:] * inc[:-1] < 0) & (np.abs(inc[1:]) > np.abs(inc[:-1])) & (np.abs(inc[:-1]) > floor)
        run, onset = 0, None
        for k, g in enumerate(good):
            run = run + 1 if g else 0
            if run >= OSCILLATION_TICKS:
                onset = k - OSCILLATION_TICKS + 2  # tick of the first increment of the run
                break
        out.append(onset)
    return out


def _loop_ratio(md, ctrl, q, j: int) -> tuple[str, float, float | None] | None:
    """(gain name, h x the joint's loop gain / Mbar_jj at q, the gain that passes) of joint
    j (independent index) for the controller ``ctrl``, or None if it has no velocity gain."""
    dt = float(md.DT)
    config = np.asarray(q, dtype=float) if getattr(md, "CONSTRAINT", "omega") == "surface" \
        else np.asarray(q, dtype=float)[list(md.INDEPENDENT)]
    mjj = float(np.asarray(md.Mbar(config))[j, j])
    if hasattr(ctrl, "Kv"):
        kv = float(np.atleast_2d(ctrl.Kv)[j, j])
        return "Kv", kv * dt / mjj, SAMPLING_LIMIT * mjj / dt
    if hasattr(ctrl, "rho"):  # C2): the per-joint gain is rho Mbar_jj, the ratio rho h
        return "rho", float(ctrl.rho) * dt, SAMPLING_LIMIT / dt
    return None


def round_down(x: float) -> str:
    from ahcgen.gains.sampled import round_down as r

    return r(x)


def divergence_note(series: dict, md, ctrl, independent: list[str]) -> str:
    """``; joint J's loop diverged first (...); likely cause: ...`` for a run that stopped,
    from its recorded series (dq2t, q, t) and the controller's gains; '' before a second
    tick.  Never raises."""
    try:
        dq2t, qs, t = series["dq2t"], series["q"], series["t"]
        if len(t) < 2:
            return ""
        dq2t = np.asarray(dq2t, dtype=float).reshape(len(t), -1)
        onsets = oscillation_onsets(dq2t) if len(t) >= OSCILLATION_TICKS + 3 else [None] * dq2t.shape[1]
        started = [(k, j) for j, k in enumerate(onsets) if k is not None]
        if started:
            # coupled joints oscillate together: of those starting within a few ticks of the
            # first, the one whose own loop ratio is the largest (else the largest error)
            k0 = min(k for k, _ in started)
            near = [(k, j) for k, j in started if k <= k0 + OSCILLATION_TICKS]

            def rank(item):
                k, j = item
                r = _loop_ratio(md, ctrl, qs[k], j)
                return (r[1] if r is not None else 0.0, abs(float(dq2t[-1, j])))

            k, j = max(near, key=rank)
            how = f"a tick-to-tick oscillation of its velocity error growing from t = {t[k]:.6g} s"
        else:  # no oscillation: the joint with the largest velocity error, relative to its peers
            last = np.where(np.isfinite(dq2t[-1]), np.abs(dq2t[-1]), np.inf)
            j, k = int(np.argmax(last)), len(t) - 1
            how = (f"the largest velocity error at t = {t[k]:.6g} s, "
                   + ("without a sampling oscillation" if len(t) >= OSCILLATION_TICKS + 3
                      else "too few ticks to see an oscillation"))
        note = f"; joint {independent[j]}'s loop diverged first ({how})"
        ratio = _loop_ratio(md, ctrl, qs[k], j)
        if ratio is not None:
            name, r, passes = ratio
            expr = "Kv h / Mbar_jj" if name == "Kv" else "rho h (its gain rho Mbar_jj over Mbar_jj)"
            if r >= SAMPLING_LIMIT:
                return note + (f"; likely cause: its sampled velocity loop {expr} = {r:.3g} at t = {t[k]:.6g} s "
                               f"exceeds the sampling limit 2 ({name} <= {round_down(passes)} for this joint passes; "
                               f"docs/gains.md, or gains: auto)")
            if started:
                return note + (f"; likely cause: the sampled loop beyond its limit through the coupling of the "
                               f"joints or the force loop ({expr} = {r:.3g} < 2 on this joint alone: lower Kf, "
                               f"Kv or rho, or the control period; docs/gains.md)")
            return note + (f"; likely cause: not the sampling ({expr} = {r:.3g} < 2): the initial estimate or "
                           f"gains too low to hold the error (docs/gains.md)")
        return note
    except Exception:  # the diagnosis must never hide the original failure
        return ""


def explain(exc: SimulationFailure, note: str) -> SimulationFailure:
    """Append ``note`` to the failure's ``why`` (and its message)."""
    if note:
        exc.why += note
        exc.args = (f"simulation stopped at t = {exc.t:.6g} s (tick {exc.tick}): {exc.where}: {exc.why}",)
    return exc


__all__ = ["SimulationFailure", "Diagnosis", "LIMITS", "check_limits", "first_bad", "diagnose_constraint",
           "divergence_note", "oscillation_onsets", "explain"]
