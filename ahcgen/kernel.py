"""Kernels: named inputs and outputs, and the straight-line CSE'd assignments between them.

A kernel is what every printer (Python, C) and every counter (flops) reads.  It is built
from casadi SX expressions: casadi's SX Function with common-subexpression elimination
turns the expression graph into a register-allocated instruction list, which we copy into
plain Python tuples so that nothing downstream needs casadi.
"""
from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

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


@dataclass(frozen=True)
class Instr:
    """One assignment ``w[out] = op(w[args...])``, or a load of an input element / constant."""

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
        cached = self.__dict__.get("_op_counts")
        if cached is None:
            cached = self._count()
            self.__dict__["_op_counts"] = cached
        return dict(cached)

    def _count(self) -> dict[str, int]:
        c = Counter({"add": 0, "mul": 0, "div": 0, "fun": 0})
        for ins in self.body:
            if ins.op in ("input", "const"):
                continue
            key = ins.symbol if ins.op == "binop" else ins.op
            c["fun" if ins.op == "call" else COUNT_CLASS[key]] += 1
        out = dict(c)
        out["total"] = sum(out.values())
        return out



def _instr(op: str, out: int, args: tuple[int, ...] = (), symbol: str = "", value: float = 0.0,
           input: tuple[int, int] = (0, 0)) -> Instr:
    """Instr(...) without the frozen dataclass's per-field __setattr__ (3x cheaper; equal,
    same hash and repr)."""
    ins = object.__new__(Instr)
    ins.__dict__.update(op=op, out=out, args=args, symbol=symbol, value=value, input=input)
    return ins


def _shape(x) -> tuple[int, int]:
    return int(x.shape[0]), int(x.shape[1])


def make_kernel(name: str, doc: str, inputs: list[tuple[str, ca.SX]],
                outputs: list[tuple[str, ca.SX]], matrices: tuple[str, ...] = ()) -> Kernel:
    """CSE the outputs and copy casadi's instruction list.  Inputs are SX symbol vectors or
    matrices (row-major element order in the generated code); outputs any SX matrices;
    outputs named in ``matrices`` are matrices even with one column (e.g. a (1, 1) E)."""
    # row-major flattening; a sparse input (a diagonal gain) is the vector of its nonzeros
    in_sx = [ca.vec(x.T) if x.is_dense() else ca.vertcat(*x.nonzeros()) for _, x in inputs]
    out_sx = [ca.vec(ca.densify(x).T) for _, x in outputs]
    out_sx = ca.cse(out_sx)  # one CSE over all outputs: tau and y share their work
    # SSA: one work slot per value (no register reuse), so outputs can be read at the end
    fun = ca.Function(name, in_sx, out_sx, {"allow_free": False, "live_variables": False})
    body: list[Instr] = []
    results: list[list[int | None]] = [[None] * int(x.numel()) for x in out_sx]
    # casadi addresses output nonzeros; map them to dense (row-major) element indices
    dense_index = [fun.sparsity_out(o).row() for o in range(len(out_sx))]
    # the SWIG entry points directly (one Python layer less per call: ~100k instructions)
    c = ca._casadi
    iid, iin, iout, iconst = (c.Function_instruction_id, c.Function_instruction_input,
                              c.Function_instruction_output, c.Function_instruction_constant)
    append = body.append
    for k in range(fun.n_instructions()):
        op = iid(fun, k)
        ins = iin(fun, k)
        outs = iout(fun, k)
        if op == ca.OP_INPUT:
            append(_instr("input", outs[0], input=(ins[0], ins[1])))
        elif op == ca.OP_OUTPUT:
            results[outs[0]][dense_index[outs[0]][outs[1]]] = ins[0]
        elif op == ca.OP_CONST:
            append(_instr("const", outs[0], value=float(iconst(fun, k))))
        elif op in OPS:
            kind, sym, arity = OPS[op]
            args = tuple(ins[:arity])
            if op == ca.OP_CONSTPOW:
                kind, sym = "call", "pow"
            append(_instr(kind, outs[0], args, sym))
        else:
            raise NotImplementedError(f"{name}: casadi operation {op} has no printer")
    body = _drop_dead(body, results)
    body, results = _fold_negations(body, results)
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


