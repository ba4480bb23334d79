"""User expressions (Omega, q2d(t), lambda_d(t)) -> sympy, without ever evaluating user text.

The text is parsed with :mod:`ast` and the tree is walked against a whitelist; sympy
objects are constructed node by node.  Nothing reaches ``eval``/``exec``/``sympify``, so
``__import__('os')``, attribute access and friends are refused as syntax, before any
computation happens.  Size limits (text length, node count, nesting depth, function
nesting, literal exponents) keep the construction and the later differentiation bounded;
names must be ASCII identifiers.

The grammar and its limits: description/expression_syntax.py.  Constant expressions (number
fields such as ``alpha: pi/2``) are evaluated by :func:`evaluate_constant`
(description/constant_eval.py) in IEEE doubles, operation by operation.
"""
from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy

from ahcgen.description.constant_eval import FloatEvaluator, evaluate_constant, math_reason
from ahcgen.description.expression_syntax import (BINARY, CONSTANTS, FUNCTIONS, MAX_CALL_DEPTH, MAX_DEPTH,
                                                  MAX_LITERAL_EXPONENT, MAX_MAGNITUDE, MAX_NODES,
                                                  MAX_POWER_PRODUCT, MAX_RESULT_BITS, MAX_TEXT_LENGTH,
                                                  RESERVED_NAMES, called_function, dispatch, literal_value,
                                                  number, parse_tree, refuse_literal)
from ahcgen.errors import ExpressionError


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
        return number(text)
    if not isinstance(text, str):
        raise ExpressionError(f"expected an expression string, got {type(text).__name__}")
    tree = parse_tree(text)
    builder = _Builder(symbols, forbidden or {})
    _check_constant_subtrees(tree.body, symbols, forbidden or {})
    try:
        expr = builder.build(tree.body)
        _check_constants(expr)
    except RecursionError:  # bounded by MAX_DEPTH; kept as a last line of defence
        raise ExpressionError(f"expression nested too deeply (at most {MAX_DEPTH} levels)") from None
    except (ArithmeticError, ValueError, TypeError) as exc:  # sympy's own evaluation: 1.0/0.0
        raise ExpressionError(f"cannot evaluate: {math_reason(exc)}") from None
    return expr


def _check_constant_subtrees(root: ast.AST, symbols: Mapping[str, sympy.Symbol],
                             forbidden: Mapping[str, str]) -> None:
    """Every largest subtree without a symbol is evaluated in doubles first
    (:class:`FloatEvaluator`: every step finite, real and bounded), so sympy never folds
    a constant that overflows or goes complex (``log(asin(pi))`` sent sympy's atan2 into
    a minute of simplification).  Names that are not symbols make a subtree
    non-constant here; the builder refuses them with their own message."""
    stack = [root]
    while stack:
        node = stack.pop()
        names = [n.id for n in ast.walk(node) if isinstance(n, ast.Name)]
        if all(n in CONSTANTS or n in FUNCTIONS for n in names) and not isinstance(node, ast.Name):
            if all(not isinstance(n, ast.Call) or isinstance(n.func, ast.Name) and n.func.id in FUNCTIONS
                   for n in ast.walk(node)):
                FloatEvaluator().build(node)
                continue
        stack.extend(child for child in ast.iter_child_nodes(node) if isinstance(child, ast.expr))


def _check_constants(expr: sympy.Expr) -> None:
    """Every constant part of ``expr`` must be a finite real number of bounded magnitude
    (sympy turns ``q2/0`` into ``zoo*q2`` and ``sqrt(-1)`` into ``I``).  Constants are
    evaluated in doubles through casadi, never with sympy's arbitrary precision."""
    import casadi as ca

    from ahcgen.functions import TranslationError, to_casadi

    stack = [expr]
    while stack:
        e = stack.pop()
        if e.free_symbols:
            stack.extend(e.args)
            continue
        try:
            value = float(ca.evalf(to_casadi(e, {})))
        except TranslationError as exc:
            raise ExpressionError(f"constant {_brief(e)}: {exc}") from None
        if not math.isfinite(value):
            if e.is_Number and e.is_finite:  # sympy's exact value, beyond a double
                raise ExpressionError(f"constant {_brief(e)} out of range (|x| <= {MAX_MAGNITUDE:g})")
            raise ExpressionError(f"constant {_brief(e)} is not a finite real number")
        if abs(value) > MAX_MAGNITUDE:
            raise ExpressionError(f"constant {_brief(e)} = {value:.6g} out of range "
                                  f"(|x| <= {MAX_MAGNITUDE:g})")


def _brief(e) -> str:
    try:
        text = str(e)
    except ValueError:  # an integer beyond Python's int-to-str limit
        return "(a number of more than 4000 digits)"
    return text if len(text) <= 60 else text[:57] + "..."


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
        return dispatch(self, node)

    def _constant(self, node: ast.Constant) -> sympy.Expr:
        refuse_literal(node)
        return number(node.value)

    def _name(self, node: ast.Name) -> sympy.Expr:
        name = node.id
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
        op = BINARY.get(type(node.op))
        if op is None:
            raise ExpressionError(f"operator {type(node.op).__name__} not allowed")
        return op(self.build(node.left), self.build(node.right))

    def _power(self, node: ast.BinOp) -> sympy.Expr:
        """Bounded powers: a literal exponent with |e| <= 64, or a symbolic exponent.
        A constant computed exponent (9**9**9) could be astronomically large."""
        literal = literal_value(node.right)
        if literal is None and not self._has_symbol(node.right):
            raise ExpressionError(
                "constant exponent must be a plain number (computed constant exponents refused)")
        base = self.build(node.left)
        exponent = number(literal) if literal is not None else self.build(node.right)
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
        name = called_function(node)
        if node.keywords:
            raise ExpressionError(f"keyword arguments not allowed in {name}()")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(f"starred arguments not allowed in {name}()")
        func, arity = FUNCTIONS[name]
        if len(node.args) != arity:
            raise ExpressionError(f"{name}() takes {arity} argument(s), got {len(node.args)}")
        return func(*(self.build(a) for a in node.args))


__all__ = ["parse_expression", "evaluate_constant", "MAX_DEPTH", "MAX_CALL_DEPTH", "MAX_MAGNITUDE", "FUNCTIONS", "CONSTANTS", "RESERVED_NAMES",
           "MAX_TEXT_LENGTH", "MAX_NODES", "MAX_LITERAL_EXPONENT", "MAX_POWER_PRODUCT", "MAX_RESULT_BITS"]
