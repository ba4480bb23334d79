"""Kernels: named inputs and outputs, and the straight-line CSE'd assignments between them.

A kernel is what every printer (Python, C) and every counter (flops) reads.  It is built
from casadi SX expressions: casadi's SX Function with common-subexpression elimination
turns the expression graph into a register-allocated instruction list, which we copy into
plain Python tuples so that nothing downstream needs casadi.
"""
from __future__ import annotations

import functools
from collections import Counter
from dataclasses import dataclass, field
from typing import NamedTuple

import casadi as ca

from .functions import CALLS, COMPARISONS

# opcode -> (kind, symbol or function name, arity); kind decides how printers render it
#   "binop": infix a OP b;  "neg": -a;  "call": name(a[, b]);  "sq"/"twice"/"inv": fixed forms
OPS = {
    ca.OP_ADD: ("binop", "+", 2), ca.OP_SUB: ("binop", "-", 2),
    ca.OP_MUL: ("binop", "*", 2), ca.OP_DIV: ("binop", "/", 2),
    ca.OP_NEG: ("neg", "-", 1), ca.OP_SQ: ("sq", "sq", 1), ca.OP_TWICE: ("twice", "2*", 1),
    ca.OP_INV: ("inv", "1/", 1),
    # comparisons (abs and sign are built from them, see ahcgen.functions)
    **{op: ("binop", sym, 2) for op, sym in COMPARISONS.items()},
    # function calls, from the one function table (C names; printers map them for Python)
    **{op: ("call", c_name, arity) for op, (c_name, _, arity) in CALLS.items()},
}

#: which operation counter each kind of instruction adds to (see README, "What is counted")
COUNT_CLASS = {"<": "add", "<=": "add", "+": "add", "-": "add", "*": "mul", "/": "div", "neg": "add", "sq": "mul",
               "twice": "mul", "inv": "div"}


class Instr(NamedTuple):
    """One assignment ``w[out] = op(w[args...])``, or a load of an input element / constant.
    A named tuple: immutable, and cheap to build for the 10^4-10^5 instructions of a robot
    (``_replace`` gives a rewritten copy)."""

    op: str  # "input", "const", "binop", "neg", "sq", "twice", "inv", "call"
    out: int  # work slot written
    args: tuple[int, ...] = ()  # work slots read
    symbol: str = ""  # operator or function name
    value: float = 0.0  # for "const"
    input: tuple[int, int] = (0, 0)  # for "input": (input index, element)


@dataclass(frozen=True)
class Port:
    """A named dense input or output; elements are addressed in row-major order."""

    name: str
    shape: tuple[int, int]
    matrix: bool = False  # a matrix even when it has one column (printed 2-D)

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass(frozen=True)
class Kernel:
    name: str
    doc: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    body: tuple[Instr, ...]
    #: per output, per row-major element: the work slot holding it, or None for a structural zero
    results: tuple[tuple[int | None, ...], ...]

    def op_counts(self) -> dict[str, int]:
        """Arithmetic of one call: add (incl. subtraction and negation), mul (incl. squares
        and doublings), div (incl. reciprocals), fun (sin, cos, sqrt, pow, ...).
        Counted once per kernel (the body is immutable); a fresh dict each call."""
        return dict(self._counts)

    @functools.cached_property
    def _counts(self) -> dict[str, int]:
        c = Counter({"add": 0, "mul": 0, "div": 0, "fun": 0})
        for ins in self.body:
            if ins.op in ("input", "const"):
                continue
            key = ins.symbol if ins.op == "binop" else ins.op
            c["fun" if ins.op == "call" else COUNT_CLASS[key]] += 1
        out = dict(c)
        out["total"] = sum(out.values())
        return out



def _shape(x) -> tuple[int, int]:
    return int(x.shape[0]), int(x.shape[1])


def make_kernel(name: str, doc: str, inputs: list[tuple[str, ca.SX]],
                outputs: list[tuple[str, ca.SX]], matrices: tuple[str, ...] = (),
                reassociate: bool = False) -> Kernel:
    """CSE the outputs and copy casadi's instruction list.  Inputs are SX symbol vectors or
    matrices (row-major element order in the generated code); outputs any SX matrices;
    outputs named in ``matrices`` are matrices even with one column (e.g. a (1, 1) E).
    ``reassociate`` (the controllers' ticks) adds a rewrite that changes a result in its
    last bits, not bit for bit casadi's evaluation: chains of constant additions folded
    (_fold_constant_chains; docs/performance.md, "Constant chains")."""
    # row-major flattening; a sparse input (a diagonal gain) is the vector of its nonzeros
    in_sx = [ca.vec(x.T) if x.is_dense() else ca.vertcat(*x.nonzeros()) for _, x in inputs]
    out_sx = [ca.vec(ca.densify(x).T) for _, x in outputs]
    out_sx = ca.cse(out_sx)  # one CSE over all outputs: tau and y share their work
    # SSA: one work slot per value (no register reuse), so outputs can be read at the end
    fun = ca.Function(name, in_sx, out_sx, {"allow_free": False, "live_variables": False})
    body, results = _instructions(name, fun)
    body = _drop_dead(body, results)
    body, results = _fold_negations(body, results)
    if reassociate:
        body = _fold_constant_chains(body, results)
    return Kernel(name, doc, tuple(Port(n, _shape(x) if x.is_dense() else (x.nnz(), 1)) for n, x in inputs),
                  tuple(Port(n, _shape(x), n in matrices or _shape(x)[1] > 1) for n, x in outputs), tuple(body),
                  tuple(tuple(r) for r in results))


