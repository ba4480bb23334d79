"""The off-line solution of a task trajectory: q(t), dq(t), ddq(t) at every tick
(docs/surfaces.md, "Task-space motion").

The task equations are r(q, P) = [p(q) - p_d; e_R(q, rpy_d)] = 0 with p the contact point,
e_R = vee(R_d' R - R' R_d) / 2 the contact frame's orientation error (dropped when the
orientation is free), P = [p_d; rpy_d] the target at the tick.  With fewer independent task
equations than joints, the redundancy goes to the posture: q(t) is the point of the task's
solution set nearest q_ref in the metric W,

    minimise (q - q_ref)' W (q - q_ref) / 2  subject to  r(q, P(t)) = 0,

that is the root z = [q; mu] of the optimality conditions

    G(z, P) = [ r(q, P) ; W (q - q_ref) + dr/dq' mu ] = 0,

W = 1 on the posture's joints and POSTURE_WEAK on the others (q_ref there: the first
solve's start).  Newton continuation along the ticks (predictor z + dt dz) gives z_k; the
velocities and accelerations follow from differentiating G(z(t), P(t)) = 0 once and twice,

    G_z dz = -G_P dP,      G_z ddz = -(d/dt (G_z dz + G_P dP) at fixed dz, dP) - G_P ddP,

so dq is exactly dq/dt of the solution (J dq = dp_d/dt for the position rows) and ddq its
derivative, the posture's null-space term included.  G, G_z, G_P and the second-order term
are casadi Functions (FK and Jacobians straight from the robot's chain); the derivatives
are evaluated for all ticks at once (Function.map, batched numpy solves).

A rank-deficient task (a planar robot asked for z, or a 3-axis wrist for the roll) keeps
the independent rows at the first solution; every row is checked at every tick after.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.schema import RobotSpec
from ..errors import InputError
from ..symbolic.constraint import Evaluator, frame_pose
from ..symbolic.spatial import const_matrix, const_vector
from .rotations import rotation_angle, rpy_matrices, rpy_matrix, vee
from .target import TargetSamples

#: weight of the joints the posture does not name (their target: the first solve's start)
POSTURE_WEAK = 1e-2
#: Newton: task residual (m, rad) and optimality residual tolerances, iteration limits
TASK_TOL = 1e-12
OPT_TOL = 1e-10
MAX_ITER = 30
FIRST_MAX_ITER = 200
#: a task row is dependent on the others below this relative singular value (at t = 0)
RANK_TOL = 1e-8
#: the realised task must match the request within this (m, rad), else exit 2
ACCEPT = 1e-9


@dataclass(frozen=True, eq=False)
class TaskSolution:
    """The solved task at every tick (robot joint order)."""

    t: np.ndarray  # (N,)
    q: np.ndarray  # (N, n)
    dq: np.ndarray
    ddq: np.ndarray
    target: TargetSamples
    position_error: float  # max |p(q) - p_d|, m
    orientation_error: float  # max angle of R_d' R(q), rad (0 when free)
    #: the rows of r kept (0..2 position, 3..5 orientation)
    rows: tuple[int, ...] = ()


class Kinematics:
    """The contact point and frame of ``spec``'s surface as casadi expressions in q."""

    def __init__(self, spec: RobotSpec):
        s = spec.constraint.surface
        self.spec = spec
        self.q = ca.SX.sym("q", spec.n)
        R, o = frame_pose(spec, self.q, s.joint)
        self.point = o + ca.mtimes(R, const_vector(s.point_in_joint_frame()))
        self.R = ca.mtimes(R, const_matrix(s.rotation))  # the contact frame in the base
        self.fk = ca.Function("fk", [self.q], [self.point, self.R])
        #: the frame's parent link origin (the joint frame carrying the contact frame)
        self.parent_origin = ca.Function("parent", [self.q], [o])


