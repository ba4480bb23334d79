"""Constant expressions (robot.yaml's number fields: ``alpha: pi/2``, ``dt: 1e-3``) evaluated
in IEEE doubles, operation by operation: overflow, domain errors and complex results are
refused at once instead of being computed symbolically (``exp(exp(exp(exp(exp(1)))))``
would take sympy forever).  The grammar is description/expression_syntax.py's, as for the
sympy builder (description/expressions.py)."""
from __future__ import annotations

import ast
import math

from ahcgen.description.expression_syntax import (BINARY, CONSTANTS, FUNCTIONS, MAX_LITERAL_EXPONENT, MAX_MAGNITUDE,
                                                  called_function, dispatch, literal_value, number,
                                                  parse_tree, refuse_literal)
from ahcgen.errors import ExpressionError
from ahcgen.functions import BY_NAME


def evaluate_constant(text) -> float:
    """The value of a constant expression (``pi/2``, ``1e-3``, ``2*sqrt(2)``) in IEEE
    doubles: every intermediate must be finite and real, with magnitude at most
    MAX_MAGNITUDE.  Same whitelist and limits as :func:`parse_expression`."""
    if isinstance(text, bool):
        raise ExpressionError("expected a number, got a boolean")
    if isinstance(text, (int, float)):
        return _checked(float(number(text)))
    if not isinstance(text, str):
        raise ExpressionError(f"expected a number, got {type(text).__name__}")
    return FloatEvaluator().build(parse_tree(text).body)


def _checked(x) -> float:
    if isinstance(x, complex):
        raise ExpressionError("not a real number")
    if not math.isfinite(x):
        raise ExpressionError("not a finite number")
    if abs(x) > MAX_MAGNITUDE:
        raise ExpressionError(f"value {x:.6g} out of range (|x| <= {MAX_MAGNITUDE:g})")
    return float(x)


class FloatEvaluator:
    """The constant counterpart of the sympy builder: the same grammar, floats instead of
    sympy, every step checked (no symbols: a name other than pi is an error)."""

    def build(self, node: ast.AST) -> float:
        try:
            return _checked(dispatch(self, node))
        except (OverflowError, ZeroDivisionError, ValueError) as exc:
            raise ExpressionError(f"cannot evaluate: {math_reason(exc)}") from None

    def _constant(self, node: ast.Constant) -> float:
        refuse_literal(node)
        return _checked(float(number(node.value)))

    def _name(self, node: ast.Name) -> float:
        name = node.id
        if name in CONSTANTS:
            return float(CONSTANTS[name])
        if name in FUNCTIONS:
            raise ExpressionError(f"function {name} used without a call")
        raise ExpressionError(f"unknown name {name!r} (expected a constant; allowed names: pi)")

    def _unary(self, node: ast.UnaryOp) -> float:
        if isinstance(node.op, ast.USub):
            return -self.build(node.operand)
        if isinstance(node.op, ast.UAdd):
            return self.build(node.operand)
        raise ExpressionError(f"operator {type(node.op).__name__} not allowed")

    def _binop(self, node: ast.BinOp) -> float:
        if isinstance(node.op, ast.Pow):
            literal = literal_value(node.right)
            if literal is None:
                raise ExpressionError(
                    "constant exponent must be a plain number (computed constant exponents refused)")
            if abs(literal) > MAX_LITERAL_EXPONENT:
                raise ExpressionError(
                    f"exponent {literal} too large (|exponent| <= {MAX_LITERAL_EXPONENT})")
            return self.build(node.left) ** float(literal)
        op = BINARY.get(type(node.op))
        if op is None:
            raise ExpressionError(f"operator {type(node.op).__name__} not allowed")
        return op(self.build(node.left), self.build(node.right))

    def _call(self, node: ast.Call) -> float:
        name = called_function(node)
        if node.keywords or any(isinstance(a, ast.Starred) for a in node.args):
            raise ExpressionError(f"only plain positional arguments allowed in {name}()")
        row = BY_NAME[name]
        if len(node.args) != row.arity:
            raise ExpressionError(f"{name}() takes {row.arity} argument(s), got {len(node.args)}")
        args = [self.build(a) for a in node.args]
        try:
            return row.reference(*args)
        except (OverflowError, ValueError, ZeroDivisionError) as exc:
            shown = ", ".join(f"{x:.6g}" for x in args)
            raise ExpressionError(f"cannot evaluate {name}({shown}): {math_reason(exc)}") from None


def math_reason(exc: Exception) -> str:
    if isinstance(exc, OverflowError):
        return "overflow"
    if isinstance(exc, ZeroDivisionError):
        return "division by zero"
    return "outside the function's real domain (the value would be complex or infinite)"


__all__ = ["evaluate_constant", "FloatEvaluator", "math_reason"]
