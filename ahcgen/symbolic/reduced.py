"""The symbolic constrained model (docs/theory.md section 1): X, the full M, C, G of the chain,
the reduced Mbar, Cbar, Gbar (2.6) and the regressors w1, w2 of (3.1)-(3.3).

All quantities are casadi SX in a handful of symbol vectors, built by one recursive
Newton-Euler pass per quantity (shared nodes, no closed-form Lagrangian).  The reduced
quantities are functions of the constraint's configuration ``config`` (q2 for an explicit
Omega, the full q for a surface) and dq2, v, u: whatever the form, through one interface."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..description.schema import RobotSpec
from . import friction as fr
from . import newton_euler as ne
from .chain import chain_links
from .constraint import ConstraintForm, assemble, constraint_form, split_rows


@dataclass(frozen=True)
class ConstrainedModel:
    spec: RobotSpec
    # the configuration (ck.config: q2, or q on a surface), dq2 and the Slotine-Li
    # arguments v (a velocity), u (an acceleration)
    config: ca.SX
    dq2: ca.SX
    v: ca.SX
    u: ca.SX
    ck: ConstraintForm
    X: ca.SX  # [E; I] in [q1; q2] row order
    # the full chain, in symbols q, dq (robot order), nominal parameters
    q: ca.SX
    dq: ca.SX
    M: ca.SX
    C: dict  # factorization -> C(q, dq)
    G: ca.SX
    # reduced dynamics (2.6), nominal parameters
    Mbar: ca.SX
    Cbar: dict  # factorization -> Cbar(q2, dq2)
    Gbar: ca.SX
    # regressors of (3.1)-(3.2) in the 10n standard parameters (Christoffel C), then one
    # column per friction/armature parameter (spec.friction_columns(), symbolic/friction.py)
    w1_std: ca.SX
    w2_std: ca.SX
    #: the chain at the constrained state (3.1): its links at q(config), and dq = X dq2,
    #: v_full = X v, a_full = X u + [F v; 0] in robot order (what w1_std, w2_std are built on)
    chain: tuple = ()

    @property
    def E(self) -> ca.SX:
        return self.ck.E

    @property
    def F(self) -> ca.SX:
        return self.ck.F


def nominal_parameters(spec: RobotSpec) -> list[list[float]]:
    return [[float(x) for x in j.inertia.parameters()] for j in spec.joints]


def constrained_state(spec: RobotSpec, ck: ConstraintForm, v: ca.SX, u: ca.SX):
    """q on the constraint, dq = P X dq2, v_full = P X v, a_full = P (X u + [F v; 0])  (2.2), (3.1)."""
    dq = assemble(spec, ca.mtimes(ck.E, ck.dq2), ck.dq2)
    v_full = assemble(spec, ca.mtimes(ck.E, v), v)
    a_full = assemble(spec, ca.mtimes(ck.E, u) + ca.mtimes(ck.F, v), u)
    return ck.q, dq, v_full, a_full


def derive(spec: RobotSpec) -> ConstrainedModel:
    n, m = spec.n, spec.m
    ck = constraint_form(spec)
    v, u = (ca.SX.sym(name, m) for name in ("v", "u"))
    X = ca.vertcat(ck.E, ca.SX.eye(m))
    params = nominal_parameters(spec)
    g = spec.gravity

    # the full chain: M ddq + C(q, dq) v + G as one recursion, then read off the blocks
    q, dq, vf, af = (ca.SX.sym(name, n) for name in ("q", "dq", "vf", "af"))
    links = chain_links(spec.joints, q)
    G = ne.torques(links, ca.SX.zeros(n), ca.SX.zeros(n), ca.SX.zeros(n), g, params, ne.CHRISTOFFEL)
    M = ca.jacobian(ne.torques(links, ca.SX.zeros(n), ca.SX.zeros(n), af, [0, 0, 0], params,
                               ne.CHRISTOFFEL), af)
    C = {mode: ca.jacobian(ne.torques(links, dq, vf, ca.SX.zeros(n), [0, 0, 0], params, mode), vf)
         for mode in ne.FACTORIZATIONS}
    if fr.has_armature(spec):  # rotor inertia: M + Ia (docs/theory.md section 10)
        M = M + ca.diag(fr.armature(spec))

    # the constrained state and the reduced dynamics: Mbar u + Cbar v + Gbar = X' (M a + C v + G)  (2.6)
    qc, dqc, vc, ac = constrained_state(spec, ck, v, u)
    links_c = chain_links(spec.joints, qc)

    def xt(full):  # X' applied to a robot-order quantity: E' h1 + h2
        h1, h2 = split_rows(spec, full)
        return ca.mtimes(ck.E.T, h1) + h2

    Gbar = xt(ne.torques(links_c, ca.SX.zeros(n), ca.SX.zeros(n), ca.SX.zeros(n), g, params, ne.CHRISTOFFEL))
    Mbar = ca.jacobian(xt(ne.torques(links_c, ca.SX.zeros(n), ca.SX.zeros(n),
                                     assemble(spec, ca.mtimes(ck.E, u), u), [0, 0, 0], params,
                                     ne.CHRISTOFFEL)), u)
    Cbar = {mode: ca.jacobian(xt(ne.torques(links_c, dqc, vc,
                                            assemble(spec, ca.mtimes(ck.F, v), ca.SX.zeros(m)),
                                            [0, 0, 0], params, mode)), v)
            for mode in ne.FACTORIZATIONS}
    if fr.has_armature(spec):  # X' Ia X and X' Ia [F; 0]: the rotor inertia's share of (2.6)
        ia = fr.armature(spec)
        Mbar = Mbar + ca.jacobian(xt(ia * assemble(spec, ca.mtimes(ck.E, u), u)), u)
        cbar_a = ca.jacobian(xt(ia * assemble(spec, ca.mtimes(ck.F, v), ca.SX.zeros(m))), v)
        Cbar = {mode: c + cbar_a for mode, c in Cbar.items()}

    # (3.1)-(3.2): the q1 rows and the q2 rows of Y at the constrained state, then the friction
    # and armature columns: Fv on v, Fc on the measured dq, Ia on the acceleration
    Y = ne.regressor(links_c, dqc, vc, ac, g, ne.CHRISTOFFEL)
    if spec.friction_columns():
        Y = ca.horzcat(Y, fr.regressor(spec, dqc, vc, ac))
    w1_std, w2_std = split_rows(spec, Y)
    return ConstrainedModel(spec, ck.config, ck.dq2, v, u, ck, X, q, dq, M, C, G, Mbar, Cbar, Gbar, w1_std, w2_std,
                            (links_c, dqc, vc, ac))