def _residual(kin: Kinematics, oriented: bool):
    P = ca.SX.sym("P", 6 if oriented else 3)
    r = kin.point - P[0:3]
    if oriented:
        Rd = rpy_matrix(P[3:6])
        r = ca.vertcat(r, 0.5 * vee(ca.mtimes(Rd.T, kin.R) - ca.mtimes(kin.R.T, Rd)))
    return P, r


def _params(target: TargetSamples, oriented: bool):
    if not oriented:
        return target.p, target.dp, target.ddp
    return (np.hstack([target.p, target.rpy]), np.hstack([target.dp, target.drpy]),
            np.hstack([target.ddp, target.ddrpy]))


def seed(spec: RobotSpec) -> np.ndarray:
    """The first solve's start: the posture, else a written guess of a dependent joint,
    else the middle of the joint's position range, else 0."""
    q = np.zeros(spec.n)
    for j, lim in enumerate(spec.limits or ()):
        if lim.lower is not None and lim.upper is not None:
            q[j] = 0.5 * (lim.lower + lim.upper)
    c = spec.constraint
    if not c.auto_dependent:
        for k, j in enumerate(c.dependent):
            if c.surface.guess[k] != 0.0:
                q[j] = c.surface.guess[k]
    for j, v in spec.trajectory.task.posture:
        q[j] = v
    return q


def solve_task(spec: RobotSpec, target: TargetSamples, kin: Kinematics | None = None) -> TaskSolution:
    """q, dq, ddq at the ticks of ``target``; InputError (key trajectory.task) naming the
    time where the pose is out of reach or singular."""
    kin = kin or Kinematics(spec)
    oriented = target.rpy is not None
    P_sym, r_all = _residual(kin, oriented)
    P, dP, ddP = _params(target, oriented)
    q0 = seed(spec)
    q, J = _first_pose(spec, kin, P_sym, r_all, oriented, q0, P[0])
    sys_ = _optimality_system(spec, kin, P_sym, r_all, J, q, q0, P[0])
    Z = _continuation(spec, sys_, _start_point(spec, sys_, q, q0, P[0]), P, target.t)
    dZ, ddZ = _derivatives(spec, sys_, Z, P, dP, ddP, target.t)
    n = spec.n
    qs = np.ascontiguousarray(Z[:, :n])
    pos_err, ori_err = _accepted(spec, kin, qs, target)
    return TaskSolution(target.t, qs, np.ascontiguousarray(dZ[:, :n]), np.ascontiguousarray(ddZ[:, :n]),
                        target, float(pos_err.max()), float(ori_err.max()), sys_.rows)


def _fail(spec: RobotSpec, message: str) -> InputError:
    return InputError(spec.source, "trajectory.task", message)


def _first_pose(spec, kin, P_sym, r_all, oriented, q0, P0):
    """Step 1, the first pose: minimum-norm Gauss-Newton steps from the seed q0 on the
    task's rows (the orientation as R itself, since vee(R_d' R - R' R_d) vanishes at a half
    turn too); (q, dr/dq of all rows at q)."""
    f_all = ca.Function("r_all", [kin.q, P_sym], [r_all, ca.jacobian(r_all, kin.q)])
    r_first = r_all if not oriented else ca.vertcat(r_all[0:3], ca.vec(kin.R - rpy_matrix(P_sym[3:6])))
    f_first = ca.Function("r_first", [kin.q, P_sym], [r_first, ca.jacobian(r_first, kin.q)])
    q = q0.copy()
    for _ in range(FIRST_MAX_ITER):
        r, J = (np.asarray(x.full()) for x in f_first(q, P0))
        r = r.ravel()
        if np.abs(r).max() <= TASK_TOL:
            return q, np.asarray(f_all(q, P0)[1].full())
        step = np.linalg.lstsq(J, -r, rcond=None)[0]
        norm = np.linalg.norm(step)
        q += step * min(1.0, 0.3 / norm) if norm > 0 else 0.0
    raise _fail(spec, f"the pose at t = 0 is out of reach (task residual {np.abs(r).max():.3g} after "
                      f"{FIRST_MAX_ITER} steps from the posture)")