def _drop_dead(body: list[Instr], results) -> list[Instr]:
    """Remove assignments whose value is never read (casadi keeps unused input loads)."""
    live = {w for r in results for w in r if w is not None}
    kept = []
    for ins in reversed(body):
        if ins.out in live:
            kept.append(ins)
            live.discard(ins.out)
            live.update(ins.args)
    return kept[::-1]


def _instructions(name: str, fun: ca.Function) -> tuple[list[Instr], list[list[int | None]]]:
    """casadi's instruction list of ``fun`` as Instr, and per output, per row-major element,
    the slot holding it (None: a structural zero).  casadi addresses output nonzeros; they
    are mapped to dense (row-major) element indices."""
    body: list[Instr] = []
    results: list[list[int | None]] = [[None] * fun.numel_out(o) for o in range(fun.n_out())]
    dense_index = [fun.sparsity_out(o).row() for o in range(fun.n_out())]
    append = body.append
    for k in range(fun.n_instructions()):
        op = fun.instruction_id(k)
        outs = fun.instruction_output(k)
        if op == ca.OP_INPUT:
            ins = fun.instruction_input(k)
            append(Instr("input", outs[0], input=(ins[0], ins[1])))
        elif op == ca.OP_OUTPUT:
            results[outs[0]][dense_index[outs[0]][outs[1]]] = fun.instruction_input(k)[0]
        elif op == ca.OP_CONST:
            append(Instr("const", outs[0], value=float(fun.instruction_constant(k))))
        elif op in OPS:
            kind, sym, arity = OPS[op]
            if op == ca.OP_CONSTPOW:
                kind, sym = "call", "pow"
            append(Instr(kind, outs[0], tuple(fun.instruction_input(k)[:arity]), sym))
        else:
            raise NotImplementedError(f"{name}: casadi operation {op} has no printer")
    return body, results


# ---------------------------------------------------------------------------------------
# Folding negations (docs/performance.md, "Negations").  Every rewrite gives the same IEEE
# double (negation is exact and fl(b - a) = -fl(a - b)), up to the sign of an exact zero.

@dataclass
class _Graph:
    """The SSA body while a pass rewrites it: each slot's definition, how many reads each
    slot has, and the negations that disappeared (slot -> the slot holding its value)."""

    defs: dict[int, Instr]
    uses: Counter
    alias: dict[int, int] = field(default_factory=dict)
    new_consts: list[Instr] = field(default_factory=list)
    next_slot: int = 0

    @classmethod
    def of(cls, body: list[Instr], results) -> "_Graph":
        uses = Counter(a for ins in body for a in ins.args)
        uses.update(w for r in results for w in r if w is not None)
        defs = {ins.out: ins for ins in body}
        return cls(defs, uses, next_slot=max(defs, default=-1) + 1)

    def real(self, w: int) -> int:
        """The slot that holds w's value after the aliases."""
        while w in self.alias:
            w = self.alias[w]
        return w

    def rewrite(self, ins: Instr, **changes) -> Instr:
        """Redefine ins's slot with ``changes``."""
        new = ins._replace(**changes)
        self.defs[ins.out] = new
        return new

    def move_use(self, old: int, new: int) -> None:
        """One read of slot ``old`` now reads slot ``new``."""
        if old != new:
            self.uses[old] -= 1
            self.uses[new] += 1

    def constant(self, value: float) -> int:
        """A new slot holding ``value``."""
        c = Instr("const", self.next_slot, value=value)
        self.next_slot += 1
        self.defs[c.out] = c
        self.new_consts.append(c)
        return c.out


def _negated(g: _Graph, w: int) -> int | None:
    """A slot holding -w without a new operation, or None:

    * ``-(-a)`` -> ``a``; ``-c`` -> the constant ``-c`` (in place when w has one use);
    * when w has no other use, its definition is rewritten in place by _negate_into."""
    ins = g.defs[w]
    if ins.op == "neg":
        return g.real(ins.args[0])
    if ins.op == "const":
        if g.uses[w] == 1:
            g.rewrite(ins, value=-ins.value)
            return w
        return g.constant(-ins.value)
    if g.uses[w] != 1:
        return None
    return _negate_into(g, ins)


