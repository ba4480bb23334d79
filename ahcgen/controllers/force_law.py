"""The force law: the bracket u of K = J1(q)' u that every controller adds to its torque as
[K; -E'K] (docs/theory.md sections 8-9).

``paper``   u = Kf (f - f_d) - f                                       (3.5), (3.11), (3.17)
``integral`` u = Kf (f - f_d) - f + sat(Ki z),   z' = f - f_d           (section 9.3)

with sat the clamp to [-f_max, f_max] per entry and z' set to zero while the clamp holds
and the error pushes further out (conditional integration), or while the contact is open,
f <= lift_off, unless Ki z > 0 is still unwinding toward zero (section 9.5).  The caller integrates z from tick to tick like the parameter
estimate (z_{k+1} = z_k + h z'_k); z is in the units of lambda times seconds (N s on a
surface).  Every bracket is in the range of J1', so X'[K; -E'K] = 0 and the motion part,
the Lyapunov functions and Theorems 3.2 and 3.5 are untouched.

This module has the symbolic bracket (what the kernels compute) and the design of the
integral law's default gains at build (section 9.4: what the generated DEFAULT_GAINS hold).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.schema import INTEGRAL, RobotSpec

#: the integral law's run-time gains, in the kernel's (and the C gains struct's) order;
#: lift_off only where the contact is unilateral (robot.yaml force_law.lift_off not null)
INTEGRAL_GAINS = ("Ki", "f_max")
LIFT_OFF = "lift_off"


def gain_names(spec: RobotSpec) -> tuple[str, ...]:
    """The force law's own gains (besides Kf) in the kernels of ``spec``."""
    law = spec.force_law
    if not law.integral:
        return ()
    return INTEGRAL_GAINS + ((LIFT_OFF,) if law.lift_off is not None else ())


def gain_symbols(spec: RobotSpec) -> dict[str, ca.SX]:
    nd = spec.n - spec.m
    return {"Ki": ca.SX.sym("Ki", nd), "f_max": ca.SX.sym("f_max", nd), LIFT_OFF: ca.SX.sym(LIFT_OFF)}


@dataclass(frozen=True)
class Bracket:
    u: ca.SX  # (n-m,) the bracket, in the units of the measured force
    z: ca.SX | None  # the integral state (a step input), None for the paper law
    dz: ca.SX | None  # its rate (a step output)


def bracket(spec: RobotSpec, Kf: ca.SX, lam: ca.SX, lam_d: ca.SX, g: dict[str, ca.SX]) -> Bracket:
    """u of K = force_map u for the law of ``spec`` (section 9.3, 9.5)."""
    e = lam - lam_d
    u = ca.mtimes(Kf, e) - lam  # (3.5)
    if spec.force_law.law != INTEGRAL:
        return Bracket(u, None, None)
    nd = spec.n - spec.m
    z = ca.SX.sym("z", nd)
    Ki, f_max = g["Ki"], g["f_max"]
    iz = Ki * z  # diagonal Ki
    sat = ca.fmin(ca.fmax(iz, -f_max), f_max)  # |Ki z| <= f_max                    (section 9.5)
    # conditional integration: no growth while saturated and pushed further out
    held = ca.lt(0, e) * (1 - ca.lt(iz, f_max)) + ca.lt(e, 0) * (1 - ca.lt(-f_max, iz))
    dz = e * (1 - held)
    if spec.force_law.lift_off is not None:
        # the contact is open: frozen, but for unwinding a positive correction (which would
        # hold the tool off the surface) toward zero                                (section 9.5)
        open_ = 1 - ca.lt(g[LIFT_OFF], lam)
        dz = dz * (1 - open_ * (1 - ca.lt(0, iz)))
    return Bracket(u + sat, z, dz)


# ---- the integral law's default gains (section 9.4) ------------------------------------------

#: samples of the desired trajectory the design looks at (plus both ends)
DESIGN_SAMPLES = 200
#: f_max when robot.yaml does not give it: this many times max_t |f_d| (at least F_MAX_FLOOR)
F_MAX_FACTOR = 2.0
F_MAX_FLOOR = 1.0


@dataclass(frozen=True)
class ForceGains:
    """The force law's default gains as generated into model.DEFAULT_GAINS, and how they
    were chosen (one line for the build's progress output)."""

    law: str
    Kf: object = None  # integral: the law's Kf (replaces gains.Kf's default); paper: None
    Ki: tuple[float, ...] = ()
    f_max: tuple[float, ...] = ()
    lift_off: float | None = None
    design: str = ""

    def owned(self) -> dict:
        """The default gains this law owns, by name: under the integral law Kf (replacing
        gains.Kf), Ki, f_max and lift_off (where the contact is unilateral); none for the
        paper law, whose Kf is gains.Kf."""
        if self.law != INTEGRAL:
            return {}
        out = {"Kf": self.Kf, "Ki": self.Ki, "f_max": self.f_max}
        if self.lift_off is not None:
            out[LIFT_OFF] = self.lift_off
        return out


