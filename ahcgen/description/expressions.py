"""User expressions (Omega, q2d(t), lambda_d(t)) -> sympy, without ever evaluating user text.

The text is parsed with :mod:`ast` and the tree is walked against a whitelist; sympy
objects are constructed node by node.  Nothing reaches ``eval``/``exec``/``sympify``, so
``__import__('os')``, attribute access and friends are refused as syntax, before any
computation happens.  Size limits (text length, node count, nesting depth, function
nesting, literal exponents) keep the construction and the later differentiation bounded;
names must be ASCII identifiers.

Constant expressions (number fields such as ``alpha: pi/2``) are evaluated by
:func:`evaluate_constant` in IEEE doubles, operation by operation, so overflow, domain
errors and complex results are refused at once instead of being computed symbolically
(``exp(exp(exp(exp(exp(1)))))`` would take sympy forever).
"""
from __future__ import annotations

import ast
import math
from collections.abc import Mapping

import sympy

from ahcgen.errors import ExpressionError
from ahcgen.functions import BY_NAME, FUNCTIONS as _FUNCTION_TABLE

MAX_TEXT_LENGTH = 2000
MAX_NODES = 500
#: nesting depth of the syntax tree (each operator, call or unary sign is one level)
MAX_DEPTH = 60
#: function calls and powers nested inside each other (sin(cos(exp(t))) is 3); the
#: trajectories are differentiated twice, and nested functions grow fastest
MAX_CALL_DEPTH = 12
MAX_LITERAL_EXPONENT = 64
#: nested powers multiply their exponents as sympy builds them ((c*t)**64)**64 is
#: c**4096 * t**4096): the product of the |literal exponents| on any path of the tree
MAX_POWER_PRODUCT = 64
MAX_RESULT_BITS = 4096
#: magnitude bound of any number literal and any evaluated constant
MAX_MAGNITUDE = 1e15

#: allowed functions: name -> (sympy constructor, arity), from the one table
FUNCTIONS: dict[str, tuple[object, int]] = {f.name: (f.sympy, f.arity) for f in _FUNCTION_TABLE}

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
    _check_constant_subtrees(tree.body, symbols, forbidden or {})
    try:
        expr = builder.build(tree.body)
        _check_constants(expr)
    except RecursionError:  # bounded by MAX_DEPTH; kept as a last line of defence
        raise ExpressionError(f"expression nested too deeply (at most {MAX_DEPTH} levels)") from None
    except (ArithmeticError, ValueError, TypeError) as exc:  # sympy's own evaluation: 1.0/0.0
        raise ExpressionError(f"cannot evaluate: {_math_reason(exc)}") from None
    return expr


