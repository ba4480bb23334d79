"""The Newton-Euler adaptive hybrid controller C1)-C3) (3.14)-(3.18), unrolled for the
robot: one outward and one inward pass on the robot's own constant placements and axes,
with the per-link adaptation regressor sharing the recursion's nodes."""
from __future__ import annotations

import casadi as ca

from ..kernel import make_kernel
from ..symbolic import friction as fr
from ..symbolic import newton_euler as ne
from ..symbolic.chain import chain_links
from ..symbolic.constraint import assemble, split_rows
from ..symbolic.reduced import ConstrainedModel
from .base import Controller, ControllerDef, gain_symbols, measured, on_model


def newton_euler_controller(cm: ConstrainedModel, reg=None) -> Controller:
    spec = cm.spec
    n, m, nd = spec.n, spec.m, spec.n - spec.m
    q2d, dq2d, ddq2d, lam_d = (ca.SX.sym(nm, k) for nm, k in
                               (("q2d", m), ("dq2d", m), ("ddq2d", m), ("lam_d", nd)))
    block = fr.link_block(spec)  # 10, or 13 with [viscous, coulomb, armature] per joint
    m_hat = ca.SX.sym("m_hat", n, block)
    g = gain_symbols(cm)
    x = measured(cm, q2d, dq2d, ddq2d, lam_d, g)
    zero = ca.SX.zeros(m)
    q_c, E, F = on_model(cm, [cm.ck.q, cm.E, cm.F], x, zero, zero)
    # C1) reference joint rates of the dependent joints (3.14)-(3.15)
    dqr = assemble(spec, ca.mtimes(E, x.dq2r), x.dq2r)
    ddqr = assemble(spec, ca.mtimes(E, x.ddq2r) + ca.mtimes(F, x.dq2r), x.ddq2r)
    # the configuration and rates on the constraint, from the independent joints (2.1)-(2.2)
    links = chain_links(spec.joints, q_c)
    dq_full = assemble(spec, ca.mtimes(E, x.dq2), x.dq2)
    # C2) outward loop (v_i, v_ir, a_ir - rho v~_i + g_i), inward loop (3.16), and the
    # per-link adaptation regressors w_i
    ddqr_rho = ddqr - g["rho"] * (dq_full - dqr)
    params = [[m_hat[i, k] for k in range(10)] for i in range(n)]
    tau_r, w = ne.adaptive_recursion(links, dq_full, dqr, ddqr_rho, params, spec.gravity)
    w = [wi.T for wi in w]  # rows of y
    if block > 10:  # friction and rotor inertia beside the recursion (docs/theory.md section 10)
        tau_r, w = joint_friction(spec, m_hat, tau_r, w, dq_full, dqr, ddqr_rho)
    tau1r, tau2r = split_rows(spec, tau_r)
    # C3) (3.17)-(3.18)
    tau = assemble(spec, tau1r + x.K, tau2r - x.EK)
    y = -ca.vertcat(*w)  # d/dt m_hat_i = -Gamma_i^-1 w_i
    signals = (("q", x.q), ("dq", x.dq), ("lam", x.lam), ("q2d", q2d), ("dq2d", dq2d),
               ("ddq2d", ddq2d), ("lam_d", lam_d), ("m_hat", m_hat)) + x.force_signals()
    gains = tuple((k, g[k]) for k in NEWTON_EULER.gains) + x.force_gains
    kernel = make_kernel("newton_euler", "Newton-Euler adaptive hybrid controller C1)-C3) "
                         f"(3.14)-(3.18): tau and y = -w (n x {block}), d/dt m_hat_i = Gamma_i^-1 y_i.",
                         list(signals + gains), [("tau", tau), ("y", y), *x.force_outputs()],
                         matrices=("y",), reassociate=True)
    stages = (("kinematics", (x.q2_err, x.dq2r, x.ddq2r, q_c, E, dqr, ddqr, dq_full)),
              ("recursion", (tau_r,)), ("adaptation", (y,)), ("force", (tau, y, *x.force_results())))
    return Controller("newton_euler", kernel, tuple(nm for nm, _ in signals), tuple(nm for nm, _ in gains),
                      (block,) * n, signals + gains, stages)


def joint_friction(spec, m_hat, tau_r, w, dq, dqr, ddqr_rho):
    """Per joint j, beside the recursion, with m_hat[j, 10:13] = [Fv, Fc, Ia] estimates:

        tau_rj += Ia_j qddr_rho_j + Fv_j qdr_j + Fc_j sgn(dq_j),  ddqr_rho = ddqr - rho qt,  qt = dq - dqr = X s

    the armature on the same acceleration as the links (a_ir - rho v~_i of C2), so that
    Lemma 3.4 holds with M + Ia; and the adaptation entries w_j = qt_j [qdr_j, sgn(dq_j),
    qddr_rho_j], so that the power identity sum_j m~_j' w_j = s' X' p_r(m~) of
    docs/theory.md section 5 still holds.  Kinds without a column (spec.friction_columns())
    are left out: their tau term and their rate are zero."""
    eps = spec.friction.coulomb_smoothing
    tau = [tau_r[j] for j in range(spec.n)]
    w = [ca.horzcat(wj, ca.SX.zeros(1, 3)) for wj in w]  # rows of y
    for j, kind in spec.friction_columns():
        qt = dq[j] - dqr[j]
        x = (dqr[j], fr.coulomb_law(dq[j], eps), ddqr_rho[j])[kind]  # ddqr_rho = ddqr - rho qt
        tau[j] = tau[j] + m_hat[j, 10 + kind] * x
        w[j][0, 10 + kind] = qt * x
    return ca.vertcat(*tau), w


NEWTON_EULER = ControllerDef(
    name="newton_euler", cli_name="newton-euler", class_name="NewtonEulerController",
    title="Newton-Euler adaptive hybrid controller C1)-C3) (3.14)-(3.18)",
    estimate="m_hat", estimate_out="dm_hat", estimate_doc="m_hat (n x 10, one row per link)",
    table_inputs=(), c_suffix="newton_euler", gains=("kr", "rho", "Kf"),
    make=newton_euler_controller)
