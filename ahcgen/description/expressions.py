"""User expressions (Omega, q2d(t), lambda_d(t)) -> sympy, without ever evaluating user text.

The text is parsed with :mod:`ast` and the tree is walked against a whitelist; sympy
objects are constructed node by node.  Nothing reaches ``eval``/``exec``/``sympify``, so
``__import__('os')``, attribute access and friends are refused as syntax, before any
computation happens.  Size limits (text length, node count, literal exponents) keep the
construction itself bounded.
"""
from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy

from ahcgen.errors import ExpressionError

MAX_TEXT_LENGTH = 2000
MAX_NODES = 500
MAX_LITERAL_EXPONENT = 64
MAX_RESULT_BITS = 4096

#: allowed functions: name -> (sympy constructor, arity)
FUNCTIONS: dict[str, tuple[object, int]] = {
    "sin": (sympy.sin, 1), "cos": (sympy.cos, 1), "tan": (sympy.tan, 1),
    "asin": (sympy.asin, 1), "acos": (sympy.acos, 1), "atan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2),
    "sinh": (sympy.sinh, 1), "cosh": (sympy.cosh, 1), "tanh": (sympy.tanh, 1),
    "exp": (sympy.exp, 1), "log": (sympy.log, 1), "sqrt": (sympy.sqrt, 1),
    "abs": (sympy.Abs, 1),
}

#: constant names every expression may use
CONSTANTS: dict[str, sympy.Expr] = {"pi": sympy.pi}

#: names a joint may not take (they would shadow the time symbol, constants or functions)
RESERVED_NAMES = frozenset({"t", *CONSTANTS, *FUNCTIONS})

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
}

# node kinds that get a specific message (everything else: "unsupported syntax")
_NAMED_REFUSALS = {
    ast.Attribute: "attribute access", ast.Subscript: "subscripts", ast.Lambda: "lambda",
    ast.ListComp: "comprehensions", ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions", ast.GeneratorExp: "comprehensions",
    ast.Compare: "comparisons", ast.BoolOp: "boolean operators", ast.IfExp: "conditionals",
    ast.NamedExpr: "assignment expressions", ast.Starred: "starred arguments",
    ast.JoinedStr: "f-strings", ast.List: "lists", ast.Tuple: "tuples", ast.Dict: "dicts",
    ast.Set: "sets", ast.Await: "await", ast.Yield: "yield", ast.Slice: "slices",
}


def parse_expression(text, symbols: Mapping[str, sympy.Symbol],
                     forbidden: Mapping[str, str] | None = None) -> sympy.Expr:
    """Parse ``text`` (a string, or an int/float YAML scalar) into a sympy expression in
    ``symbols``.  ``forbidden`` maps names that exist but may not appear here to the
    reason (e.g. ``{"q1": "q1 is a dependent joint"}``), for a helpful message.
    Raises :class:`ExpressionError` with a short message on anything outside the whitelist.
    """
    if isinstance(text, bool):
        raise ExpressionError("expected an expression, got a boolean")
    if isinstance(text, (int, float)):
        return _number(text)
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    tree = _parse_tree(text)
    builder = _Builder(symbols, forbidden or {})
    return builder.build(tree.body)


def _parse_tree(text: str) -> ast.Expression:
    """Parse and bound the tree before anything is built from it."""
    if len(text) > MAX_TEXT_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_TEXT_LENGTH} characters")
    if not text.strip():
        raise ExpressionError("empty expression")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"invalid syntax in {text!r}: {exc.msg}") from None
    except (ValueError, MemoryError, RecursionError):
        raise ExpressionError(f"cannot parse {text!r}") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > MAX_NODES:
        raise ExpressionError(f"expression too large ({count} nodes, at most {MAX_NODES})")
    return tree


def _number(value) -> sympy.Expr:
    """A finite int/float literal as sympy.Integer / sympy.Float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExpressionError(f"unsupported constant {value!r}")
    if isinstance(value, int):
        return sympy.Integer(value)
    if not math.isfinite(value):
        raise ExpressionError(f"non-finite number {value!r}")
    return sympy.Float(value)


def _literal_value(node: ast.AST) -> float | None:
    """The value of a numeric literal, optionally signed (``3``, ``-2.5``), else None."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return sign * node.value
    return None