def _check_constant_subtrees(root: ast.AST, symbols: Mapping[str, sympy.Symbol],
                             forbidden: Mapping[str, str]) -> None:
    """Every largest subtree without a symbol is evaluated in doubles first
    (:class:`_FloatEvaluator`: every step finite, real and bounded), so sympy never folds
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
                _FloatEvaluator().build(node)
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


def _parse_tree(text: str) -> ast.Expression:
    """Parse and bound the tree before anything is built from it."""
    if len(text) > MAX_TEXT_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_TEXT_LENGTH} characters")
    if not text.strip():
        raise ExpressionError("empty expression")
    if not text.isascii():  # Python would fold fullwidth and other compatibility letters
        bad = next(ch for ch in text if not ch.isascii())
        raise ExpressionError(f"non-ASCII character {bad!r} (expressions are ASCII)")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(f"invalid syntax in {text!r}: {exc.msg}") from None
    except (ValueError, MemoryError, RecursionError):
        raise ExpressionError(f"cannot parse {text!r}") from None
    count = sum(1 for _ in ast.walk(tree))
    if count > MAX_NODES:
        raise ExpressionError(f"expression too large ({count} nodes, at most {MAX_NODES})")
    depth, calls = _depths(tree.body)
    if depth > MAX_DEPTH:
        raise ExpressionError(f"expression nested too deeply ({depth} levels, at most {MAX_DEPTH})")
    if calls > MAX_CALL_DEPTH:
        raise ExpressionError(f"functions and powers nested too deeply ({calls} levels, "
                              f"at most {MAX_CALL_DEPTH})")
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and not node.id.isascii():
            raise ExpressionError(f"name {node.id!r} is not ASCII")
    product = _power_product(tree.body)
    if product > MAX_POWER_PRODUCT:
        raise ExpressionError(f"nested powers multiply their exponents to {product:.6g} "
                              f"(their product is at most {MAX_POWER_PRODUCT}: (x**a)**b is x**(a*b))")
    return tree


def _power_product(root: ast.AST) -> float:
    """The largest product of |literal exponent| over the powers on one root-to-leaf path
    (a symbolic, computed or too large exponent counts 1: it is refused or bounded
    elsewhere)."""
    largest = 1.0
    stack = [(root, 1.0)]
    while stack:
        node, product = stack.pop()
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            literal = _literal_value(node.right)
            if literal is not None and abs(literal) <= MAX_LITERAL_EXPONENT:  # else: refused as a literal
                product *= max(abs(float(literal)), 1.0)
        largest = max(largest, product)
        if largest > MAX_POWER_PRODUCT:
            return largest
        stack.extend((child, product) for child in ast.iter_child_nodes(node)
                     if not isinstance(child, (ast.expr_context, ast.operator, ast.unaryop)))
    return largest


#: operator families whose left-nested chains (a + b - c + ...) count as one level
_CHAINS = ((ast.Add, ast.Sub), (ast.Mult, ast.Div))


def _same_chain(parent: ast.AST, child: ast.AST) -> bool:
    return (isinstance(parent, ast.BinOp) and isinstance(child, ast.BinOp) and child is parent.left
            and any(isinstance(parent.op, f) and isinstance(child.op, f) for f in _CHAINS))


def _depths(root: ast.AST) -> tuple[int, int]:
    """(tree depth, nesting depth of calls and powers), without recursion.  A long sum or
    product is one level: Python parses a + b + c as (a + b) + c."""
    deepest = calls_deepest = 0
    stack = [(root, 1, 0)]
    while stack:
        node, depth, calls = stack.pop()
        if isinstance(node, ast.Call) or (isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow)):
            calls += 1
        deepest, calls_deepest = max(deepest, depth), max(calls_deepest, calls)
        stack.extend((child, depth + (0 if _same_chain(node, child) else 1), calls)
                     for child in ast.iter_child_nodes(node)
                     if not isinstance(child, (ast.expr_context, ast.operator, ast.unaryop)))
    return deepest, calls_deepest


def _number(value) -> sympy.Expr:
    """A finite int/float literal as sympy.Integer / sympy.Float."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ExpressionError(f"unsupported constant {value!r}")
    if not _finite_bounded(value):
        raise ExpressionError(f"number {_short(value)} out of range (|x| <= {MAX_MAGNITUDE:g})")
    if isinstance(value, int):
        return sympy.Integer(value)
    return sympy.Float(value)


def _finite_bounded(value) -> bool:
    """Is ``value`` (an int of any size or a float) finite with |value| <= MAX_MAGNITUDE?"""
    if isinstance(value, int):
        return abs(value) <= MAX_MAGNITUDE
    return math.isfinite(value) and abs(value) <= MAX_MAGNITUDE


def _short(value) -> str:
    """A number for a message: huge ints are not printed digit by digit."""
    if isinstance(value, int) and abs(value).bit_length() > 64:
        return f"with about {int(abs(value).bit_length() * 0.30103) + 1} digits"
    return repr(value)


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


