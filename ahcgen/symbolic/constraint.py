"""The constraint between q1 and q2 behind one interface, in two forms (docs/theory.md):

- ``ExplicitConstraint``: q1 = Omega(q2) (2.1), E = dOmega/dq2, F = dE/dt (2.2); the model
  functions take the configuration q2.
- ``SurfaceConstraint``: phi(p(q)) = 0 for a point p fixed on a frame of the robot;
  E = -J1^-1 J2 by the implicit function theorem, F = dE/dt along dq = X dq2; the model
  functions take the full configuration q (on the surface), and the force is f in newtons
  with lambda = J1' f.

Everything downstream (reduced model, regressors, base parameters, controllers, tables,
flops) reads only this interface: ``config`` (the symbol the model is a function of),
``q`` (the full joint positions as a function of it), ``E``, ``F``, ``force_map`` (lambda =
force_map f) and ``force_map2`` (E' force_map), ``config_of`` (the configuration from a
measured q), the form's own model kernels, and the numerics that place states on the
constraint.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from ..description.schema import OMEGA, SURFACE, X, Y, Z, RobotSpec
from ..errors import InputError
from .chain import chain_links
from .spatial import const_matrix, const_vector

from ..functions import to_casadi

#: Newton on q1 (q2 fixed): tolerance on |phi| and iteration limit (generated project() too)
NEWTON_TOL = 1e-12
NEWTON_MAX_ITER = 50
#: the largest change of a dependent joint in one Newton step (rad, or m for a prismatic
#: joint), the whole step scaled down to it (generated project() too): from a guess where
#: J1 is small, the full step lands on another branch of the solution, turns of a
#: revolute joint away (an SO-101 elbow from -1.5 rad reached 103 rad)
NEWTON_MAX_STEP = 0.5
#: J1's smallest singular value below this (relative to its largest, or absolute) is singular
SINGULAR = 1e-6


def limited(step: np.ndarray) -> np.ndarray:
    """A Newton step scaled so that no joint moves by more than NEWTON_MAX_STEP (the same
    arithmetic as the generated project(): step * (max / |step|_inf))."""
    big = float(np.abs(step).max()) if step.size else 0.0
    return step * (NEWTON_MAX_STEP / big) if big > NEWTON_MAX_STEP else step


class Evaluator:
    """A casadi Function called on numpy arrays, evaluated into preallocated buffers: the
    same evaluation bit for bit as ``[x.full() for x in f(*args)]`` (dense 2-D arrays), at a
    fraction of the per-call overhead of the DM round trip (Newton continuation calls it
    a few times per tick)."""

    def __init__(self, f: ca.Function):
        self.f = f
        self.shapes = [tuple(f.size_out(i)) for i in range(f.n_out())]
        dense = (all(f.sparsity_out(i).is_dense() for i in range(f.n_out()))
                 and all(f.sparsity_in(i).is_dense() for i in range(f.n_in())))
        self._fast = dense and hasattr(f, "buffer")
        if self._fast:
            self.buf, self.ev = f.buffer()
            self.args = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
            self.res = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
            for i, a in enumerate(self.args):
                self.buf.set_arg(i, memoryview(a))
            for i, r in enumerate(self.res):
                self.buf.set_res(i, memoryview(r))

    def __call__(self, *xs) -> list[np.ndarray]:
        if not self._fast:
            return [np.asarray(x.full()) for x in self.f(*xs)]
        for a, x in zip(self.args, xs):
            a[:] = np.asarray(x, dtype=float).ravel(order="F")
        self.ev()
        return [r.reshape(shape, order="F").copy() for r, shape in zip(self.res, self.shapes)]


def assemble(spec: RobotSpec, dependent: ca.SX, independent: ca.SX) -> ca.SX:
    """P [x1; x2]: the full vector in robot joint order from its q1 and q2 parts."""
    c = spec.constraint
    full = [None] * spec.n
    for k, j in enumerate(c.dependent):
        full[j] = dependent[k]
    for k, j in enumerate(c.independent):
        full[j] = independent[k]
    return ca.vertcat(*full)


def split_rows(spec: RobotSpec, full: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The q1 rows and the q2 rows of a quantity in robot joint order."""
    c = spec.constraint
    return (ca.vertcat(*[full[j, :] for j in c.dependent]),
            ca.vertcat(*[full[j, :] for j in c.independent]))


