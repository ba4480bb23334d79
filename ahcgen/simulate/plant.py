"""The true constrained plant (2.3), (2.5)-(2.6), independent of the controllers' estimates.

The inertial quantities come from Pinocchio on the robot's own chain with the nominal
parameters of robot.yaml: M(q) from ``crba``, C(q, dq) dq + G(q) from
``nonLinearEffects``, and the residual check from ``rnea``.  Only the constraint
q1 = Omega(q2) and its Jacobians E, F come from the generated model (they are the
constraint's definition, checked against finite differences in the model tests).

With ddq = X ddq2 + a_b, a_b = P [F dq2; 0] (2.2), premultiplying (2.3) by X' removes
the force (X' A' = 0):

    Mbar ddq2 = X' (tau - C dq - G - M a_b),   Mbar = X' M X            (2.6)

and the q1 rows of (2.3) give the multiplier (A' = P [I; -E'], so its q1 rows are I):

    lambda = [M ddq + C dq + G - tau]_q1                                (2.5)
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ahcgen.description.pinocchio_model import to_pinocchio
from ahcgen.description.schema import RobotSpec
from ahcgen.symbolic.friction import coulomb_law_numeric

#: condition number of Mbar beyond which the plant refuses to integrate
MBAR_CONDITION_LIMIT = 1e12

try:  # numpy's linalg gufuncs without the per-call wrapper overhead (~20 us -> ~2 us)
    from numpy.linalg import _umath_linalg as _ul

    def _solve(a, b):
        return _ul.solve1(a, b)

    def _eigvalsh(a):
        return _ul.eigvalsh_lo(a)
except (ImportError, AttributeError):  # pragma: no cover
    def _solve(a, b):
        try:
            return np.linalg.solve(a, b)
        except np.linalg.LinAlgError:
            return np.full(b.shape, np.nan)

    _eigvalsh = np.linalg.eigvalsh


class PlantError(ArithmeticError):
    """The plant cannot be evaluated at a state; ``quantity`` names what failed."""

    def __init__(self, quantity: str, why: str):
        self.quantity, self.why = quantity, why
        super().__init__(f"{quantity}: {why}")


@dataclass
class PlantState:
    """Everything the plant computes at one state (q2, dq2) under one torque."""

    q: np.ndarray  # full, robot order
    dq: np.ndarray
    ddq: np.ndarray
    ddq2: np.ndarray
    lam: np.ndarray  # (n-m,) the contact force under ``tau`` as measured (f in N on a surface)
    E: np.ndarray
    X: np.ndarray  # (n, m), robot order
    M: np.ndarray
    nle: np.ndarray  # C(q, dq) dq + G(q) (+ Fv dq + Fc sgn(dq) with joint friction)
    Mbar: np.ndarray
    lam_joint: np.ndarray  # (n-m,) the joint-space multiplier lambda of (2.5)


class Plant:
    """The constrained robot: ``evaluate(q2, dq2, tau)`` gives ddq2 and lambda."""

    def __init__(self, spec: RobotSpec, model):
        self.spec = spec
        self.model = model  # the generated model module (for Omega, E, F only)
        self.pin = to_pinocchio(spec)
        # joint friction and rotor inertia (docs/theory.md section 10): Ia in Pinocchio's armature (crba
        # and rnea add it), Fv dq + Fc sgn(dq) added to the nonlinear effects
        f = spec.friction_nominal()
        self.pin.armature = f[:, 2].copy()
        self._fv, self._fc = f[:, 0].copy(), f[:, 1].copy()
        self._friction = bool(f[:, :2].any())
        self._eps = spec.friction.coulomb_smoothing
        self.data = self.pin.createData()
        self.n, self.m = spec.n, spec.m
        self.dep = list(spec.constraint.dependent)
        self.ind = list(spec.constraint.independent)
        if tuple(self.dep) != tuple(model.DEPENDENT) or tuple(self.ind) != tuple(model.INDEPENDENT):
            raise ValueError("the generated model's joint partition differs from the robot description")
        self._X = np.zeros((self.n, self.m))
        self._X[self.ind] = np.eye(self.m)
        self._q = np.zeros(self.n)
        self._lower = np.tril_indices(self.n, -1)
        self.surface = getattr(model, "CONSTRAINT", "omega") == "surface"
        if self.surface:  # the Newton seed of q1: the surface configuration at t = 0
            q = np.zeros(self.n)
            q[self.ind] = model.desired(0.0)[0]
            q[self.dep] = model.GUESS
            self._q1 = model.project(q)[self.dep]

    # ---- the constraint (2.1)-(2.2) ----------------------------------------------------
    def full(self, x1, x2) -> np.ndarray:
        x = np.empty(self.n)
        x[self.dep], x[self.ind] = x1, x2
        return x

    def constraint(self, q2, dq2):
        """q, dq, E, F, X at the constrained state; PlantError when Omega (or the projection
        onto the surface), E or F fail."""
        md = self.model
        q = self._q.copy()
        q[self.ind] = q2
        try:
            if self.surface:  # q1 solved on the surface from the last state's q1: no drift
                q[self.dep] = self._q1
                q = md.project(q)
                self._q1 = q[self.dep]
            else:
                q[self.dep] = md.omega(q2)
        except (ValueError, ArithmeticError) as exc:
            raise PlantError("project(q)" if self.surface else "Omega(q2)", _why(exc)) from exc
        config = q if self.surface else q2
        try:
            E = md.E(config)
            F = md.F(config, dq2)
        except (ValueError, ArithmeticError) as exc:
            raise PlantError("E, F", _why(exc)) from exc
        X = self._X.copy()
        X[self.dep] = E
        if not math.isfinite(q.sum() + E.sum() + F.sum()):
            raise PlantError("Omega(q2), E(q2), F(q2, dq2)", "not finite")
        return q, X @ dq2, E, F, X

    # ---- the force as measured: lambda itself, or the contact force f (lambda = J1' f) ---
    def measured(self, q, lam_joint) -> np.ndarray:
        return self.model.force_from_lambda(q, lam_joint) if self.surface else lam_joint

    def joint_multiplier(self, q, measured) -> np.ndarray:
        return self.model.lambda_from_force(q, measured) if self.surface else np.asarray(measured)

    def phi(self, q) -> float:
        """max |phi(q)| on a surface (0 for an explicit Omega, which holds by construction)."""
        return float(np.abs(self.model.phi(q)).max()) if self.surface else 0.0

    # ---- the dynamics ------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        M = pin.crba(self.pin, self.data, q).copy()
        M[self._lower] = M.T[self._lower]  # crba fills the upper triangle
        return M

    def evaluate(self, q2, dq2, tau, check_condition: bool = False, con=None) -> PlantState:
        """(2.6) for ddq2, then (2.5) for lambda, under the joint torque ``tau``.
        ``con``: the result of ``constraint(q2, dq2)`` when already computed."""
        q, dq, E, F, X = self.constraint(q2, dq2) if con is None else con
        M = self.mass_matrix(q)
        nle = pin.nonLinearEffects(self.pin, self.data, q, dq).copy()
        if self._friction:
            nle += self.friction(dq)
        ab = self._q.copy()
        ab[self.dep] = F @ dq2
        Mbar = X.T @ M @ X
        if not math.isfinite(Mbar.sum()):
            raise PlantError("Mbar(q2)", "not finite")
        if check_condition:
            ev = _eigvalsh(Mbar)
            if ev[0] <= 0 or ev[-1] > MBAR_CONDITION_LIMIT * ev[0]:
                cond = np.inf if ev[0] <= 0 else ev[-1] / ev[0]
                raise PlantError("Mbar(q2)", f"singular: eigenvalues in [{ev[0]:.3g}, {ev[-1]:.3g}], "
                                             f"condition number {cond:.3g} > {MBAR_CONDITION_LIMIT:.0e}")
        rhs = X.T @ (tau - nle - M @ ab)
        ddq2 = _solve(Mbar, rhs)
        if not math.isfinite(ddq2.sum()):
            if not math.isfinite(rhs.sum()):
                raise PlantError("X' (tau - C dq - G)", "not finite")
            raise PlantError("Mbar(q2)", "singular (the solve of (2.6) failed)")
        ddq = X @ ddq2 + ab
        lam_joint = (M @ ddq + nle - tau)[self.dep]  # (2.5)
        return PlantState(q, dq, ddq, ddq2, self.measured(q, lam_joint), E, X, M, nle, Mbar, lam_joint)

    def damping_rate(self, st: PlantState) -> float:
        """The fastest rate (1/s) at which the joint friction damps the reduced plant at
        ``st``: the largest eigenvalue of Mbar^-1 X' D X, D = d(friction)/d(dq) = diag(Fv +
        Fc / eps sech^2(dq / eps)) (the smoothed Coulomb law's slope; 0 for sgn).  The
        integrator keeps its steps below 1 / rate (integrator.RK4_DAMPING): a real URDF's
        damping on a light joint (h Fv / M of 70 at 1 ms) is far beyond RK4's stable step."""
        if not self._friction:
            return 0.0
        slope = self._fv.copy()
        if self._eps > 0:
            slope += self._fc / self._eps / np.cosh(np.minimum(np.abs(st.dq) / self._eps, 350.0)) ** 2
        if not slope.any():
            return 0.0
        try:
            L = np.linalg.cholesky(st.Mbar)
        except np.linalg.LinAlgError:
            return 0.0  # a singular Mbar is the solve's error, reported there
        B = st.X.T @ (slope[:, None] * st.X)
        S = np.linalg.solve(L, np.linalg.solve(L, B).T)  # L^-1 B L^-T, symmetric
        return float(max(np.linalg.eigvalsh(0.5 * (S + S.T))[-1], 0.0))

    def friction(self, dq) -> np.ndarray:
        """Fv dq + Fc sgn(dq) (or tanh(dq / eps), robot.yaml friction.coulomb_smoothing)."""
        return self._fv * dq + self._fc * coulomb_law_numeric(dq, self._eps)

    def Mbar(self, q2) -> np.ndarray:
        q, _, _, _, X = self.constraint(q2, np.zeros(self.m))
        return X.T @ self.mass_matrix(q) @ X

    def residual(self, st: PlantState, tau, lam) -> np.ndarray:
        """M ddq + C dq + G - tau - A' lambda of (2.3), with Pinocchio's rnea (an algorithm
        independent of crba/nonLinearEffects used to integrate)."""
        lhs = np.array(pin.rnea(self.pin, self.data, st.q, st.dq, st.ddq))
        if self._friction:
            lhs += self.friction(st.dq)
        lam = self.joint_multiplier(st.q, lam)
        At_lam = np.zeros(self.n)
        At_lam[self.dep] = lam
        At_lam[self.ind] = -st.E.T @ lam
        return lhs - tau - At_lam


def _why(exc: BaseException) -> str:
    text = str(exc) or type(exc).__name__
    return f"{type(exc).__name__}: {text}"


__all__ = ["Plant", "PlantState", "PlantError", "MBAR_CONDITION_LIMIT"]
