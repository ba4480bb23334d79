"""A task trajectory, resolved once when the robot is loaded (docs/surfaces.md, "Task-space
motion"):

1. the requested positions on the surface (|phi(p_d(t))| <= ON_SURFACE at every tick);
2. the joints' path (task_solve.solve_task);
3. ``dependent: auto``: the candidate dependent sets ranked by J1's conditioning along the
   path (conditioning.rank), the best one chosen;
4. which side is free space: phi > 0 there, checked at the robot (free_side);
5. the spec rewritten with that partition, the guess of q1 at t = 0 from the solution and
   ``spec.motion`` holding the solution and its report (printed by the build).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..description.schema import X, Y, Z, RobotSpec
from ..errors import InputError
from ..functions import to_casadi
from . import conditioning
from .target import target_samples
from .task_solve import Kinematics, TaskSolution, solve_task

#: the requested contact point must lie on the surface within this (m)
ON_SURFACE = 1e-9
#: ticks sampled for the ranking of dependent: auto (evenly, both ends)
RANK_SAMPLES = 200


@dataclass(frozen=True, eq=False)
class Motion:
    """``spec.motion`` of a task trajectory: the solution and what the build reports."""

    solution: TaskSolution
    #: dependent: auto: (names, relative conditioning) of every candidate, best first
    ranking: tuple[tuple[str, float], ...] = ()


def _phi(spec: RobotSpec):
    xyz = ca.SX.sym("xyz", 3)
    phi = ca.vertcat(*[to_casadi(e, {X: xyz[0], Y: xyz[1], Z: xyz[2]}) for e in spec.constraint.surface.phi])
    return xyz, phi


def check_on_surface(spec: RobotSpec, t: np.ndarray, p: np.ndarray) -> None:
    """Every requested position satisfies phi (distance |phi| / |grad phi|)."""
    xyz, phi = _phi(spec)
    grad = ca.jacobian(phi, xyz)
    nd = phi.numel()
    f = ca.Function("phi", [xyz], [phi, ca.sqrt(ca.sum2(grad * grad))]).map(len(t))
    v, g = (np.asarray(x.full()).reshape(nd, len(t)) for x in f(p.T))
    dist = np.abs(v) / np.maximum(g, 1e-300)
    worst = dist.max(axis=0)
    bad = ~np.isfinite(worst) | (worst > ON_SURFACE)
    if bad.any():
        k = int(np.argmax(bad))
        raise InputError(spec.source, "trajectory.task", f"the position at t = {t[k]:.6g} s, ({p[k, 0]:.6g}, "
                         f"{p[k, 1]:.6g}, {p[k, 2]:.6g}) m, is {worst[k]:.3g} m off the surface "
                         f"(constraint.surface.phi; allowed {ON_SURFACE:g} m)")


def free_side(spec: RobotSpec, kin: Kinematics | None, q0: np.ndarray) -> tuple[int, float] | None:
    """(surface equation, phi) where the robot's side at t = 0 has phi < 0, else None.  The
    robot's side: the origin of the contact frame's parent joint frame, or, where that lies
    on the surface, the first origin down the chain off it."""
    from ..symbolic.constraint import frame_pose

    xyz, phi = _phi(spec)
    f = ca.Function("phi", [xyz], [phi])
    q = ca.SX.sym("q", spec.n)
    out = None
    for i in range(len(spec.constraint.surface.phi)):
        for joint in range(spec.constraint.surface.joint, -1, -1):
            _, o = frame_pose(spec, q, joint)
            origin = np.asarray(ca.Function("o", [q], [o])(q0).full()).ravel()
            value = float(np.asarray(f(origin).full()).ravel()[i])
            if abs(value) > 1e-6:
                if value < 0 and out is None:
                    out = (i, value)
                break
    return out


def resolve_task(spec: RobotSpec) -> RobotSpec:
    tr = spec.trajectory
    c = spec.constraint
    t = np.arange(tr.n_ticks, dtype=float) * float(tr.dt)
    target = target_samples(tr.task, t)
    check_on_surface(spec, t, target.p)
    kin = Kinematics(spec)
    solution = solve_task(spec, target, kin)
    # which side is free space (phi > 0; f > 0 pushes the tool into the surface)
    side = free_side(spec, kin, solution.q[0])
    if side is not None:
        i, value = side
        raise InputError(spec.source, f"constraint.surface.phi[{i}]",
                         f"the robot is on the phi < 0 side at t = 0 (phi = {value:.3g} at the contact frame's "
                         f"parent link); phi > 0 must be free space: write it as -({spec.constraint.surface.phi[i]})")
    ranking: tuple = ()
    dependent = c.dependent
    if c.auto_dependent:
        xyz, phi = _phi(spec)
        (phi_q,) = ca.substitute([phi], [xyz], [kin.point])
        J = ca.Function("J", [kin.q], [ca.densify(ca.jacobian(phi_q, kin.q))])
        ticks = np.unique(np.linspace(0, len(t) - 1, RANK_SAMPLES).round().astype(int))
        nd = phi.numel()
        Js = np.asarray(J.map(len(ticks))(solution.q[ticks].T).full()).reshape(nd, len(ticks), spec.n).transpose(1, 0, 2)
        from math import comb

        if comb(spec.n, nd) > conditioning.MAX_CANDIDATES:
            raise InputError(spec.source, "constraint.dependent", f"auto: {comb(spec.n, nd)} candidate sets "
                             f"exceed the limit of {conditioning.MAX_CANDIDATES}; name the dependent joints")
        ranked = conditioning.rank(Js, t[ticks], nd)
        names = spec.joint_names
        ranking = tuple((", ".join(names[j] for j in dep), cond.relative) for dep, cond in ranked)
        dependent = ranked[0][0]  # below the threshold, the derivation's check refuses it
    independent = tuple(j for j in range(spec.n) if j not in dependent)
    guess = tuple(float(solution.q[0, j]) for j in dependent)
    surface = dataclasses.replace(c.surface, guess=guess)
    constraint = dataclasses.replace(c, dependent=tuple(dependent), independent=independent, surface=surface)
    return dataclasses.replace(spec, constraint=constraint, motion=Motion(solution, ranking))


__all__ = ["Motion", "resolve_task", "check_on_surface", "free_side", "ON_SURFACE"]