def _check_numeric_power(base: sympy.Expr, exponent: sympy.Expr) -> None:
    """Refuse exponents beyond the literal bound, and exact rational powers whose result
    would have more than MAX_RESULT_BITS bits (((9**64)**64)**64 grows without bound)."""
    value = abs(complex(exponent.evalf(20)))
    if value > MAX_LITERAL_EXPONENT:
        raise ExpressionError(f"exponent {exponent} too large (|exponent| <= {MAX_LITERAL_EXPONENT})")
    if isinstance(base, sympy.Rational):
        bits = max(abs(base.p).bit_length(), abs(base.q).bit_length())
        if bits * value > MAX_RESULT_BITS:
            raise ExpressionError("constant power too large")


class _Builder:
    """Walks a whitelisted ast and constructs the sympy expression."""

    def __init__(self, symbols: Mapping[str, sympy.Symbol], forbidden: Mapping[str, str]):
        self.symbols = symbols
        self.forbidden = forbidden

    def build(self, node: ast.AST) -> sympy.Expr:
        if isinstance(node, ast.Constant):
            return self._constant(node)
        if isinstance(node, ast.Name):
            return self._name(node.id)
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.UnaryOp):
            return self._unary(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        what = _NAMED_REFUSALS.get(type(node), f"unsupported syntax ({type(node).__name__})")
        raise ExpressionError(f"{what} not allowed")

    def _constant(self, node: ast.Constant) -> sympy.Expr:
        if isinstance(node.value, str):
            raise ExpressionError("string literals not allowed")
        if isinstance(node.value, bytes):
            raise ExpressionError("bytes literals not allowed")
        if type(node.value) not in (int, float):
            raise ExpressionError(f"constant {node.value!r} not allowed")
        return _number(node.value)

    def _name(self, name: str) -> sympy.Expr:
        if name in self.forbidden:
            raise ExpressionError(self.forbidden[name])
        if name in self.symbols:
            return self.symbols[name]
        if name in CONSTANTS:
            return CONSTANTS[name]
        if name in FUNCTIONS:
            raise ExpressionError(f"function {name} used without a call")
        allowed = ", ".join(sorted(self.symbols)) or "none"
        raise ExpressionError(f"unknown name {name!r} (allowed symbols: {allowed}, pi)")

    def _binop(self, node: ast.BinOp) -> sympy.Expr:
        if isinstance(node.op, ast.Pow):
            return self._power(node)
        op = _BINARY.get(type(node.op))
        if op is None:
            raise ExpressionError(f"operator {type(node.op).__name__} not allowed")
        return op(self.build(node.left), self.build(node.right))

    def _power(self, node: ast.BinOp) -> sympy.Expr:
        """Bounded powers: a literal exponent with |e| <= 64, or a symbolic exponent.
        A constant computed exponent (9**9**9) could be astronomically large."""
        literal = _literal_value(node.right)
        if literal is None and not self._has_symbol(node.right):
            raise ExpressionError(
                "constant exponent must be a plain number (computed constant exponents refused)")
        base = self.build(node.left)
        exponent = _number(literal) if literal is not None else self.build(node.right)
        if exponent.is_number:  # literal, or a "symbolic" one that cancelled (q2 - q2 + 9)
            _check_numeric_power(base, exponent)
        return base ** exponent

    def _has_symbol(self, node: ast.AST) -> bool:
        """Does the subtree mention a symbol (checked syntactically, before building)?"""
        return any(isinstance(n, ast.Name) and n.id in self.symbols for n in ast.walk(node))

    def _unary(self, node: ast.UnaryOp) -> sympy.Expr:
        if isinstance(node.op, ast.USub):
            return -self.build(node.operand)
        if isinstance(node.op, ast.UAdd):
            return self.build(node.operand)
        raise ExpressionError(f"operator {type(node.op).__name__} not allowed")

    def _call(self, node: ast.Call) -> sympy.Expr:
        if not isinstance(node.func, ast.Name):
            what = _NAMED_REFUSALS.get(type(node.func), "calling a computed value")
            raise ExpressionError(f"{what} not allowed (only plain function names may be called)")
        name = node.func.id
        if name not in FUNCTIONS:
            raise ExpressionError(
                f"unknown function {name!r} (allowed: {', '.join(sorted(FUNCTIONS))})")
        if node.keywords:
            raise ExpressionError(f"keyword arguments not allowed in {name}()")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(f"starred arguments not allowed in {name}()")
        func, arity = FUNCTIONS[name]
        if len(node.args) != arity:
            raise ExpressionError(f"{name}() takes {arity} argument(s), got {len(node.args)}")
        return func(*(self.build(a) for a in node.args))


__all__ = ["parse_expression", "FUNCTIONS", "CONSTANTS", "RESERVED_NAMES",
           "MAX_TEXT_LENGTH", "MAX_NODES", "MAX_LITERAL_EXPONENT"]