def evaluate_constant(text) -> float:
    """The value of a constant expression (``pi/2``, ``1e-3``, ``2*sqrt(2)``) in IEEE
    doubles: every intermediate must be finite and real, with magnitude at most
    MAX_MAGNITUDE.  Same whitelist and limits as :func:`parse_expression`."""
    if isinstance(text, bool):
        raise ExpressionError("expected a number, got a boolean")
    if isinstance(text, (int, float)):
        return _checked(float(_number(text)))
    if not isinstance(text, str):
        raise ExpressionError(f"expected a number, got {type(text).__name__}")
    return _FloatEvaluator().build(_parse_tree(text).body)


def _checked(x) -> float:
    if isinstance(x, complex):
        raise ExpressionError("not a real number")
    if not math.isfinite(x):
        raise ExpressionError("not a finite number")
    if abs(x) > MAX_MAGNITUDE:
        raise ExpressionError(f"value {x:.6g} out of range (|x| <= {MAX_MAGNITUDE:g})")
    return float(x)


class _FloatEvaluator:
    """The constant counterpart of :class:`_Builder`: the same grammar, floats instead of
    sympy, every step checked (no symbols: a name other than pi is an error)."""

    _builder = None

    def build(self, node: ast.AST) -> float:
        try:
            return _checked(self._build(node))
        except (OverflowError, ZeroDivisionError, ValueError) as exc:
            raise ExpressionError(f"cannot evaluate: {_math_reason(exc)}") from None

    def _build(self, node: ast.AST) -> float:
        if isinstance(node, ast.Constant):
            if type(node.value) not in (int, float):
                return _Builder({}, {})._constant(node)  # raises the same message
            return _checked(float(_number(node.value)))
        if isinstance(node, ast.Name):
            if node.id in CONSTANTS:
                return float(CONSTANTS[node.id])
            if node.id in FUNCTIONS:
                raise ExpressionError(f"function {node.id} used without a call")
            raise ExpressionError(f"unknown name {node.id!r} (expected a constant; allowed names: pi)")
        if isinstance(node, ast.UnaryOp):
            if isinstance(node.op, ast.USub):
                return -self.build(node.operand)
            if isinstance(node.op, ast.UAdd):
                return self.build(node.operand)
            raise ExpressionError(f"operator {type(node.op).__name__} not allowed")
        if isinstance(node, ast.BinOp):
            if isinstance(node.op, ast.Pow):
                literal = _literal_value(node.right)
                if literal is None:
                    raise ExpressionError(
                        "constant exponent must be a plain number (computed constant exponents refused)")
                if abs(literal) > MAX_LITERAL_EXPONENT:
                    raise ExpressionError(
                        f"exponent {literal} too large (|exponent| <= {MAX_LITERAL_EXPONENT})")
                return self.build(node.left) ** float(literal)
            op = _BINARY.get(type(node.op))
            if op is None:
                raise ExpressionError(f"operator {type(node.op).__name__} not allowed")
            return op(self.build(node.left), self.build(node.right))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name):
                what = _NAMED_REFUSALS.get(type(node.func), "calling a computed value")
                raise ExpressionError(f"{what} not allowed (only plain function names may be called)")
            name = node.func.id
            if name not in FUNCTIONS:
                raise ExpressionError(
                    f"unknown function {name!r} (allowed: {', '.join(sorted(FUNCTIONS))})")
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
                raise ExpressionError(f"cannot evaluate {name}({shown}): {_math_reason(exc)}") from None
        what = _NAMED_REFUSALS.get(type(node), f"unsupported syntax ({type(node).__name__})")
        raise ExpressionError(f"{what} not allowed")


def _math_reason(exc: Exception) -> str:
    if isinstance(exc, OverflowError):
        return "overflow"
    if isinstance(exc, ZeroDivisionError):
        return "division by zero"
    return "outside the function's real domain (the value would be complex or infinite)"


__all__ = ["parse_expression", "evaluate_constant", "MAX_DEPTH", "MAX_CALL_DEPTH", "MAX_MAGNITUDE", "FUNCTIONS", "CONSTANTS", "RESERVED_NAMES",
           "MAX_TEXT_LENGTH", "MAX_NODES", "MAX_LITERAL_EXPONENT"]