@dataclass(frozen=True, eq=False)
class _System:
    """The optimality conditions G(z, P) = 0 of the nearest-posture problem (module doc)."""

    z: ca.SX  # [q; mu]
    G: ca.SX
    Gz: ca.SX
    GP: ca.SX
    P: ca.SX
    rows: tuple[int, ...]  # the independent task rows kept
    held: tuple[int, ...]  # posture joints held at their values (a square system)
    weights: np.ndarray | None  # W's diagonal where the posture is a least-distance term
    Jr: ca.Function  # dr/dq of the rows kept, (q, P)
    newton: Evaluator  # (G, G_z, G_P) at (z, P)
    residual: Evaluator  # G at (z, P)


def _optimality_system(spec, kin, P_sym, r_all, J, q, q0, P0) -> _System:
    """Step 2: the independent task rows at the first pose and G(z, P) of the nearest
    posture: the rows alone when they are square; the rows and the posture's joints held
    when those complete them (the nearest solution, at distance 0, without second
    derivatives); else the rows and W (q - q_ref) + dr/dq' mu."""
    sv = np.linalg.svd(J, compute_uv=False)
    rows = _independent_rows(J, RANK_TOL * max(sv.max(), 1e-300))
    if not rows:
        raise _fail(spec, "the task does not move with the joints at t = 0")
    task, n = spec.trajectory.task, spec.n
    r_sel = r_all[list(rows)]
    Jr_expr = ca.jacobian(r_sel, kin.q)
    Jr = ca.Function("J", [kin.q, P_sym], [Jr_expr])
    held = () if len(rows) == n else _held_joints(task, np.asarray(Jr(q, P0).full()))
    w = None
    if len(rows) == n:
        mu, G = ca.SX.sym("mu", 0), r_sel
    elif held:
        values = dict(task.posture)
        mu, G = ca.SX.sym("mu", 0), ca.vertcat(r_sel, ca.vertcat(*[kin.q[j] - values[j] for j in held]))
    else:
        mu = ca.SX.sym("mu", len(rows))
        w = np.full(n, POSTURE_WEAK)
        for j, _ in task.posture:
            w[j] = 1.0
        G = ca.vertcat(r_sel, ca.mtimes(ca.diag(ca.DM(w)), kin.q - ca.DM(q0)) + ca.mtimes(Jr_expr.T, mu))
    z = ca.vertcat(kin.q, mu)
    Gz, GP = ca.jacobian(G, z), ca.jacobian(G, P_sym)
    newton = Evaluator(ca.Function("kkt", [z, P_sym], [ca.densify(G), ca.densify(Gz), ca.densify(GP)]))
    residual = Evaluator(ca.Function("kkt_residual", [z, P_sym], [ca.densify(G)]))
    return _System(z, G, Gz, GP, P_sym, rows, held, w, Jr, newton, residual)


def _start_point(spec, sys_: _System, q, q0, P0) -> np.ndarray:
    """Step 3, the nearest-posture point at t = 0: damped Newton on G from the first pose
    (mu started at the least-squares multipliers)."""
    n, nr = spec.n, len(sys_.rows)
    zk = q
    if sys_.weights is not None:
        mu0 = np.linalg.lstsq(np.asarray(sys_.Jr(q, P0).full()).T, -(sys_.weights * (q - q0)), rcond=None)[0]
        zk = np.r_[q, mu0]
    zk = _newton(sys_.newton, zk, P0, n, nr, damped=True)
    if zk is None:
        raise _fail(spec, "no pose nearest the posture at t = 0 (Newton on the optimality conditions fails): "
                          "the posture is out of reach or singular")
    return zk