def split_columns(spec: RobotSpec, a: ca.SX) -> tuple[ca.SX, ca.SX]:
    c = spec.constraint
    return (ca.horzcat(*[a[:, j] for j in c.dependent]),
            ca.horzcat(*[a[:, j] for j in c.independent]))


@dataclass(frozen=True)
class ModelFunction:
    """One constraint-specific function of the generated model: name, doc, inputs, outputs."""

    name: str
    doc: str
    inputs: tuple[tuple[str, ca.SX], ...]
    outputs: tuple[tuple[str, ca.SX], ...]


@dataclass(frozen=True)
class ConstraintForm:
    """What every form provides (see the module docstring)."""

    spec: RobotSpec
    kind: str
    config: ca.SX  # symbol vector the model functions take
    config_name: str  # its name in generated code: "q2" or "q"
    dq2: ca.SX
    q: ca.SX  # full joint positions (robot order) as a function of config
    E: ca.SX  # (n-m) x m                                                         (2.2)
    F: ca.SX  # (n-m) x m, dE/dt along dq = X dq2                                (2.2)
    force_map: ca.SX  # (n-m) x (n-m): lambda = force_map @ (measured force)
    #: m x (n-m): E' force_map, the independent joints' share -E' lambda of the force term
    #: (3.6), (3.12), (3.18) as one product with the measured force (on a surface E' J1' =
    #: -J2' exactly: no J1^-1 on the force path)
    force_map2: ca.SX
    functions: tuple[ModelFunction, ...] = field(default=())
    #: docstrings of the generated E and F
    derivative_docs: tuple[str, str] = ("", "")
    #: states for the base-parameter rank test are drawn from t in [0, sample_window]
    #: (None: the whole trajectory); a surface keeps them near t = 0, where Newton from the
    #: configuration at t = 0 stays on its branch
    sample_window: float | None = None

    def conditioning(self) -> tuple[float, float] | None:
        """(smallest singular value of J1, its time) along the last desired_configurations
        run, for the build's report; None for a form without J1."""
        return self.__dict__.get("smallest_singular_value")

    @property
    def q2(self) -> ca.SX:
        return split_rows(self.spec, self.q)[1]

    def config_of(self, q_measured: ca.SX) -> ca.SX:
        raise NotImplementedError

    # ---- numerics (build time) ------------------------------------------------------
    def solve(self, q2: np.ndarray, near: np.ndarray | None) -> np.ndarray | None:
        """The configuration on the constraint with independent joints q2, near the
        configuration ``near`` (None: the form's own seed); None where there is none."""
        raise NotImplementedError

    def desired_configurations(self, t: np.ndarray, q2d: np.ndarray) -> np.ndarray:
        """(N, len(config)) configurations along q2d(t_k), or InputError naming the time."""
        raise NotImplementedError


# ---------------------------------------------------------------------------------------
# explicit Omega

@dataclass(frozen=True)
class ExplicitConstraint(ConstraintForm):
    omega: ca.SX = None  # (n-m) x 1                                              (2.1)

    def config_of(self, q_measured: ca.SX) -> ca.SX:
        return split_rows(self.spec, q_measured)[1]  # the paper's controllers use q2 only

    @functools.cached_property
    def _omega_E(self) -> ca.Function:
        return ca.Function("omega_E", [self.config], [self.omega, self.E])

    def solve(self, q2, near):
        f = self._omega_E
        om, E = (np.asarray(x.full()) for x in f(q2))
        ok = np.isfinite(om).all() and np.isfinite(E).all()
        return np.asarray(q2, dtype=float) if ok else None

    def desired_configurations(self, t, q2d):
        return np.asarray(q2d, dtype=float)


def explicit_constraint(spec: RobotSpec) -> ExplicitConstraint:
    c = spec.constraint
    m = spec.m
    q2, dq2 = ca.SX.sym("q2", m), ca.SX.sym("dq2", m)
    symbols = {c.joint_symbols[j]: q2[k] for k, j in enumerate(c.independent)}
    omega = ca.vertcat(*[to_casadi(e, symbols) for e in c.omega])
    E = ca.jacobian(omega, q2)
    F = ca.reshape(ca.jtimes(ca.vec(E), q2, dq2), E.shape)
    functions = (ModelFunction("omega", "q1 = Omega(q2), dependent joints in DEPENDENT order (2.1).",
                               (("q2", q2),), (("omega", omega),)),)
    docs = ("E = dOmega/dq2, (n-m) x m (2.2).", "F = dE/dt = sum_j dE/dq2_j dq2_j, (n-m) x m (2.2).")
    return ExplicitConstraint(spec, OMEGA, q2, "q2", dq2, assemble(spec, omega, q2), E, F,
                              ca.SX.eye(spec.n - m), E.T, functions, docs, omega=omega)


