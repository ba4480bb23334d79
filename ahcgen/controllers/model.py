"""The kernels of the generated ``<name>.model``: constraint, reduced dynamics, regressors,
the full chain's M, C, G, and the desired trajectory."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..errors import InputError
from ..kernel import Kernel, make_kernel
from ..symbolic import friction as fr
from ..symbolic.base_parameters import BaseParameters, reduce_sampled
from ..symbolic.newton_euler import CHRISTOFFEL, NEWTON_EULER
from ..symbolic.reduced import ConstrainedModel
from ..symbolic.trajectory import desired_trajectory, trajectory_function

N_SAMPLES = 40  # random states for the base-parameter rank test (each gives n rows)


@dataclass(frozen=True)
class Regressors:
    """w1, w2 in base parameters, with their maps from the standard parameters."""

    base1: BaseParameters
    base2: BaseParameters
    w1: ca.SX  # (n-m) x p1
    w2: ca.SX  # m x p2


def base_torque(cm: ConstrainedModel, theta_b: ca.SX, base: BaseParameters) -> ca.SX:
    """The joint torques Y(q, dq, v, u) pi at the model's constrained state (3.1)-(3.2) for
    pi = theta_b at the block's base columns and 0 elsewhere, by the recursion itself
    (Christoffel factorization, as w1, w2): Y pi = Y_B theta_b exactly, since the block's
    base regressor is Y's columns B (symbolic/base_parameters.py), without forming Y.  The
    parameters held at 0 drop out of the recursion (casadi prunes their products)."""
    from ..symbolic import newton_euler as ne

    spec, n = cm.spec, cm.spec.n
    pi = [ca.SX(0)] * (10 * n + len(spec.friction_columns()))
    for k, column in enumerate(base.columns):
        pi[column] = theta_b[k]
    links, dq, v, a = cm.chain  # the constrained state of w1, w2 (2.2), (3.1)
    tau = ne.torques(links, dq, v, a, spec.gravity, [pi[10 * i:10 * i + 10] for i in range(n)], CHRISTOFFEL)
    if spec.friction_columns():  # Fv, Fc, Ia columns (docs/theory.md section 10)
        tau = tau + ca.mtimes(fr.regressor(spec, dq, v, a), ca.vertcat(*pi[10 * n:]))
    return tau


def coulomb_positions(spec, base: BaseParameters) -> list[int]:
    """Positions, among a block's base parameters, of the Coulomb friction columns (those
    read the measured velocity: symbolic/friction.py)."""
    cols, n10 = spec.friction_columns(), 10 * spec.n
    return [i for i, c in enumerate(base.columns) if c >= n10 and cols[c - n10][1] == fr.COULOMB]


def coulomb_online(cm: ConstrainedModel, reg: Regressors, x, W1: ca.SX, W2: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The table controller's rows W1, W2 with their Coulomb columns evaluated on line at the
    measured velocity, sgn(X(q2) dq2) as in w1, w2 (docs/theory.md
    section 10): the one regressor column a table of the desired trajectory cannot hold.  The
    other columns stay the table's; without Coulomb friction W1, W2 are returned as given."""
    from .base import on_model

    out = []
    for W, w, base in ((W1, reg.w1, reg.base1), (W2, reg.w2, reg.base2)):
        cols = coulomb_positions(cm.spec, base)
        if cols:
            W = ca.SX(W)
            (online,) = on_model(cm, [w[:, cols]], x, x.dq2r, x.ddq2r)
            for i, c in enumerate(cols):
                W[:, c] = online[:, i]
        out.append(W)
    return out[0], out[1]


def sample_states(cm: ConstrainedModel, count: int, seed: int = 0) -> list[tuple[np.ndarray, ...]]:
    """Random (config, dq2, v, u) on the constraint: q2 near points of the desired trajectory
    (which the loader requires to be valid), placed on the constraint by its form (kept
    where Omega is finite; Newton from the desired configuration on a surface)."""
    rng = np.random.default_rng(seed)
    tr, m = cm.spec.trajectory, cm.spec.m
    if tr.task is not None:  # no closed form: the task's solution at the ticks
        from ..gains.along import desired_path

        path = desired_path(cm.ck)
        start = np.asarray(path.config[0])

        def desired(t):
            return (path.q2d[min(int(round(t / tr.dt)), tr.n_ticks - 1)],)
    else:
        desired = trajectory_function(cm.spec)
        t0 = np.array([0.0])
        start = cm.ck.desired_configurations(t0, np.array(desired(0.0)[0]).reshape(1, m))[0]
    states, tries = [], 0
    while len(states) < count:
        tries += 1
        if tries > 50 * count:
            raise InputError(cm.spec.source, "trajectory", "could not find states where the constraint "
                             f"(constraint.{cm.ck.kind}) is defined near the desired trajectory (trajectory.q2d)")
        scale = 0.3 if tries < 20 * count else 0.02
        window = cm.ck.sample_window
        t = rng.uniform(0.0, tr.duration if window is None else min(tr.duration, window))
        q2 = np.array(desired(t)[0]).ravel() + rng.normal(scale=scale, size=m)
        config = cm.ck.solve(q2, start)
        if config is None:
            continue
        states.append((config, rng.normal(size=m), rng.normal(size=m), rng.normal(size=m)))
    return states