def _continuation(spec, sys_: _System, z0, P, t) -> np.ndarray:
    """Step 4, along the ticks: a polynomial predictor through the last solutions, then
    chord Newton with G_z factorised at an earlier tick (refreshed when it slows); (N, nz)."""
    n, nr, nz = spec.n, len(sys_.rows), sys_.z.numel()
    Z = np.empty((len(t), nz))
    Z[0] = z0
    lu = _factor(sys_.newton(z0, P[0])[1])
    scale = np.r_[np.full(nr, 1.0 / TASK_TOL), np.full(nz - nr, 1.0 / OPT_TOL)]
    for k in range(1, len(t)):
        guess = (Z[k - 1].copy() if k == 1 else 2 * Z[k - 1] - Z[k - 2] if k == 2
                 else 3 * Z[k - 1] - 3 * Z[k - 2] + Z[k - 3])
        zk, lu = _chord(sys_.residual, sys_.newton, lu, guess, P[k], scale)
        if zk is None:
            zk = _newton(sys_.newton, Z[k - 1], P[k], n, nr, damped=True)
            lu = None if zk is None else _factor(sys_.newton(zk, P[k])[1])
        if zk is None or lu is None:
            raise _fail(spec, f"the pose at t = {t[k]:.6g} s is out of reach or singular (Newton "
                              "continuation fails there)")
        Z[k] = zk
    return Z


def _derivatives(spec, sys_: _System, Z, P, dP, ddP, t):
    """Step 5, every tick at once: G_z dz = -G_P dP and G_z ddz = -(d/dt (G_z dz + G_P dP)
    at fixed dz, dP) - G_P ddP (module doc); (dZ, ddZ)."""
    z, P_sym, G = sys_.z, sys_.P, sys_.G
    N, nz = len(t), z.numel()
    dz_sym, dP_sym, ddP_sym = ca.SX.sym("dz", nz), ca.SX.sym("dP", P_sym.numel()), ca.SX.sym("ddP", P_sym.numel())
    zP, dzP = ca.vertcat(z, P_sym), ca.vertcat(dz_sym, dP_sym)
    h = ca.jtimes(G, zP, dzP)  # G_z dz + G_P dP, forward mode
    second = ca.jtimes(h, zP, dzP) + ca.jtimes(G, P_sym, ddP_sym)  # (forward over forward)
    f1 = ca.Function("first", [z, P_sym, dP_sym], [ca.densify(sys_.Gz), ca.mtimes(sys_.GP, dP_sym)]).map(N)
    A, b = f1(Z.T, P.T, dP.T)
    A = np.asarray(A.full()).reshape(nz, N, nz).transpose(1, 0, 2)
    b = np.asarray(b.full()).T
    bad = ~np.isfinite(A).all(axis=(1, 2))
    if bad.any():
        raise _fail(spec, f"the pose at t = {t[int(np.argmax(bad))]:.6g} s is singular")
    try:
        dZ = -np.linalg.solve(A, b[..., None])[..., 0]
        f2 = ca.Function("second", [z, P_sym, dz_sym, dP_sym, ddP_sym], [second]).map(N)
        c = np.asarray(f2(Z.T, P.T, dZ.T, dP.T, ddP.T).full()).T
        ddZ = -np.linalg.solve(A, c[..., None])[..., 0]
    except np.linalg.LinAlgError:  # an exactly singular tick: find it
        k = next((k for k in range(N) if np.linalg.matrix_rank(A[k]) < nz), 0)
        dZ = ddZ = np.zeros((N, nz))
        dZ[k] = np.nan
    bad = ~(np.isfinite(dZ).all(axis=1) & np.isfinite(ddZ).all(axis=1))
    if bad.any():
        raise _fail(spec, f"the pose at t = {t[int(np.argmax(bad))]:.6g} s is singular (the task's Jacobian "
                          "loses rank there)")
    return dZ, ddZ


def _accepted(spec, kin, qs, target):
    """The realised task's errors, checked against ACCEPT at every tick (exit 2 beyond)."""
    pos_err, ori_err = task_errors(kin, qs, target)
    if max(pos_err.max(), ori_err.max()) > ACCEPT:
        k = int(np.argmax(np.maximum(pos_err, ori_err)))
        raise _fail(spec, f"the task is not reached at t = {target.t[k]:.6g} s (error {pos_err[k]:.3g} m, "
                          f"{ori_err[k]:.3g} rad): out of the robot's reach there")
    return pos_err, ori_err