# ---------------------------------------------------------------------------------------
# surface phi(p(q)) = 0

def frame_pose(spec: RobotSpec, q: ca.SX, joint: int) -> tuple[ca.SX, ca.SX]:
    """Rotation and origin of joint frame ``joint`` in the base, through the same
    placements as the dynamics (chain.chain_links)."""
    links = chain_links(spec.joints[:joint + 1], q)
    R, p = ca.SX.eye(3), ca.SX.zeros(3, 1)
    for link in links:
        p = p + ca.mtimes(R, link.transform.p)
        R = ca.mtimes(R, link.transform.R)
    return R, p


@dataclass(frozen=True)
class SurfaceConstraint(ConstraintForm):
    phi: ca.SX = None  # (n-m) x 1 at q
    point: ca.SX = None  # 3 x 1 contact point in base coordinates
    Jp: ca.SX = None  # 3 x n
    J1: ca.SX = None  # (n-m) x (n-m)
    newton_step: ca.SX = None  # J1^-1 phi

    def config_of(self, q_measured: ca.SX) -> ca.SX:
        return q_measured

    @functools.cached_property
    def _newton(self) -> "Evaluator":
        return Evaluator(ca.Function("newton", [self.config], [self.phi, self.newton_step, self.J1]))

    def solve(self, q2, near):
        """Newton on q1 with q2 fixed, from ``near``'s q1 (or the guess)."""
        return self._solve(q2, near)[0]

    def _solve(self, q2, near):
        """(q, J1 at q) of ``solve`` (J1 from Newton's last evaluation), (None, None) if none."""
        c, spec = self.spec.constraint, self.spec
        q = np.zeros(spec.n)
        q[list(c.independent)] = q2
        q[list(c.dependent)] = (np.asarray(c.surface.guess) if near is None
                                else np.asarray(near)[list(c.dependent)])
        f = self._newton
        dep = list(c.dependent)
        for _ in range(NEWTON_MAX_ITER):
            phi, step, J1 = f(q)
            if not (np.isfinite(phi).all() and np.isfinite(step).all()):
                return None, None
            if np.abs(phi).max() <= NEWTON_TOL and np.abs(step).max() <= 1e-9:
                return q, J1
            q[dep] -= limited(step.ravel())
        phi, _, J1 = f(q)
        return (q, J1) if np.abs(phi).max() <= 1e-10 else (None, None)

    def desired_configurations(self, t, q2d):
        """Newton continuation along the trajectory from ``guess``: each tick starts from the
        previous tick's solution.  Fails (InputError naming the time and joints) where J1 is
        singular or Newton does not converge."""
        spec = self.spec
        c = spec.constraint
        names = ", ".join(spec.joint_names[j] for j in c.dependent)
        key = "constraint.surface"
        out = np.empty((len(t), spec.n))
        near = None
        smallest = (np.inf, 0.0)
        for k in range(len(t)):
            q, J1 = self._solve(q2d[k], near)
            if q is None:
                where = "at t = 0 from constraint.surface.guess" if k == 0 else f"at t = {t[k]:.6g} s"
                raise InputError(spec.source, key, f"Newton on the dependent joints ({names}) does not "
                                 f"converge {where}: the trajectory leaves the surface's reach, or J1 is singular")
            J1 = np.atleast_2d(J1)  # at q: Newton's last evaluation (no second call)
            # a 1 x 1 J1's singular value is its magnitude (what the SVD returns, without its cost)
            sv = np.abs(J1).ravel() if J1.size == 1 else np.linalg.svd(J1, compute_uv=False)
            if sv.min() < smallest[0]:
                smallest = (float(sv.min()), float(t[k]))
            if sv.min() <= SINGULAR * max(1.0, sv.max()):
                raise InputError(spec.source, key, f"J1 = dphi/dq1 is singular at t = {t[k]:.6g} s "
                                 f"(smallest singular value {sv.min():.3g}): the dependent joints "
                                 f"({names}) do not move the contact point off the surface there")
            out[k] = q
            near = q
        self.__dict__["smallest_singular_value"] = smallest  # reported by the build
        return out


