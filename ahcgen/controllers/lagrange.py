"""The Lagrange adaptive hybrid controller (3.4)-(3.7) as one per-tick kernel."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..kernel import make_kernel
from ..symbolic.constraint import assemble
from ..symbolic.reduced import ConstrainedModel
from . import base
from .base import Controller, ControllerDef, Measured, gain_symbols, measured, on_model, split_products
from .model import Regressors


@dataclass(frozen=True)
class CertaintyEquivalence:
    """The torque of (3.5)-(3.6) for a parameter vector theta, and what it is built from:
    shared by the Lagrange controller (which adapts theta by (3.7)) and the non-adaptive
    computed-torque baseline (which holds it)."""

    x: Measured
    theta: ca.SX
    W1: ca.SX
    W2: ca.SX
    E: ca.SX
    W1t: ca.SX
    W2t: ca.SX
    feedback: tuple[ca.SX, ca.SX]
    tau: ca.SX
    signals: tuple
    gains: tuple


def certainty_equivalence(cm: ConstrainedModel, reg: Regressors, gain_names: tuple[str, ...],
                          adaptation=None) -> tuple[CertaintyEquivalence, ca.SX | None]:
    """The terms and, if ``adaptation(W1, W2, E, x)`` is given, its y, evaluated where (3.7)
    stands in the Lagrange law (so both controllers build their expressions in one order)."""
    m, nd = cm.spec.m, cm.spec.n - cm.spec.m
    p1, p2 = reg.w1.shape[1], reg.w2.shape[1]
    q2d, dq2d, ddq2d, lam_d = (ca.SX.sym(nm, k) for nm, k in
                               (("q2d", m), ("dq2d", m), ("ddq2d", m), ("lam_d", nd)))
    theta = ca.SX.sym("theta", p1 + p2)
    g = gain_symbols(cm)
    x = measured(cm, q2d, dq2d, ddq2d, lam_d, g)
    W1, W2, E = on_model(cm, [reg.w1, reg.w2, cm.E], x, x.dq2r, x.ddq2r)
    W1t, W2t = ca.mtimes(W1, theta[:p1]), ca.mtimes(W2, theta[p1:])
    y = adaptation(W1, W2, E, x) if adaptation is not None else None
    feedback = (ca.mtimes(g["Kv"], x.s), ca.mtimes(g["Kp"], x.q2_err))
    tau = hybrid_torque(cm, x, W1t, W2t, feedback)
    signals = (("q", x.q), ("dq", x.dq), ("lam", x.lam), ("q2d", q2d), ("dq2d", dq2d),
               ("ddq2d", ddq2d), ("lam_d", lam_d), ("theta", theta)) + x.force_signals()
    gains = tuple((k, g[k]) for k in gain_names) + x.force_gains
    ce = CertaintyEquivalence(x, theta, W1, W2, E, W1t, W2t, feedback, tau, signals, gains)
    return ce, y


def hybrid_torque(cm: ConstrainedModel, x: Measured, W1t: ca.SX, W2t: ca.SX, feedback) -> ca.SX:
    """(3.5)-(3.6) in robot joint order from W1 theta1 and W2 theta2 (however computed)."""
    tau1 = W1t + x.K  # (3.5)
    tau2 = W2t - x.EK - feedback[0] - feedback[1]  # (3.6)
    return assemble(cm.spec, tau1, tau2)


def product_split(cm: ConstrainedModel, ce: CertaintyEquivalence, name: str, doc: str, t):
    """The C step's kernel without the products W1 theta1, W2 theta2 (and W' t of (3.7) if
    ``t``), and the product blocks (docs/performance.md, "Regressor products with SIMD"):
    tau1 = W1 theta1 + K (3.5), tau2 = W2 theta2 - (E' K + Kv s + Kp q2~) (3.6)."""
    x = ce.x
    pre2 = x.EK + ce.feedback[0] + ce.feedback[1]
    p1, p2 = ce.W1.shape[1], ce.W2.shape[1]
    return split_products(cm, name, doc + " Without the regressor products (looped in the C step).",
                          list(ce.signals + ce.gains), (x.K, pre2), (ce.W1, ce.W2), (p1, p2), t,
                          x.force_outputs())


def adaptation(W1, W2, E, x: Measured) -> ca.SX:
    """(3.7): y = -w s, as w (-s) with -s = dq2r - dq2 (no negations), w' = [W1' E; W2']."""
    ns = x.dq2r - x.dq2
    return ca.vertcat(ca.mtimes(W1.T, ca.mtimes(E, ns)), ca.mtimes(W2.T, ns))


def lagrange_controller(cm: ConstrainedModel, reg: Regressors) -> Controller:
    p1, p2 = reg.w1.shape[1], reg.w2.shape[1]
    ce, y = certainty_equivalence(cm, reg, LAGRANGE.gains, adaptation)
    x, W1, E, W1t, W2t, feedback, tau = ce.x, ce.W1, ce.E, ce.W1t, ce.W2t, ce.feedback, ce.tau
    signals, gains = ce.signals, ce.gains
    kernel = make_kernel("lagrange", "Lagrange adaptive hybrid controller (3.4)-(3.7): tau and "
                         "y = -w(q2, dq2, dq2r, ddq2r) s, so that d/dt theta_hat = Gamma^-1 y.",
                         list(signals + gains), [("tau", tau), ("y", y), *x.force_outputs()],
                         reassociate=True)
    stages = (("kinematics", (x.q2_err, x.dq2r, x.s, x.ddq2r, E)), ("regressor", (W1, W1t, W2t)),
              ("adaptation", (y,)), ("feedback", feedback), ("force", (tau, y, *x.force_results())))
    small, products = None, ()
    if "lagrange" in base.LOOP_PRODUCTS:  # read at call time (docs/performance.md)
        ns = x.dq2r - x.dq2  # (3.7) as in adaptation()
        small, products = product_split(cm, ce, "lagrange", kernel.doc, (ca.mtimes(E, ns), ns))
    return Controller("lagrange", kernel, tuple(n for n, _ in signals), tuple(n for n, _ in gains),
                      (p1 + p2,), signals + gains, stages, small, products)


LAGRANGE = ControllerDef(
    name="lagrange", cli_name="lagrange", class_name="LagrangeController",
    title="Lagrange adaptive hybrid controller (3.4)-(3.7)",
    estimate="theta", estimate_out="dtheta", estimate_doc="theta_hat",
    table_inputs=(), c_suffix="lagrange", gains=("kr", "Kv", "Kp", "Kf"),
    make=lagrange_controller)