def _fold_negations(body: list[Instr], results):
    """Remove negations by operand swaps, exactly (docs/performance.md, "Negations"):

    * at a use: ``x + (-z)`` -> ``x - z``, ``(-z) + x`` -> ``x - z``, ``x - (-z)`` -> ``x + z``;
    * a negation whose operand has no other use is pushed into it: ``-(a - b)`` -> ``b - a``,
      ``-(-a)`` -> ``a``, ``-c`` -> the constant ``-c``, ``-(a * b)``, ``-(a / b)`` and
      ``-(2 a)`` -> the factor's negation pushed down, ``-(a + b)`` -> ``(-a) - b`` when ``-a``
      is free.

    Every rewrite gives the same IEEE double (negation is exact and fl(b - a) = -fl(a - b)),
    up to the sign of an exact zero.  The body is SSA (one slot per value), so a negation
    that disappears is replaced by an alias of the slot holding its value."""
    defs = {ins.out: ins for ins in body}
    uses = Counter(a for ins in body for a in ins.args)
    uses.update(w for r in results for w in r if w is not None)
    alias: dict[int, int] = {}
    fresh = [max(defs, default=-1) + 1]
    consts: list[Instr] = []

    def real(w):
        while w in alias:
            w = alias[w]
        return w

    def replace(ins, **kw):
        new = _instr(**{**ins.__dict__, **kw})
        defs[ins.out] = new
        return new

    def negated(w):
        """A slot holding -w without a new operation (w's definition rewritten in place when
        w has no other use), or None."""
        ins = defs[w]
        single = uses[w] == 1
        if ins.op == "neg":
            return real(ins.args[0])
        if ins.op == "const":
            if single:
                replace(ins, value=-ins.value)
                return w
            c = _instr("const", fresh[0], value=-ins.value)
            fresh[0] += 1
            defs[c.out] = c
            consts.append(c)
            return c.out
        if not single:
            return None
        if ins.op == "binop" and ins.symbol == "-":
            replace(ins, args=ins.args[::-1])
            return w
        if (ins.op == "binop" and ins.symbol in ("*", "/")) or ins.op == "twice":
            for k, a in enumerate(ins.args):
                na = negated(a)
                if na is not None:
                    args = list(ins.args)
                    args[k] = na
                    moved(a, na)
                    replace(ins, args=tuple(args))
                    return w
            return None
        if ins.op == "binop" and ins.symbol == "+":
            x, y = ins.args
            nx = negated(x)
            if nx is not None:  # -(x + y) = (-x) - y
                moved(x, nx)
                replace(ins, symbol="-", args=(nx, y))
                return w
            ny = negated(y)
            if ny is not None:  # -(x + y) = (-y) - x
                moved(y, ny)
                replace(ins, symbol="-", args=(ny, x))
                return w
        return None

    def moved(old, new, count=1):
        """COUNT uses of slot OLD now read slot NEW."""
        if old != new:
            uses[old] -= count
            uses[new] += count

    order = [ins.out for ins in body]
    for w in order:
        ins = defs[w]
        args = tuple(real(a) for a in ins.args)
        if args != ins.args:
            ins = replace(ins, args=args)
        if ins.op == "binop" and ins.symbol in ("+", "-"):
            x, y = ins.args
            if defs[y].op == "neg" and x != y:  # x + (-z) = x - z, x - (-z) = x + z
                z = real(defs[y].args[0])
                moved(y, z)
                replace(ins, symbol="+" if ins.symbol == "-" else "-", args=(x, z))
                continue
            if ins.symbol == "+" and defs[x].op == "neg" and x != y:  # (-z) + y = y - z
                z = real(defs[x].args[0])
                moved(x, z)
                replace(ins, symbol="-", args=(y, z))
                continue
        if ins.op == "neg":
            a = ins.args[0]
            target = negated(a)
            if target is not None:
                alias[w] = target
                uses[a] -= 1  # the negation's own read
                uses[target] += uses[w]
    results = tuple(tuple(None if r is None else real(r) for r in res) for res in results)
    new_body = consts + [defs[w] for w in order if w not in alias]
    return _drop_dead(new_body, results), results
