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


def test_multiply_adds_are_the_same_doubles_unfused():
    """codegen.printers.multiply_adds: every fused sum is a * b + c with the negations moved
    into a or c, the same double as the unfused x -/+ p*q (negation is exact); a product read
    twice, or an output, is never fused away; the C lines call the macro and drop the product."""
    import random

    from ahcgen.codegen.printers import c_statements, multiply_adds

    x = ca.SX.sym("x", 4)
    p = x[0] * x[1]
    shared = x[2] * x[3]
    outs = [x[3] - p, shared + x[0], shared - x[1], x[0] * x[2] - x[3], x[1] * x[3]]
    k = make_kernel("k", "", [("x", x)], [("o", ca.vertcat(*outs))])
    fused = multiply_adds(k)
    values = {}
    rng = random.Random(3)
    xs = [rng.uniform(-2, 2) for _ in range(4)]
    for ins in k.body:  # evaluate the SSA body in Python doubles
        a = [values[w] for w in ins.args]
        if ins.op == "input":
            values[ins.out] = xs[ins.input[1]]
        elif ins.op == "const":
            values[ins.out] = ins.value
        elif ins.op == "neg":
            values[ins.out] = -a[0]
        else:
            values[ins.out] = {"+": lambda u, v: u + v, "-": lambda u, v: u - v, "*": lambda u, v: u * v}[ins.symbol](*a)

    def term(t):
        return -values[int(t[2:])] if t.startswith("-") else values[int(t[1:])]

    for slot, (a, b, c, prod) in fused.items():
        assert term(a) * term(b) + term(c) == values[slot]
    products = {f[3] for f in fused.values()}
    # the shared product (two readers) and the output product are not fused away
    for slot in products:
        assert sum(slot in ins.args for ins in k.body) == 1
        assert all(slot not in r for r in k.results)
    assert len(fused) == 2, fused  # x3 - x0 x1 and x0 x2 - x3; x2 x3 is read twice
    lines = c_statements(k, ["x"], ["o"], muladd="K_MULADD")
    assert sum("K_MULADD(" in ln for ln in lines) == 2
    assert not any(ln.startswith(tuple(f"w{s} =" for s in products)) for ln in lines)
    assert c_statements(k, ["x"], ["o"]) == c_statements(k, ["x"], ["o"], muladd=None)


def test_constant_chains_fold_only_when_asked():
    """make_kernel(reassociate=True), the controllers' ticks (docs/performance.md, "Constant
    chains"): x + c1 + c2 - c3 is one addition of the summed constant, a partial sum read
    elsewhere stays; without it the kernel is casadi's instruction for instruction."""
    x = ca.SX.sym("x", 2)
    chain = ((x[0] + 0.1) + 0.25) - 0.7
    shared = x[1] + 0.3  # read by two outputs: not folded into either
    outs = ca.vertcat(chain, shared + 0.5, shared * x[0])

    def adds(k):
        return sum(ins.op == "binop" and ins.symbol in "+-" for ins in k.body)

    exact = make_kernel("t", "", [("x", x)], [("y", outs)])
    folded = make_kernel("t", "", [("x", x)], [("y", outs)], reassociate=True)
    assert adds(exact) == 5 and adds(folded) == 3
    f = ca.Function("f", [x], [outs])
    rng = np.random.default_rng(1)
    for _ in range(20):
        v = rng.normal(size=2)
        want = np.asarray(f(v)).ravel()
        assert np.array_equal(run(exact, [v])[0], want)
        got = run(folded, [v])[0]
        assert got[0] == v[0] + (0.25 + 0.1 - 0.7)  # the constants summed once, at build time
        assert np.array_equal(got[1:], want[1:]) and abs(got[0] - want[0]) <= 4e-16 * (1 + abs(want[0]))