def surface_constraint(spec: RobotSpec) -> SurfaceConstraint:
    c = spec.constraint
    s = c.surface
    n, m = spec.n, spec.m
    q, dq2 = ca.SX.sym("q", n), ca.SX.sym("dq2", m)
    R, origin = frame_pose(spec, q, s.joint)
    point = origin + ca.mtimes(R, const_vector(s.point_in_joint_frame()))
    xyz = ca.SX.sym("xyz", 3)
    phi_xyz = ca.vertcat(*[to_casadi(e, {X: xyz[0], Y: xyz[1], Z: xyz[2]}) for e in s.phi])
    phi, grad = ca.substitute([phi_xyz, ca.jacobian(phi_xyz, xyz).T], [xyz], [point])
    # grad: 3 x (n-m), the surface normals grad phi_i at p
    Jp = ca.jacobian(point, q)
    J = ca.jacobian(phi, q)  # = grad phi(p)' Jp
    J1, J2 = split_columns(spec, J)
    E = -ca.solve(J1, J2)  # implicit function theorem
    _, q2 = split_rows(spec, q)
    dq = assemble(spec, ca.mtimes(E, dq2), dq2)  # dq = P X dq2
    dJ = ca.reshape(ca.jtimes(ca.vec(J), q, dq), J.shape)
    dJ1, dJ2 = split_columns(spec, dJ)
    F = -ca.solve(J1, ca.mtimes(dJ1, E) + dJ2)  # d/dt of J1 E + J2 = 0
    step = ca.solve(J1, phi)
    nd = n - m
    f_sym, lam_sym = ca.SX.sym("f", nd), ca.SX.sym("lam", nd)
    Rc = ca.mtimes(R, const_matrix(s.rotation))  # contact frame orientation in the base
    qi = (("q", q),)
    functions = (
        ModelFunction("phi", "Surface residual phi(p(q)), (n-m,): zero on the surface.", qi, (("phi", phi),)),
        ModelFunction("contact_point", "The contact point p(q) in base coordinates (3,).", qi,
                      (("p", point),)),
        ModelFunction("contact_jacobian", "dp/dq (3 x n): the contact point's base-aligned linear Jacobian.",
                      qi, (("Jp", Jp),)),
        ModelFunction("J1", "J1 = dphi/dq1 ((n-m) x (n-m)), the dependent columns of dphi/dq.", qi,
                      (("J1", J1),)),
        ModelFunction("newton_step", "phi(q) and the Newton step J1^-1 phi on q1 (q2 fixed).", qi,
                      (("phi", phi), ("step", step))),
        ModelFunction("lambda_from_force", "lambda = J1(q)' f: the joint-space multiplier of the contact "
                      "force f (newtons).", (("q", q), ("f", f_sym)), (("lam", ca.mtimes(J1.T, f_sym)),)),
        ModelFunction("force_from_lambda", "f = J1(q)'^-1 lambda: the contact force (newtons) of a "
                      "joint-space multiplier.", (("q", q), ("lam", lam_sym)),
                      (("f", ca.solve(J1.T, lam_sym)),)),
        ModelFunction("surface_frames", "The surface normals grad phi_i(p) (3 x (n-m), base) and the "
                      "contact frame's rotation in the base (3 x 3).", qi, (("N", grad), ("R", Rc))),
    )
    docs = ("E = -J1^-1 J2 at q on the surface (implicit function theorem), (n-m) x m.",
            "F = dE/dt = -J1^-1 (dJ1/dt E + dJ2/dt) along dq = X dq2, (n-m) x m.")
    return SurfaceConstraint(spec, SURFACE, q, "q", dq2, q, E, F, J1.T, -J2.T, functions, docs, 0.5,
                             phi=phi, point=point, Jp=Jp, J1=J1, newton_step=step)


FORMS = {OMEGA: explicit_constraint, SURFACE: surface_constraint}


def constraint_form(spec: RobotSpec) -> ConstraintForm:
    """The constraint of ``spec`` in its form (explicit or surface)."""
    return FORMS[spec.constraint.kind](spec)

