"""A non-adaptive baseline: the computed-torque hybrid controller, i.e. (3.4)-(3.6) with a
fixed parameter vector theta (no adaptation law (3.7): d/dt theta = 0).  With the true
parameters it cancels the reduced dynamics exactly; with wrong ones it shows what the
adaptive controllers buy (ahcgen simulate, ahcgen flops)."""
from __future__ import annotations

import casadi as ca

from ..kernel import make_kernel
from ..symbolic.reduced import ConstrainedModel
from . import base
from .base import Controller, ControllerDef
from .lagrange import certainty_equivalence, product_split
from .model import Regressors


def computed_torque_controller(cm: ConstrainedModel, reg: Regressors) -> Controller:
    p1, p2 = reg.w1.shape[1], reg.w2.shape[1]
    ce, _ = certainty_equivalence(cm, reg, COMPUTED_TORQUE.gains)  # (3.4)-(3.6), theta fixed
    x, W1, E, W1t, W2t, feedback, tau = ce.x, ce.W1, ce.E, ce.W1t, ce.W2t, ce.feedback, ce.tau
    y = ca.SX.zeros(p1 + p2)  # no adaptation
    signals, gains = ce.signals, ce.gains
    kernel = make_kernel("computed_torque", "Computed-torque hybrid controller, (3.4)-(3.6) with a fixed "
                         "theta: tau, and y = 0 (no adaptation).", list(signals + gains), [("tau", tau), ("y", y), *x.force_outputs()],
                         reassociate=True)
    stages = (("kinematics", (x.q2_err, x.dq2r, x.s, x.ddq2r, E)), ("regressor", (W1, W1t, W2t)),
              ("feedback", feedback), ("force", (tau, y, *x.force_results())))
    small, products = None, ()
    if "computed_torque" in base.LOOP_PRODUCTS:  # read at call time (docs/performance.md)
        small, products = product_split(cm, ce, "computed_torque", kernel.doc, None)  # W theta only
    return Controller("computed_torque", kernel, tuple(n for n, _ in signals), tuple(n for n, _ in gains),
                      (p1 + p2,), signals + gains, stages, small, products)


COMPUTED_TORQUE = ControllerDef(
    name="computed_torque", cli_name="computed-torque", class_name="ComputedTorqueController",
    title="Computed-torque hybrid controller, non-adaptive baseline ((3.4)-(3.6) with a fixed theta)",
    estimate="theta", estimate_out="dtheta", estimate_doc="theta (held fixed: the output is 0)",
    table_inputs=(), c_suffix="computed_torque", gains=("kr", "Kv", "Kp", "Kf"),
    make=computed_torque_controller, adaptive=False)
