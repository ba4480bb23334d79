"""A non-adaptive baseline: the computed-torque hybrid controller, i.e. (3.4)-(3.6) with a
fixed parameter vector theta (no adaptation law (3.7): d/dt theta = 0).  With the true
parameters it cancels the reduced dynamics exactly; with wrong ones it shows what the
adaptive controllers buy (ahcgen simulate, ahcgen flops).

Without (3.7) the tick needs W1 theta1 and W2 theta2, not W1 and W2: it has two forms with
the same torques (to rounding), and the build keeps the one with fewer operations
(docs/performance.md, "Computed torque"):

- ``regressor``: W1, W2 at the measured state, then the products (the Lagrange tick's);
- ``recursion``: the q1 rows of the chain's recursion with theta1 at the base columns of
  w1 (0 elsewhere), the q2 rows of the recursion with theta2 at those of w2: Y pi = Y_B
  theta_b exactly (``model.base_torque``); the two recursions share the outward pass."""
from __future__ import annotations

import casadi as ca

from ..kernel import Kernel, make_kernel
from ..symbolic.constraint import split_rows
from ..symbolic.reduced import ConstrainedModel
from . import base
from .base import Controller, ControllerDef, on_model
from .lagrange import CertaintyEquivalence, certainty_equivalence, hybrid_torque, product_split
from .model import Regressors, base_torque

DOC = ("Computed-torque hybrid controller, (3.4)-(3.6) with a fixed theta: tau, and y = 0 "
       "(no adaptation).")


def by_recursion(cm: ConstrainedModel, reg: Regressors, ce: CertaintyEquivalence) -> tuple[ca.SX, ca.SX]:
    """W1 theta1 and W2 theta2 at the measured state without W: the q1 rows of the
    recursion with theta1 embedded in w1's base columns, the q2 rows with theta2 in w2's."""
    p1 = reg.w1.shape[1]
    t1 = split_rows(cm.spec, base_torque(cm, ce.theta[:p1], reg.base1))[0]  # (3.5): w1 theta1
    t2 = split_rows(cm.spec, base_torque(cm, ce.theta[p1:], reg.base2))[1]  # (3.6): w2 theta2
    W1t, W2t = on_model(cm, [t1, t2], ce.x, ce.x.dq2r, ce.x.ddq2r)
    return W1t, W2t


def _kernel(ce: CertaintyEquivalence, tau: ca.SX, y: ca.SX, form: str) -> Kernel:
    return make_kernel("computed_torque", f"{DOC} W theta by the {form}.", list(ce.signals + ce.gains),
                       [("tau", tau), ("y", y), *ce.x.force_outputs()], reassociate=True)


def computed_torque_controller(cm: ConstrainedModel, reg: Regressors) -> Controller:
    p1, p2 = reg.w1.shape[1], reg.w2.shape[1]
    ce, _ = certainty_equivalence(cm, reg, COMPUTED_TORQUE.gains)  # (3.4)-(3.6), theta fixed
    x, E, feedback = ce.x, ce.E, ce.feedback
    y = ca.SX.zeros(p1 + p2)  # no adaptation
    W1t, W2t = by_recursion(cm, reg, ce)
    rec_tau = hybrid_torque(cm, x, W1t, W2t, feedback)
    candidates = {"regressor": (_kernel(ce, ce.tau, y, "regressor"), (ce.W1, ce.W1t, ce.W2t), ce.tau),
                  "recursion": (_kernel(ce, rec_tau, y, "recursion"), (W1t, W2t), rec_tau)}
    # the form with fewer operations; the regressor's on a tie (deterministic: counts, not times)
    form = min(candidates, key=lambda f: (candidates[f][0].op_counts()["total"], f != "regressor"))
    kernel, terms, tau = candidates[form]
    stages = (("kinematics", (x.q2_err, x.dq2r, x.s, x.ddq2r, E)), (form, terms),
              ("feedback", feedback), ("force", (tau, y, *x.force_results())))
    small, products = None, ()
    if form == "regressor" and "computed_torque" in base.LOOP_PRODUCTS:  # read at call time
        small, products = product_split(cm, ce, "computed_torque", kernel.doc, None)  # W theta only
    return Controller("computed_torque", kernel, tuple(n for n, _ in ce.signals), tuple(n for n, _ in ce.gains),
                      (p1 + p2,), ce.signals + ce.gains, stages, small, products)


COMPUTED_TORQUE = ControllerDef(
    name="computed_torque", cli_name="computed-torque", class_name="ComputedTorqueController",
    title="Computed-torque hybrid controller, non-adaptive baseline ((3.4)-(3.6) with a fixed theta)",
    estimate="theta", estimate_out="dtheta", estimate_doc="theta (held fixed: the output is 0)",
    table_inputs=(), c_suffix="computed_torque", gains=("kr", "Kv", "Kp", "Kf"),
    make=computed_torque_controller, adaptive=False)
