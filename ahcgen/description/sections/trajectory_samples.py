"""The trajectory sampled at load time: q2d, its two derivatives, lambda_d and Omega
translated to casadi and evaluated at TRAJECTORY_SAMPLES times.  Every value must be a
finite real number (the build checks every tick again; this catches a trajectory wholly
outside Omega's domain, complex values such as (-1)**t, and untranslatable functions,
early, before the derivation)."""
from __future__ import annotations

import numpy as np
import sympy

from ahcgen.description.bounds import MIN_VALID_SAMPLES, TRAJECTORY_SAMPLES
from ahcgen.description.expressions import MAX_MAGNITUDE
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import T, Constraint, Trajectory


def check_trajectory(r: Reader, trajectory: Trajectory, constraint: Constraint,
                     names: tuple[str, ...]) -> None:
    """Translate the trajectory, its two derivatives and Omega to casadi and evaluate
    them at TRAJECTORY_SAMPLES times: every value must be a finite real number."""
    import casadi as ca

    dep = [names[i] for i in constraint.dependent]
    ind = [names[i] for i in constraint.independent]
    t = ca.SX.sym("t")
    q2 = ca.SX.sym("q2", len(ind))
    parts = _trajectory_parts(r, trajectory, dep, ind, t)
    omega_sx = _omega(r, constraint, dep, q2)
    times = np.linspace(0.0, trajectory.duration, TRAJECTORY_SAMPLES)
    values = ca.Function("traj", [t], [p for _, p in parts]).map(TRAJECTORY_SAMPLES)(times[None, :])
    values = values if isinstance(values, (list, tuple)) else [values]
    for (label, _), v in zip(parts, values):
        _check_samples(r, label, np.asarray(v.full()).ravel(), times)
    if constraint.surface is not None:
        return  # no Omega: the surface is checked along the trajectory by the build
    q2_samples = np.vstack([np.asarray(v.full()).ravel() for v in values[:3 * len(ind):3]]) \
        if ind else np.zeros((0, TRAJECTORY_SAMPLES))
    _check_omega_domain(r, omega_sx, q2, q2_samples, dep, trajectory.duration)


def _trajectory_parts(r: Reader, trajectory: Trajectory, dep: list[str], ind: list[str], t) -> list:
    """(label, casadi expression in t) of each q2d, its two derivatives, and each lambda_d."""
    from ahcgen.functions import TranslationError, to_casadi

    parts = []
    for label, exprs, joints in (("q2d", trajectory.q2d, ind), ("lambda_d", trajectory.lambda_d, dep)):
        for name, e in zip(joints, exprs):
            sub = join(join("trajectory", label), name)
            derivatives = [e]
            if label == "q2d":
                d1 = sympy.diff(e, T)
                derivatives += [d1, sympy.diff(d1, T)]
            for order, d in enumerate(derivatives):
                try:
                    parts.append((sub if order == 0 else f"{sub} (derivative {order})", to_casadi(d, {T: t})))
                except TranslationError as exc:
                    r.fail(sub, f"cannot be built{' (derivative %d)' % order if order else ''}: {exc}")
    return parts


def _omega(r: Reader, constraint: Constraint, dep: list[str], q2):
    """Omega(q2) in casadi (empty for a surface constraint)."""
    import casadi as ca

    from ahcgen.functions import TranslationError, to_casadi

    symbols = {constraint.joint_symbols[j]: q2[k] for k, j in enumerate(constraint.independent)}
    omega = []
    for name, e in zip(dep, constraint.omega):
        try:
            omega.append(to_casadi(e, symbols))
        except TranslationError as exc:
            r.fail(join("constraint.omega", name), f"cannot be built: {exc}")
    return ca.vertcat(*omega)


def _check_samples(r: Reader, label: str, v: np.ndarray, times: np.ndarray) -> None:
    """One sampled part: finite and within MAX_MAGNITUDE at every sampled time."""
    key = label.split(" (")[0]
    where = (" in its " + label.split(" (")[1].rstrip(")")) if " (" in label else ""
    if not np.isfinite(v).all():
        k = int(np.argmax(~np.isfinite(v)))
        r.fail(key, f"not a finite real number at t = {times[k]:.6g} s" + where)
    if np.abs(v).max(initial=0.0) > MAX_MAGNITUDE:
        k = int(np.argmax(np.abs(v) > MAX_MAGNITUDE))
        r.fail(key, f"{v[k]:.6g} at t = {times[k]:.6g} s is out of range (|x| <= {MAX_MAGNITUDE:g})" + where)


def _check_omega_domain(r: Reader, omega_sx, q2, q2_samples: np.ndarray, dep: list[str],
                        duration: float) -> None:
    """Omega and its Jacobian finite at MIN_VALID_SAMPLES or more of the sampled q2d.  A
    trajectory mostly outside Omega's domain is refused here; one that leaves it for a
    while is refused by the build, which names the first tick."""
    import casadi as ca

    E = ca.jacobian(omega_sx, q2)
    om, jac = ca.Function("omega", [q2], [omega_sx, ca.vec(E)]).map(TRAJECTORY_SAMPLES)(q2_samples)
    ok = np.isfinite(np.asarray(om.full())).all(axis=0) & np.isfinite(np.asarray(jac.full())).all(axis=0)
    if ok.sum() < MIN_VALID_SAMPLES:
        where = "anywhere" if not ok.any() else f"at only {int(ok.sum())} of"
        r.fail(join("constraint.omega", dep[0]),
               f"not defined {where} along the desired trajectory (trajectory.q2d): Omega "
               f"or its Jacobian is not finite at {'all ' if not ok.any() else ''}"
               f"{TRAJECTORY_SAMPLES} sampled times, t = 0 .. {duration:g} s")


__all__ = ["check_trajectory"]