def _held_joints(task, J: np.ndarray) -> tuple[int, ...]:
    """The posture's joints when they complete the task rows J to a nonsingular square
    system (then held at their values), else ()."""
    joints = tuple(j for j, _ in task.posture)
    n = J.shape[1]
    if not joints or len(joints) + J.shape[0] != n:
        return ()
    S = np.zeros((len(joints), n))
    for i, j in enumerate(joints):
        S[i, j] = 1.0
    sv = np.linalg.svd(np.vstack([J, S]), compute_uv=False)
    return joints if sv.min() > 1e-6 * sv.max() else ()


def _independent_rows(J: np.ndarray, tol: float) -> tuple[int, ...]:
    """Rows of J kept in order while each adds rank (Gram-Schmidt, deterministic)."""
    basis: list[np.ndarray] = []
    keep = []
    for i, row in enumerate(J):
        v = row.astype(float).copy()
        for b in basis:
            v -= (v @ b) * b
        norm = np.linalg.norm(v)
        if norm > tol:
            basis.append(v / norm)
            keep.append(i)
    return tuple(keep)


def _factor(A):
    """The inverse of G_z (small: n + rows), or None where it is singular or not finite."""
    if not np.isfinite(A).all():
        return None
    sv = np.linalg.svd(A, compute_uv=False)
    if not sv.min() > 1e-12 * sv.max():
        return None
    return np.linalg.inv(A)


def _chord(residual, newton, inv, z, P, scale):
    """Newton with an earlier tick's inverse G_z ``inv`` (the chord method), refreshed at the
    current z when the steps do not shrink fast; (z, inv), or (None, inv) when it does not
    converge."""
    last = np.inf
    for it in range(MAX_ITER):
        G = residual(z, P)[0].ravel()
        err = float(np.max(np.abs(G) * scale))
        if err <= 1.0:
            return z, inv
        if not err < np.inf:
            return None, inv
        if inv is None or err > 0.1 * last:  # slow contraction: a fresh Jacobian
            inv = _factor(newton(z, P)[1])
            if inv is None:
                return None, inv
        last = err
        z -= inv @ G
    return None, inv


def _newton(f, z, P, n, nr, damped=False):
    """Newton on G(z, P) = 0 from z; None when it does not converge."""
    z = np.array(z, dtype=float)
    for it in range(FIRST_MAX_ITER if damped else MAX_ITER):
        G, A, _ = f(z, P)
        G = G.ravel()
        if not np.isfinite(G).all():
            return None
        if np.abs(G[:nr]).max() <= TASK_TOL and np.abs(G[nr:]).max(initial=0.0) <= OPT_TOL:
            return z
        try:
            step = np.linalg.solve(A, G)
        except np.linalg.LinAlgError:
            return None
        if damped:
            norm = np.linalg.norm(step[:n])
            if norm > 0.3:
                step *= 0.3 / norm
        z = z - step
    return None


def task_errors(kin: Kinematics, q: np.ndarray, target: TargetSamples) -> tuple[np.ndarray, np.ndarray]:
    """(N,) |p(q) - p_d| (m) and the angle of R_d' R(q) (rad; 0 where free)."""
    N = len(q)
    p, R = kin.fk.map(N)(q.T)
    p = np.asarray(p.full()).T
    R = np.asarray(R.full()).reshape(3, N, 3).transpose(1, 0, 2)
    pos = np.linalg.norm(p - target.p, axis=1)
    if target.rpy is None:
        return pos, np.zeros(N)
    return pos, rotation_angle(np.einsum("nji,njk->nik", rpy_matrices(target.rpy), R))


__all__ = ["TaskSolution", "Kinematics", "solve_task", "task_errors", "rotation_angle", "rpy_matrix",
           "rpy_matrices", "seed"]