def design(spec: RobotSpec, ck, M: ca.SX, q: ca.SX, path=None) -> ForceGains:
    """The integral law's defaults: Kf = 1; Ki = zeta omega_c / (2 (1 + 2 zeta theta)) with
    omega_c = sqrt(k_c / m_n), m_n the largest effective mass along the surface normals on
    the desired trajectory and theta = omega_c h (section 9.4); on an explicit Omega (a
    rigid joint-space constraint, no contact stiffness) the stiff limit of the same rule,
    Ki = 1 / (4 h).  f_max = 2 max_t |f_d|.  Values in robot.yaml override these.
    ``path``: the desired configuration of every tick (gains.along.DesiredPath, shared with
    the build), read at the design's samples; computed when not given."""
    law = spec.force_law
    if not law.integral:
        return ForceGains(law.law)
    nd = spec.n - spec.m
    h = float(spec.trajectory.dt)
    if path is None:
        from ..gains.along import desired_path

        path = desired_path(ck)
    ticks, t, lam_d = _samples(spec, path)
    if law.Ki is not None:
        Ki, how = law.Ki, "Ki from robot.yaml"
    elif spec.constraint.kind == "surface":
        qs = path.config[ticks]  # the desired configurations at the design's samples
        mob = ca.Function("mobility", [q], [_normal_mobility(ck, M, q)]).map(len(ticks))(qs.T)
        mob = np.asarray(mob.full()).reshape(nd, len(ticks), nd).transpose(1, 0, 2)
        # the softest mode: the smallest eigenvalue of J M^-1 J' (1/kg) over the samples
        inv_mass = min(float(np.linalg.eigvalsh(x).min()) for x in mob)
        m_n = 1.0 / inv_mass
        k_c, zeta = spec.contact.stiffness, spec.contact.damping_ratio
        omega = float(np.sqrt(k_c / m_n))
        theta = omega * h
        ki = _round(zeta * omega / (2.0 * (1.0 + 2.0 * zeta * theta)))
        Ki = (ki,) * nd
        how = (f"Ki = {ki:.4g} 1/s from k_c = {k_c:.4g} N/m, m_n = {m_n:.4g} kg (largest along the "
               f"trajectory), zeta = {zeta:.3g}, h = {h:.4g} s: omega_c = {omega:.4g} rad/s, theta = {theta:.3g}")
    else:
        Ki = (_round(0.25 / h),) * nd
        how = f"Ki = 1/(4h) = {Ki[0]:.4g} 1/s (rigid joint-space constraint: the stiff limit)"
    if law.f_max is not None:
        f_max = law.f_max
    else:
        f_max = tuple(_round(max(F_MAX_FACTOR * float(np.abs(lam_d[:, i]).max()), F_MAX_FLOOR))
                      for i in range(nd))
    Kf = 1.0 if law.Kf is None else law.Kf  # its shape is the loader's check
    return ForceGains(law.law, Kf, tuple(float(x) for x in Ki), tuple(float(x) for x in f_max),
                      law.lift_off, f"integral force law: {how}; f_max = {_fmt(f_max)}")


def _normal_mobility(ck, M: ca.SX, q: ca.SX) -> ca.SX:
    """J M(q)^-1 J' with J = dphi/dq at q (the inverse effective mass along the normals)."""
    (phi,) = ca.substitute([ck.phi], [ck.config], [q])
    J = ca.jacobian(phi, q)
    return ca.mtimes(J, ca.solve(M, J.T))


def _samples(spec: RobotSpec, path):
    """The design's ticks (DESIGN_SAMPLES + 1, evenly spaced, both ends), their times and
    lambda_d there ((S, n-m), from the build's desired motion ``path``)."""
    tr = spec.trajectory
    ticks = np.unique(np.linspace(0, tr.n_ticks - 1, DESIGN_SAMPLES + 1).round().astype(int))
    t = ticks * float(tr.dt)
    return ticks, t, np.asarray(path.lam_d[ticks])


def _round(x: float) -> float:
    """Four significant digits: a default gain is a design choice, not a measurement."""
    return float(f"{x:.4g}")


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.4g}" for x in v) + "]"


__all__ = ["Bracket", "bracket", "gain_names", "gain_symbols", "ForceGains", "design", "INTEGRAL_GAINS", "LIFT_OFF"]
