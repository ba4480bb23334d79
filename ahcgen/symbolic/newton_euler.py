"""Recursive symbolic Newton-Euler with two velocities (Slotine-Li form), section 5 C2).

One outward pass gives v_i (from the measured rates), v_ir (from the reference rates) and
a_ir; one inward pass gives the joint torques for given parameters.  The joint-torque
regressor instead dots each link's body-wrench columns (numeric unit parameters let casadi
drop every structural zero) with the joint axes carried outward into the link's frame.
Everything is built by recursion on shared SX nodes, never as one closed-form Lagrangian.

Two factorizations of the Coriolis term (docs/theory.md section 1):
- ``NEWTON_EULER``: a_ir gets v_i x s_i dq_ir and F gets v_i x* I v_ir (C2 verbatim).
- ``CHRISTOFFEL``: the same recursion with the two velocity roles averaged; since the
  Christoffel C(q, x) y is the symmetric bilinear form whose diagonal C(q, x) x is the
  Newton-Euler one, C_ch(q, dq) v = (C_ne(q, dq) v + C_ne(q, v) dq) / 2.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from . import spatial as sp
from .chain import ChainLink, gravity_acceleration

NEWTON_EULER = "newton-euler"
CHRISTOFFEL = "christoffel"
FACTORIZATIONS = (CHRISTOFFEL, NEWTON_EULER)

Motion = tuple[ca.SX, ca.SX]


@dataclass(frozen=True)
class Outward:
    v: list[Motion]  # v_i, link velocities from dq
    vr: list[Motion]  # v_ir, from the reference rates dq_r
    a: list[Motion]  # a_ir + g_i (gravity enters as the base acceleration -g)


def outward(links: list[ChainLink], dq, dqr, ddqr, gravity, mode: str) -> Outward:
    """C2) outward loop, i = 1..n: v_i, v_ir, a_ir."""
    v, vr, a = sp.zero_motion(), sp.zero_motion(), gravity_acceleration(gravity)
    out = Outward([], [], [])
    for i, link in enumerate(links):
        s = link.subspace
        v = sp.add(link.transform.motion_to_child(v), sp.scale(s, dq[i]))
        vr = sp.add(link.transform.motion_to_child(vr), sp.scale(s, dqr[i]))
        a = sp.add(link.transform.motion_to_child(a), sp.scale(s, ddqr[i]))
        if mode == NEWTON_EULER:
            a = sp.add(a, sp.motion_cross(v, sp.scale(s, dqr[i])))
        else:
            a = sp.add(a, sp.scale(sp.add(sp.motion_cross(v, sp.scale(s, dqr[i])),
                                          sp.motion_cross(vr, sp.scale(s, dq[i]))), 0.5))
        out.v.append(v)
        out.vr.append(vr)
        out.a.append(a)
    return out


def body_wrench(params, acc: Motion, v: Motion, vr: Motion, mode: str) -> Motion:
    """F = I acc + v x* I v_r (or its Christoffel symmetrization)."""
    f = sp.inertia_times(params, acc)
    if mode == NEWTON_EULER:
        return sp.add(f, sp.force_cross(v, sp.inertia_times(params, vr)))
    sym = sp.add(sp.force_cross(v, sp.inertia_times(params, vr)),
                 sp.force_cross(vr, sp.inertia_times(params, v)))
    return sp.add(f, sp.scale(sym, 0.5))


def inward_torques(links: list[ChainLink], wrenches: list[Motion]) -> ca.SX:
    """f_i = F_i + (i+1)X_i' f_{i+1},  tau_i = s_i' f_i  (3.16)."""
    n = len(links)
    tau = [None] * n
    f = None
    for i in reversed(range(n)):
        f = wrenches[i] if f is None else sp.add(wrenches[i], links[i + 1].transform.force_to_parent(f))
        tau[i] = sp.dot(links[i].subspace, f)
    return ca.vertcat(*tau)


def link_regressor(acc: Motion, v: Motion, vr: Motion, mode: str) -> list[Motion]:
    """The 10 columns of the body wrench's parameter regressor: F = sum_k col_k m_k."""
    return [body_wrench(sp.unit_parameters(k), acc, v, vr, mode) for k in range(10)]


def axes_in_link_frames(links: list[ChainLink]) -> list[list[Motion]]:
    """J[i][j] = iX_j s_j, j <= i: joint j's motion axis in link i's frame (the columns of
    link i's body Jacobian), outward: J[i][j] = iX_{i-1} J[i-1][j], J[i][i] = s_i."""
    J: list[list[Motion]] = []
    for i, link in enumerate(links):
        J.append([link.transform.motion_to_child(J[i - 1][j]) for j in range(i)] + [link.subspace])
    return J


