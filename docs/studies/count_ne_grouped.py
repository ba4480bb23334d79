"""What the Newton-Euler tick would cost adapting grouped parameters (counts, not times).

    python docs/studies/count_ne_grouped.py [--examples ur6 panda]

Issue 14 names one lever for the Newton-Euler tick's operation count: adapt grouped (base)
parameters per link, in the Khalil-Gautier manner, so that parameters that never act are
neither computed nor adapted.  This measures it exactly, without changing the controller:

1. the base parameters of C2)'s own regressor, Y(q, dq, dq_r, ddq_r) in the Newton-Euler
   factorization, on the constraint (``symbolic.base_parameters.reduce_columns`` of Y at
   random constrained states): a kept set B of the 10 n standard parameters and
   theta_b = T pi;
2. the controller built with the parameters outside B held at zero and their adaptation
   entries not computed (the recursion with pi embedded as theta_b at B and 0 elsewhere
   gives Y_B theta_b = Y pi, and the grouped law's rate is w_B, the entries of w at B);
3. checked: at random states, that tick's torque with m_hat = embed(T pi) equals the
   controller's with m_hat = pi, and its w_B satisfies w = T' w_B (so the grouped law has
   the same power identity, docs/theory.md section 5);
4. printed: the operation counts of both ticks with Gamma^-1 y (diagonal).

It is a measurement of the lever, not a controller: the generated Newton-Euler controller
adapts the 10 n standard parameters (docs/performance.md, "What the laws cost")."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from unittest import mock

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))
from harness import EXAMPLES  # noqa: E402  (it also puts this checkout's ahcgen first on the path)


def base_of_ne_regressor(cm, states: int = 200):
    """B and T of C2)'s regressor (Newton-Euler factorization) on the constraint, from half
    of ``states`` random constrained states (controllers.model.sample_states) and checked
    at the other half."""
    from ahcgen.controllers.model import sample_states
    from ahcgen.symbolic import newton_euler as ne
    from ahcgen.symbolic.base_parameters import reduce_columns
    from ahcgen.symbolic.chain import chain_links
    from ahcgen.symbolic.reduced import constrained_state

    spec = cm.spec
    q, dq, qdr, qddr = constrained_state(spec, cm.ck, cm.v, cm.u)  # (2.2), (3.1)
    Y = ne.regressor(chain_links(spec.joints, q), dq, qdr, qddr, spec.gravity, ne.NEWTON_EULER)
    f = ca.Function("Y", [cm.config, cm.dq2, cm.v, cm.u], [Y])
    rows = [np.array(f(*state)) for state in sample_states(cm, states)]
    return reduce_columns(np.vstack(rows[: states // 2]), fresh=np.vstack(rows[states // 2:]))


def grouped_controller(cm, away: frozenset[int]):
    """The Newton-Euler controller with the standard parameters ``away`` (flat index
    10 i + k: those outside the base set) held at zero in the recursion and their
    adaptation entries not computed."""
    from ahcgen.controllers import newton_euler as cne
    from ahcgen.symbolic import newton_euler as ne

    real = ne.adaptive_recursion

    def grouped(links, qd, qdr, qddr_rho, params, gravity):
        held = [[0 if 10 * i + k in away else p for k, p in enumerate(row)] for i, row in enumerate(params)]
        tau, w = real(links, qd, qdr, qddr_rho, held, gravity)
        return tau, [ca.vertcat(*[0 if 10 * i + k in away else wi[k] for k in range(10)])
                     for i, wi in enumerate(w)]

    with mock.patch.object(ne, "adaptive_recursion", grouped):
        return cne.newton_euler_controller(cm)


def check_exact(cm, standard, grouped, bp, trials: int = 5, seed: int = 1) -> tuple[float, float]:
    """Largest relative differences, over random inputs, of the grouped tick's torque (at
    m_hat = embed(T pi)) against the standard one's (at pi), and of T' w_B against w."""
    from ahcgen.controllers.model import sample_states

    n = cm.spec.n

    def function(c):
        tau, y = c.stages[-1][1][:2]  # the last stage ends with (tau, y)
        return ca.Function("tick", [s for _, s in c.inputs], [tau, y])

    fs, fg = function(standard), function(grouped)
    names = [nm for nm, _ in standard.inputs]
    rng = np.random.default_rng(seed)
    d_tau = d_w = 0.0
    kept = list(bp.columns)
    states = sample_states(cm, trials, seed=seed)
    q_of = ca.Function("q", [cm.config], [cm.ck.q])
    for trial in range(trials):
        args = [ca.DM(s.sparsity(), rng.uniform(0.2, 1.2, s.nnz())) for _, s in standard.inputs]
        args[names.index("q")] = q_of(states[trial][0])  # a measured q on the constraint
        k = names.index("m_hat")
        pi = np.array(args[k]).ravel()  # row-major: 10 i + k
        embedded = np.zeros(10 * n)
        embedded[kept] = bp.T @ pi
        tau_s, y_s = (np.array(o).ravel() for o in fs(*args))
        tau_g, y_g = (np.array(o).ravel() for o in fg(*args[:k], ca.DM(embedded.reshape(n, 10)), *args[k + 1:]))
        if not all(np.isfinite(x).all() for x in (tau_s, y_s, tau_g, y_g)):
            raise ArithmeticError("a tick is not finite at a sampled state")
        d_tau = max(d_tau, np.abs(tau_g - tau_s).max() / max(np.abs(tau_s).max(), 1.0))
        d_w = max(d_w, np.abs(bp.T.T @ y_g[kept] - y_s).max() / max(np.abs(y_s).max(), 1.0))
    return d_tau, d_w


def measure(spec) -> dict:
    from ahcgen.controllers import newton_euler as cne
    from ahcgen.flops.opcounts import gamma_counts
    from ahcgen.symbolic.friction import link_block
    from ahcgen.symbolic.reduced import derive

    if link_block(spec) != 10:
        raise SystemExit(f"count_ne_grouped: {spec.name} has friction or armature columns; "
                         "this measures the 10 inertial parameters per link only")
    cm = derive(spec)
    bp = base_of_ne_regressor(cm)
    away = frozenset(range(10 * spec.n)) - set(bp.columns)
    standard = cne.newton_euler_controller(cm)
    grouped = grouped_controller(cm, away)
    d_tau, d_w = check_exact(cm, standard, grouped, bp)
    block = 10 * spec.n
    return {"n": spec.n, "standard": block, "base": len(bp.columns),
            "ops_standard": standard.kernel.op_counts()["total"] + gamma_counts((block,))["total"],
            "ops_grouped": grouped.kernel.op_counts()["total"] + gamma_counts((len(bp.columns),))["total"],
            "d_tau": d_tau, "d_w": d_w}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--examples", nargs="*", default=["ur6", "panda"])
    args = ap.parse_args()

    from ahcgen.description.load import load_robot

    print("| example | n | parameters adapted | operations per tick (with Gamma^-1 y) | torque, w = T' w_B |")
    print("|---|---|---|---|---|")
    for name in args.examples:
        r = measure(load_robot(EXAMPLES[name]))
        print(f"| {name} | {r['n']} | {r['standard']} standard -> {r['base']} grouped | "
              f"{r['ops_standard']} -> {r['ops_grouped']} | exact to {max(r['d_tau'], r['d_w']):.1e} |")


if __name__ == "__main__":
    main()