def _negate_into(g: _Graph, ins: Instr) -> int | None:
    """Rewrite the single-use definition ``ins`` into its own negation, or None:

    * ``-(a - b)`` -> ``b - a``;
    * ``-(a * b)``, ``-(a / b)``, ``-(2 a)`` -> a factor's negation pushed down;
    * ``-(a + b)`` -> ``(-a) - b`` (or ``(-b) - a``) when ``-a`` (``-b``) is free."""
    if ins.op == "binop" and ins.symbol == "-":
        g.rewrite(ins, args=ins.args[::-1])
        return ins.out
    if (ins.op == "binop" and ins.symbol in ("*", "/")) or ins.op == "twice":
        for k, a in enumerate(ins.args):
            na = _negated(g, a)
            if na is not None:
                g.move_use(a, na)
                g.rewrite(ins, args=ins.args[:k] + (na,) + ins.args[k + 1:])
                return ins.out
        return None
    if ins.op == "binop" and ins.symbol == "+":
        for a, other in (ins.args, ins.args[::-1]):
            na = _negated(g, a)
            if na is not None:  # -(a + other) = (-a) - other
                g.move_use(a, na)
                g.rewrite(ins, symbol="-", args=(na, other))
                return ins.out
    return None


def _fold_at_use(g: _Graph, ins: Instr) -> bool:
    """A negation read by a sum or a difference goes into the operator:
    ``x + (-z)`` -> ``x - z``, ``x - (-z)`` -> ``x + z``, ``(-z) + y`` -> ``y - z``."""
    if not (ins.op == "binop" and ins.symbol in ("+", "-")):
        return False
    x, y = ins.args
    if x == y:
        return False
    if g.defs[y].op == "neg":
        z = g.real(g.defs[y].args[0])
        g.move_use(y, z)
        g.rewrite(ins, symbol="+" if ins.symbol == "-" else "-", args=(x, z))
        return True
    if ins.symbol == "+" and g.defs[x].op == "neg":
        z = g.real(g.defs[x].args[0])
        g.move_use(x, z)
        g.rewrite(ins, symbol="-", args=(y, z))
        return True
    return False


def _push_negation(g: _Graph, ins: Instr) -> None:
    """A negation ``w = -a`` whose value another slot can hold without an operation
    (_negated) becomes an alias of that slot."""
    a = ins.args[0]
    target = _negated(g, a)
    if target is not None:
        g.alias[ins.out] = target
        g.uses[a] -= 1  # the negation's own read
        g.uses[target] += g.uses[ins.out]


def _fold_negations(body: list[Instr], results):
    """Remove negations by operand swaps, exactly: in program order, each instruction reads
    through the aliases made so far, folds a negated operand into its operator
    (_fold_at_use), or, being a negation, disappears into its operand (_push_negation).
    The body is SSA (one slot per value), so a negation that disappears is replaced by an
    alias of the slot holding its value."""
    g = _Graph.of(body, results)
    order = [ins.out for ins in body]
    for w in order:
        ins = g.defs[w]
        args = tuple(g.real(a) for a in ins.args)
        if args != ins.args:
            ins = g.rewrite(ins, args=args)
        if _fold_at_use(g, ins):
            continue
        if ins.op == "neg":
            _push_negation(g, ins)
    results = tuple(tuple(None if r is None else g.real(r) for r in res) for res in results)
    new_body = g.new_consts + [g.defs[w] for w in order if w not in g.alias]
    return _drop_dead(new_body, results), results


# ---------------------------------------------------------------------------------------
# Reassociation (docs/performance.md, "Constant chains"): changes a value by a rounding or
# two, so only the controllers' ticks ask for it (make_kernel's ``reassociate``); the
# printers and counters read the result as any body.

def _const_term(g: _Graph, ins: Instr) -> tuple[int, float] | None:
    """(x, c) with ins = x + c, for ``x + c``, ``c + x`` and ``x - c`` (c a constant), else None."""
    if ins.op != "binop" or ins.symbol not in ("+", "-"):
        return None
    a, b = ins.args
    if g.defs[b].op == "const" and g.defs[a].op != "const":
        return a, (g.defs[b].value if ins.symbol == "+" else -g.defs[b].value)
    if ins.symbol == "+" and g.defs[a].op == "const" and g.defs[b].op != "const":
        return b, g.defs[a].value
    return None


def _fold_constant_chains(body: list[Instr], results) -> list[Instr]:
    """``t = x + c1; u = t + c2`` with t read only by u becomes ``u = x + (c1 + c2)`` (also
    with subtractions of constants): the constant offsets of a chain's placements summed
    once at build time instead of one addition each per tick."""
    g = _Graph.of(body, results)
    order = [ins.out for ins in body]
    gone: set[int] = set()
    for w in order:
        term = _const_term(g, g.defs[w])
        if term is None:
            continue
        x, c = term
        inner = _const_term(g, g.defs[x])
        if inner is None or g.uses[x] != 1:
            continue
        x2, c2 = inner
        total = c + c2
        ins = g.defs[w]
        for a in ins.args:
            g.uses[a] -= 1
        gone.add(x)
        g.uses[x2] += 1
        k = g.constant(abs(total))
        g.uses[k] += 1
        g.rewrite(ins, op="binop", symbol="+" if total >= 0 else "-", args=(x2, k))
    new_body = g.new_consts + [g.defs[w] for w in order if w not in gone]
    return _drop_dead(new_body, results)