def torque_regressor(links: list[ChainLink], accs: list[Motion], out: Outward, mode: str) -> ca.SX:
    """Y (n x 10n) with tau = Y pi: column (i, k) has, in row j <= i, s_j' jX_i^* col_k,
    the power of link i's body-wrench column col_k on joint j's axis, computed as
    (iX_j s_j)' col_k (the transposed transform: ``axes_in_link_frames``).  Carrying the n
    axes outward once costs less than carrying the 10 columns of every link inward (ur6's
    Lagrange tick 2283 -> 1924 operations; docs/performance.md, "The regressor by the
    link's axes")."""
    n = len(links)
    J = axes_in_link_frames(links)
    cols = []
    for i in range(n):
        for wrench in link_regressor(accs[i], out.v[i], out.vr[i], mode):
            cols.append(ca.vertcat(*[sp.dot(J[i][j], wrench) for j in range(i + 1)], *([ca.SX(0)] * (n - i - 1))))
    return ca.horzcat(*cols)


def torques(links, dq, dqr, ddqr, gravity, params, mode: str) -> ca.SX:
    """M ddqr + C(q, dq) dqr + G for parameters ``params`` (n lists of 10)."""
    out = outward(links, dq, dqr, ddqr, gravity, mode)
    wrenches = [body_wrench(params[i], out.a[i], out.v[i], out.vr[i], mode) for i in range(len(links))]
    return inward_torques(links, wrenches)


def regressor(links, dq, dqr, ddqr, gravity, mode: str) -> ca.SX:
    """Y(q, dq, dqr, ddqr) with M ddqr + C(q, dq) dqr + G = Y pi."""
    out = outward(links, dq, dqr, ddqr, gravity, mode)
    return torque_regressor(links, out.a, out, mode)


def inertia_bilinear(x: Motion, y: Motion) -> list[ca.SX]:
    """The 10 coefficients of x' I(m) y in the standard parameters m (I symmetric, so this
    is symmetric in x, y): m x_v'y_v + h'(y_v x x_w - y_w x x_v) + x_w' I_o y_w."""
    xw, xv = x
    yw, yv = y
    h = sp.cross(yv, xw) - sp.cross(yw, xv)
    return [ca.dot(xv, yv), h[0], h[1], h[2],
            xw[0] * yw[0], xw[0] * yw[1] + xw[1] * yw[0], xw[1] * yw[1],
            xw[0] * yw[2] + xw[2] * yw[0], xw[1] * yw[2] + xw[2] * yw[1], xw[2] * yw[2]]


def adaptation_regressor(acc: Motion, v: Motion, vr: Motion, vt: Motion) -> ca.SX:
    """w_ik = v~_i' (R_k acc + v_i x* R_k v_ir), k = 1..10 (section 5 C2), computed as
    bilinear forms: v~' I acc - (v x v~)' I v_r, since (v x*)' = -(v x).  This costs a
    few products per parameter instead of the 6x10 body regressor times v~."""
    a = inertia_bilinear(vt, acc)
    b = inertia_bilinear(sp.motion_cross(v, vt), vr)
    return ca.vertcat(*[ak - bk for ak, bk in zip(a, b)])


def adaptive_recursion(links: list[ChainLink], dq, dqr, ddqr_rho, params, gravity) -> tuple[ca.SX, list[ca.SX]]:
    """C2) of the Newton-Euler controller: the torques p_r of the recursion with the rho term
    and, per link, the adaptation regressor w_i (10 x 1).  ``ddqr_rho`` is ddq_r - rho (dq -
    dq_r): run with it in place of ddq_ir, the outward recursion of a_ir gives acc_i = a_ir -
    rho v~_i + g_i, since v~_i = iX_{i-1} v~_{i-1} + s_i (dq_i - dq_ir) (docs/theory.md
    section 5)."""
    out = outward(links, dq, dqr, ddqr_rho, gravity, NEWTON_EULER)
    wrenches, w = [], []
    for i in range(len(links)):
        vt = sp.sub(out.v[i], out.vr[i])  # v~_i
        acc = out.a[i]  # a_ir - rho v~_i + g_i
        wrenches.append(body_wrench(params[i], acc, out.v[i], out.vr[i], NEWTON_EULER))
        w.append(adaptation_regressor(acc, out.v[i], out.vr[i], vt))
    return inward_torques(links, wrenches), w
