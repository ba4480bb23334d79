"""The one table of mathematical functions: what users may call in robot.yaml
expressions, how each becomes sympy and casadi, and how the generated Python and C
print the casadi operations.

Everything else reads this module: the expression parser (the whitelist), ``to_casadi``
(sympy -> casadi, also for the functions sympy itself introduces when it simplifies or
differentiates: ``tan(q + pi/2)`` becomes ``-cot(q)``, ``sqrt((t-5)**2)`` becomes
``Abs(t - 5)``, the derivative of ``Abs`` is ``sign``), the kernel's opcode table and
the printers.  A function that is on the whitelist but cannot be built is a bug; the
test ``tests/test_functions.py`` builds, prints and evaluates every row.

``abs`` and ``sign`` are built from comparisons (``(0 < x) - (x < 0)``), whose
derivative is zero, so casadi never needs a ``sign`` operation that plain C lacks.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import sympy


def _sign(x):
    """sign(x) in {-1, 0, 1} from two comparisons (printed ``w < w`` in Python and C)."""
    return ca.lt(0, x) - ca.lt(x, 0)


@dataclass(frozen=True)
class Function:
    """One row: ``name`` as written in robot.yaml, its sympy constructor, its casadi
    translation, its arity, the casadi opcode it emits (None: a composite of other
    operations), and the names the generated Python (``math`` module or builtin) and C
    (``<math.h>``) call it by."""

    name: str
    sympy: object
    casadi: Callable
    arity: int
    opcode: int | None
    python: str | None
    c: str | None
    #: a float reference implementation (the tests compare generated code against it)
    reference: Callable


#: the functions a robot.yaml expression may call, in documentation order
FUNCTIONS: tuple[Function, ...] = (
    Function("sin", sympy.sin, ca.sin, 1, ca.OP_SIN, "sin", "sin", math.sin),
    Function("cos", sympy.cos, ca.cos, 1, ca.OP_COS, "cos", "cos", math.cos),
    Function("tan", sympy.tan, ca.tan, 1, ca.OP_TAN, "tan", "tan", math.tan),
    Function("asin", sympy.asin, ca.asin, 1, ca.OP_ASIN, "asin", "asin", math.asin),
    Function("acos", sympy.acos, ca.acos, 1, ca.OP_ACOS, "acos", "acos", math.acos),
    Function("atan", sympy.atan, ca.atan, 1, ca.OP_ATAN, "atan", "atan", math.atan),
    Function("atan2", sympy.atan2, ca.atan2, 2, ca.OP_ATAN2, "atan2", "atan2", math.atan2),
    Function("sinh", sympy.sinh, ca.sinh, 1, ca.OP_SINH, "sinh", "sinh", math.sinh),
    Function("cosh", sympy.cosh, ca.cosh, 1, ca.OP_COSH, "cosh", "cosh", math.cosh),
    Function("tanh", sympy.tanh, ca.tanh, 1, ca.OP_TANH, "tanh", "tanh", math.tanh),
    Function("exp", sympy.exp, ca.exp, 1, ca.OP_EXP, "exp", "exp", math.exp),
    Function("log", sympy.log, ca.log, 1, ca.OP_LOG, "log", "log", math.log),
    Function("sqrt", sympy.sqrt, ca.sqrt, 1, ca.OP_SQRT, "sqrt", "sqrt", math.sqrt),
    Function("abs", sympy.Abs, lambda x: x * _sign(x), 1, None, None, None, abs),
)

#: functions sympy introduces by itself (auto-simplification, differentiation); never
#: callable by name from robot.yaml, but translated so every whitelisted input builds
DERIVED: tuple[Function, ...] = (
    Function("sign", sympy.sign, _sign, 1, None, None, None,
             lambda x: float((x > 0) - (x < 0))),
    Function("cot", sympy.cot, lambda x: ca.cos(x) / ca.sin(x), 1, None, None, None,
             lambda x: math.cos(x) / math.sin(x)),
    Function("sec", sympy.sec, lambda x: 1 / ca.cos(x), 1, None, None, None,
             lambda x: 1 / math.cos(x)),
    Function("csc", sympy.csc, lambda x: 1 / ca.sin(x), 1, None, None, None,
             lambda x: 1 / math.sin(x)),
    Function("coth", sympy.coth, lambda x: ca.cosh(x) / ca.sinh(x), 1, None, None, None,
             lambda x: math.cosh(x) / math.sinh(x)),
    Function("sech", sympy.sech, lambda x: 1 / ca.cosh(x), 1, None, None, None,
             lambda x: 1 / math.cosh(x)),
    Function("csch", sympy.csch, lambda x: 1 / ca.sinh(x), 1, None, None, None,
             lambda x: 1 / math.sinh(x)),
    Function("acot", sympy.acot, lambda x: ca.atan(1 / x), 1, None, None, None,
             lambda x: math.atan(1 / x)),
    Function("asinh", sympy.asinh, lambda x: ca.log(x + ca.sqrt(x * x + 1)), 1, None, None, None,
             math.asinh),
    Function("acosh", sympy.acosh, lambda x: ca.log(x + ca.sqrt(x * x - 1)), 1, None, None, None,
             math.acosh),
    Function("atanh", sympy.atanh, lambda x: 0.5 * ca.log((1 + x) / (1 - x)), 1, None, None, None,
             math.atanh),
    # step and impulse (derivatives of sign): H(0) = 1/2 as sympy; the impulse is zero
    # almost everywhere, which is what a sampled controller sees
    Function("Heaviside", sympy.Heaviside, lambda x: 0.5 * (1 + _sign(x)), 1, None, None, None,
             lambda x: 0.5 * (1 + float((x > 0) - (x < 0)))),
    Function("DiracDelta", sympy.DiracDelta, lambda x: ca.SX(0), 1, None, None, None,
             lambda x: 0.0),
)

#: user-callable name -> row
BY_NAME: dict[str, Function] = {f.name: f for f in FUNCTIONS}
#: sympy function class -> row (user functions and derived ones)
BY_SYMPY: dict[object, Function] = {f.sympy: f for f in (*FUNCTIONS, *DERIVED)}

#: casadi opcodes printed as a call: opcode -> (C name, Python name, arity).  ``fabs``
#: is kept for kernels built directly in casadi; ``pow`` is printed ``**`` in Python.
CALLS: dict[int, tuple[str, str, int]] = {
    **{f.opcode: (f.c, f.python, f.arity) for f in FUNCTIONS if f.opcode is not None},
    ca.OP_FABS: ("fabs", "abs", 1),
    ca.OP_POW: ("pow", "pow", 2),
    ca.OP_CONSTPOW: ("pow", "pow", 2),
    # the integral force law's clamp (ahcgen/controllers/force_law.py)
    ca.OP_FMIN: ("fmin", "min", 2),
    ca.OP_FMAX: ("fmax", "max", 2),
}

#: casadi comparison opcodes (abs and sign use them), printed infix in both languages
COMPARISONS: dict[int, str] = {ca.OP_LT: "<", ca.OP_LE: "<="}

#: names the generated Python imports from ``math``
MATH_NAMES: tuple[str, ...] = tuple(dict.fromkeys(
    py for c, py, _ in CALLS.values() if py not in ("abs", "pow", "min", "max")))


class TranslationError(TypeError):
    """A sympy node with no casadi translation (the whitelist and this table disagree)."""


def to_casadi(expr: sympy.Expr, symbols: dict[sympy.Symbol, ca.SX],
              _memo: dict | None = None) -> ca.SX:
    """Translate a (validated) sympy expression tree to casadi SX node by node.

    No strings are evaluated.  Shared subtrees are translated once (derivatives of
    nested functions share most of their nodes).  Complex or infinite constants
    (``I``, ``zoo``, ``nan``) and unknown node types raise :class:`TranslationError`."""
    memo = {} if _memo is None else _memo
    hit = memo.get(expr)
    if hit is not None:
        return hit
    out = _translate(expr, symbols, memo)
    memo[expr] = out
    return out


def _translate(expr, symbols, memo) -> ca.SX:
    if expr.is_Symbol:
        if expr not in symbols:
            raise TranslationError(f"unexpected symbol {expr}")
        return symbols[expr]
    if expr.is_Atom and (expr is sympy.nan or expr.is_finite is False):
        raise TranslationError(f"the constant {expr} is not finite")
    if expr.is_Number:
        if not expr.is_real:
            raise TranslationError(f"the constant {expr} is not real")
        return ca.SX(float(expr))
    if expr is sympy.pi or expr is sympy.E:
        return ca.SX(float(expr))
    if expr is sympy.I or isinstance(expr, sympy.core.numbers.ImaginaryUnit):
        raise TranslationError("imaginary unit (a complex value)")
    args = [to_casadi(a, symbols, memo) for a in expr.args]
    if expr.is_Add:
        return _fold(args, lambda x, y: x + y)
    if expr.is_Mul:
        return _fold(args, lambda x, y: x * y)
    if expr.is_Pow:
        base, exponent = args
        e = expr.args[1]
        if e == sympy.Rational(1, 2):
            return ca.sqrt(base)
        if e == -1:
            return 1 / base
        if e.is_Integer and e > 0:
            return ca.constpow(base, int(e))
        return ca.power(base, exponent)
    row = BY_SYMPY.get(expr.func)
    if row is not None and len(args) == row.arity:
        return row.casadi(*args)
    if expr.func is sympy.Heaviside and len(args) == 2:  # Heaviside(x, H0): H0 at x = 0
        x, h0 = args
        return ca.lt(0, x) + h0 * (1 - ca.lt(0, x) - ca.lt(x, 0))
    if expr.func is sympy.DiracDelta and len(args) == 2:  # its k-th derivative: also zero a.e.
        return ca.SX(0)
    raise TranslationError(f"cannot translate {expr.func.__name__} to casadi")


def _fold(args, op):
    acc = args[0]
    for a in args[1:]:
        acc = op(acc, a)
    return acc


__all__ = ["Function", "FUNCTIONS", "DERIVED", "BY_NAME", "BY_SYMPY", "CALLS", "COMPARISONS",
           "MATH_NAMES", "TranslationError", "to_casadi"]
