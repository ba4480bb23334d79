"""Kernel negation folding (ahcgen.kernel._fold_negations, docs/performance.md): the folded
instruction list gives the same doubles as casadi's own evaluation of the expressions, and
the patterns it promises are gone."""
from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from ahcgen.kernel import make_kernel

BIN = {"+": lambda a, b: a + b, "-": lambda a, b: a - b, "*": lambda a, b: a * b, "/": lambda a, b: a / b}
CALL = {"sin": math.sin, "cos": math.cos, "sqrt": math.sqrt}


def run(kernel, inputs):
    """Interpret the kernel's instruction list (the printers' semantics)."""
    w = {}
    for ins in kernel.body:
        a = [w[i] for i in ins.args]
        if ins.op == "input":
            w[ins.out] = float(inputs[ins.input[0]][ins.input[1]])
        elif ins.op == "const":
            w[ins.out] = ins.value
        elif ins.op == "binop":
            w[ins.out] = BIN[ins.symbol](*a)
        elif ins.op == "neg":
            w[ins.out] = -a[0]
        elif ins.op == "sq":
            w[ins.out] = a[0] * a[0]
        elif ins.op == "twice":
            w[ins.out] = 2.0 * a[0]
        elif ins.op == "inv":
            w[ins.out] = 1.0 / a[0]
        else:
            w[ins.out] = CALL[ins.symbol](*a)
    return [np.array([0.0 if s is None else w[s] for s in r]) for r in kernel.results]


def negations(kernel):
    return sum(ins.op == "neg" for ins in kernel.body)


def test_patterns_fold():
    x = ca.SX.sym("x", 4)
    a, b, c, d = (x[i] for i in range(4))
    outs = [-(a - b), -(3.0 * (c - d)), a + (-ca.sin(b)), c - (-ca.cos(d)), -(ca.sin(a) * (b - c)),
            -(-ca.sqrt(d * d + 1.0)), -((a - c) + ca.cos(b))]
    k = make_kernel("t", "", [("x", x)], [("y", ca.vertcat(*outs))])
    assert negations(k) == 0
    f = ca.Function("f", [x], [ca.vertcat(*outs)])
    rng = np.random.default_rng(0)
    for _ in range(20):
        v = rng.normal(size=4)
        assert np.array_equal(run(k, [v])[0], np.asarray(f(v)).ravel())


def test_shared_values_are_not_rewritten():
    """-(a - b) where a - b is also an output: the difference must stay, the negation too."""
    x = ca.SX.sym("x", 2)
    diff = x[0] - x[1]
    k = make_kernel("t", "", [("x", x)], [("y", ca.vertcat(diff, -diff, diff * diff))])
    v = np.array([0.3, -1.7])
    y = run(k, [v])[0]
    assert np.array_equal(y, [2.0, -2.0, 4.0])


@pytest.mark.parametrize("seed", range(5))
def test_random_expressions_evaluate_identically(seed):
    """Random expression graphs full of negations and shared nodes: bit-identical values."""
    rng = np.random.default_rng(seed)
    x = ca.SX.sym("x", 5)
    nodes = [x[i] for i in range(5)] + [ca.SX(1.5), ca.SX(-0.25)]
    for _ in range(60):
        i, j = rng.integers(0, len(nodes), 2)
        op = rng.integers(0, 7)
        u, v = nodes[i], nodes[j]
        nodes.append([u + v, u - v, u * v, -u, -(u - v), u + (-v), ca.sin(u) * -v][op])
    outs = ca.vertcat(*nodes[-12:])
    k = make_kernel("t", "", [("x", x)], [("y", outs)])
    f = ca.Function("f", [x], [outs])
    for _ in range(10):
        v = rng.normal(size=5)
        got, want = run(k, [v])[0], np.asarray(f(v)).ravel()
        assert np.array_equal(got == 0.0, want == 0.0) and np.array_equal(got, want)
    ref = ca.Function("g", [x], [ca.cse(outs)])
    assert negations(k) <= sum(ref.instruction_id(i) == ca.OP_NEG for i in range(ref.n_instructions()))