def base_regressors(cm: ConstrainedModel) -> Regressors:
    f = ca.Function("w", [cm.config, cm.dq2, cm.v, cm.u], [cm.w1_std, cm.w2_std])
    values: list[list[np.ndarray]] = []  # [w1, w2] per state, the states of one seed

    def rows(block: int, count: int) -> np.ndarray:
        if count > len(values):  # more states for a block whose rank reaches its rows
            new = sample_states(cm, count)[len(values):]  # the first ones are those already evaluated
            values.extend([np.array(x) for x in f(*state)] for state in new)
        return np.vstack([v[block] for v in values[:count]])

    b1, b2 = (reduce_sampled(lambda count, b=b: rows(b, count), N_SAMPLES) for b in (0, 1))
    return Regressors(b1, b2, cm.w1_std[:, list(b1.columns)], cm.w2_std[:, list(b2.columns)])


MATRICES = ("E", "F", "X", "Mbar", "Cbar", "w1", "w2", "M", "C", "Jp", "J1", "N", "R")


def _kernel(name, doc, inputs, outputs):
    return make_kernel(name, doc, inputs, outputs, matrices=MATRICES)


def model_kernels(cm: ConstrainedModel, reg: Regressors) -> list[Kernel]:
    """The constraint form's own functions, then the reduced model in its configuration
    (q2 for an explicit Omega, q on a surface), the full chain and the desired trajectory."""
    q2 = (cm.ck.config_name, cm.config)
    dq2 = ("dq2", cm.dq2)
    slotine = [q2, dq2, ("v", cm.v), ("u", cm.u)]
    task = cm.spec.trajectory.task is not None
    d = None if task else desired_trajectory(cm.spec)  # a task's desired(t) reads the build's samples
    own = [_kernel(f.name, f.doc, list(f.inputs), list(f.outputs)) for f in cm.ck.functions]
    e_doc, f_doc = cm.ck.derivative_docs
    # joint friction and rotor inertia (docs/theory.md section 10): said only where present
    arm = " M includes the rotor inertias (armature)." if fr.has_armature(cm.spec) else ""
    wf = (" Then the friction/armature columns (FRICTION_COLUMNS): Fv on v, Fc on sgn(dq), Ia on the "
          "acceleration." if cm.spec.friction_columns() else "")
    return own + [
        _kernel("E", e_doc, [q2], [("E", cm.E)]),
        _kernel("F", f_doc, [q2, dq2], [("F", cm.F)]),
        _kernel("X", "X = [E; I] (n x m), rows in [q1; q2] order.", [q2], [("X", cm.X)]),
        _kernel("Mbar", "Reduced inertia X' M X (2.6), nominal parameters." + arm, [q2], [("Mbar", cm.Mbar)]),
        _kernel("Cbar", "Reduced Coriolis matrix X' M [F; 0] + X' C X (2.6), Christoffel C.",
                    [q2, dq2], [("Cbar", cm.Cbar[CHRISTOFFEL])]),
        _kernel("Cbar_ne", "Reduced Coriolis matrix with the Newton-Euler factorization of C.",
                    [q2, dq2], [("Cbar", cm.Cbar[NEWTON_EULER])]),
        _kernel("Gbar", "Reduced gravity X' G (2.6), nominal parameters.", [q2], [("Gbar", cm.Gbar)]),
        _kernel("w1", "Regressor of the force part (3.1): w1 @ theta1 = (M11 E + M12) u + "
                    "(M11 F + C1 X) v + G1, Christoffel C, base parameters." + wf, slotine, [("w1", reg.w1)]),
        _kernel("w2", "Regressor of the motion rows (3.2): w2 @ theta2 = (M21 E + M22) u + "
                    "(M21 F + C2 X) v + G2, Christoffel C, base parameters." + wf, slotine, [("w2", reg.w2)]),
        _kernel("M", "Joint-space inertia of the chain, robot joint order, nominal parameters." + arm,
                    [("q", cm.q)], [("M", cm.M)]),
        _kernel("C", "Christoffel Coriolis matrix C(q, dq) (Pinocchio's computeCoriolisMatrix).",
                    [("q", cm.q), ("dq", cm.dq)], [("C", cm.C[CHRISTOFFEL])]),
        _kernel("C_ne", "Newton-Euler factorization of C(q, dq): C_ne dq = C dq, C_ne v = the "
                    "recursion at reference velocity v, zero acceleration, minus G.",
                    [("q", cm.q), ("dq", cm.dq)], [("C", cm.C[NEWTON_EULER])]),
        _kernel("G", "Generalized gravity G(q).", [("q", cm.q)], [("G", cm.G)]),
    ] + ([] if task else [
        _kernel("desired", "Desired q2d, dq2d, ddq2d and lambda_d at time t.", [("t", d.t)],
                    [("q2d", d.q2d), ("dq2d", d.dq2d), ("ddq2d", d.ddq2d), ("lam_d", d.lam_d)]),
    ])
