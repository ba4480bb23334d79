"""The desired-compensation variant (3.11)-(3.13): the regressor comes from off-line
tables, the only on-line model term is E(q2)."""
from __future__ import annotations

import casadi as ca

from ..kernel import make_kernel
from ..symbolic.constraint import assemble
from ..symbolic.reduced import ConstrainedModel
from ..table_layout import layout_of
from . import base
from .base import Controller, ControllerDef, gain_symbols, measured, on_model, split_products
from .model import Regressors, coulomb_online, coulomb_positions


def table_controller(cm: ConstrainedModel, reg: Regressors) -> Controller:
    m, nd = cm.spec.m, cm.spec.n - cm.spec.m
    p1, p2 = reg.w1.shape[1], reg.w2.shape[1]
    q2d, dq2d, ddq2d, lam_d = (ca.SX.sym(nm, k) for nm, k in
                               (("q2d", m), ("dq2d", m), ("ddq2d", m), ("lam_d", nd)))
    # one table row, tick k: the stored entries of W1, W2 (ahcgen/table_layout.py), and the
    # blocks they make, the regressor's structural zeros as zeros (neither read nor counted)
    layout = layout_of(cm.spec.n, m, reg.w1, reg.w2)
    W1s, W2s = ca.SX.sym("W1", layout.W1.size), ca.SX.sym("W2", layout.W2.size)
    W1, W2 = layout.W1.expand(W1s, reg.w1), layout.W2.expand(W2s, reg.w2)
    theta = ca.SX.sym("theta", p1 + p2)
    g = gain_symbols(cm)
    x = measured(cm, q2d, dq2d, ddq2d, lam_d, g)
    (E,) = on_model(cm, [cm.E], x, x.dq2r, x.ddq2r)
    Wc1, Wc2 = coulomb_online(cm, reg, x, W1, W2)  # Coulomb columns at the measured dq (docs/theory.md section 10)
    W1t, W2t = ca.mtimes(Wc1, theta[:p1]), ca.mtimes(Wc2, theta[p1:])
    # (3.13) with the measured E(q2) in the first block (docs/theory.md section 4: exact cancellation)
    # as w (-s) with -s = dq2r - dq2 (exactly -s, no negations)
    ns = x.dq2r - x.dq2
    y = ca.vertcat(ca.mtimes(Wc1.T, ca.mtimes(E, ns)), ca.mtimes(Wc2.T, ns))
    feedback = (ca.mtimes(g["Kv"], x.s), ca.mtimes(g["Kp"], x.q2_err),
                g["sigma"] * ca.sumsqr(x.q2_err) * x.s)
    tau1 = W1t + x.K  # (3.11)
    tau2 = W2t - x.EK - feedback[0] - feedback[1] - feedback[2]  # (3.12)
    tau = assemble(cm.spec, tau1, tau2)
    signals = (("q", x.q), ("dq", x.dq), ("lam", x.lam), ("theta", theta), *x.force_signals(),
               ("q2d", q2d), ("dq2d", dq2d), ("ddq2d", ddq2d), ("lam_d", lam_d), ("W1", W1s), ("W2", W2s))
    gains = tuple((k, g[k]) for k in TABLE.gains) + x.force_gains
    kernel = make_kernel("table", "Desired-compensation controller (3.11)-(3.13) on one table row: "
                         "tau and y = -[W1' E(q2) s; W2' s], d/dt theta_hat = Gamma^-1 y.",
                         list(signals + gains), [("tau", tau), ("y", y), *x.force_outputs()],
                         reassociate=True)
    # the regressor stage is only the products with the loaded rows: W1, W2 are loads
    stages = (("kinematics", (x.q2_err, x.dq2r, x.s, E)), ("regressor", (W1t, W2t)),
              ("adaptation", (y,)), ("feedback", feedback), ("force", (tau, y, *x.force_results())))
    # the C step: the kernel without the products with the loaded row, then the products in
    # the SIMD helper, each entry of the row loaded once (docs/performance.md, "Regressor
    # products with SIMD"); a robot with Coulomb columns replaces columns of the row on line
    # (docs/theory.md section 10) and keeps the single kernel
    small, products = None, ()
    if "table" in base.LOOP_PRODUCTS and not any(coulomb_positions(cm.spec, b) for b in (reg.base1, reg.base2)):
        # tau1 = W1 theta1 + K (3.11), tau2 = W2 theta2 - (E' K + Kv s + Kp q2~ + sigma |q2~|^2 s) (3.12)
        pre2 = x.EK + feedback[0] + feedback[1] + feedback[2]
        small, products = split_products(
            cm, "table", kernel.doc + " Without the products with the row (looped in the C step).",
            list(signals + gains), (x.K, pre2), ("W1", "W2"), (p1, p2),
            (ca.mtimes(E, ns), ns), x.force_outputs(), starts=(layout.W1.starts, layout.W2.starts),
            zeros=tuple(tuple(tuple(W[i, j].is_zero() for j in range(W.shape[1])) for i in range(W.shape[0]))
                        for W in (W1, W2)))
    return Controller("table", kernel, tuple(n for n, _ in signals), tuple(n for n, _ in gains),
                      (p1 + p2,), signals + gains, stages, small, products)


TABLE = ControllerDef(
    name="table", cli_name="table", class_name="TableController",
    title="Desired-compensation controller with off-line tables (3.11)-(3.13)",
    estimate="theta", estimate_out="dtheta", estimate_doc="theta_hat",
    table_inputs=("q2d", "dq2d", "ddq2d", "lam_d", "W1", "W2"), c_suffix="table_controller",
    gains=("kr", "Kv", "Kp", "Kf", "sigma"),
    make=table_controller)
