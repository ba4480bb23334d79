"""The grammar of user expressions, shared by the sympy builder (description/expressions.py)
and the evaluator of constants in doubles (description/constant_eval.py): the size limits,
the whitelisted functions, constants and operators, the parse with its bounds (text length,
node count, nesting depth, function nesting, literal exponents), and number literals."""
from __future__ import annotations

import ast
import math

import sympy

from ahcgen.errors import ExpressionError
from ahcgen.functions import FUNCTIONS as FUNCTION_TABLE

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
FUNCTIONS: dict[str, tuple[object, int]] = {f.name: (f.sympy, f.arity) for f in FUNCTION_TABLE}

#: constant names every expression may use
CONSTANTS: dict[str, sympy.Expr] = {"pi": sympy.pi}

#: names a joint may not take (they would shadow the time symbol, constants or functions)
RESERVED_NAMES = frozenset({"t", *CONSTANTS, *FUNCTIONS})

BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
}

# node kinds that get a specific message (everything else: "unsupported syntax")
NAMED_REFUSALS = {
    ast.Attribute: "attribute access", ast.Subscript: "subscripts", ast.Lambda: "lambda",
    ast.ListComp: "comprehensions", ast.SetComp: "comprehensions",
    ast.DictComp: "comprehensions", ast.GeneratorExp: "comprehensions",
    ast.Compare: "comparisons", ast.BoolOp: "boolean operators", ast.IfExp: "conditionals",
    ast.NamedExpr: "assignment expressions", ast.Starred: "starred arguments",
    ast.JoinedStr: "f-strings", ast.List: "lists", ast.Tuple: "tuples", ast.Dict: "dicts",
    ast.Set: "sets", ast.Await: "await", ast.Yield: "yield", ast.Slice: "slices",
}


def parse_tree(text: str) -> ast.Expression:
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
            literal = literal_value(node.right)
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


def number(value) -> sympy.Expr:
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


def literal_value(node: ast.AST) -> float | None:
    """The value of a numeric literal, optionally signed (``3``, ``-2.5``), else None."""
    sign = 1
    while isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        sign = -sign if isinstance(node.op, ast.USub) else sign
        node = node.operand
    if isinstance(node, ast.Constant) and type(node.value) in (int, float):
        return sign * node.value
    return None


#: the node kinds of the grammar -> the walker's method for each
_METHODS = {ast.Constant: "_constant", ast.Name: "_name", ast.BinOp: "_binop", ast.UnaryOp: "_unary",
            ast.Call: "_call"}


def dispatch(walker, node: ast.AST):
    """``walker``'s method for the kind of ``node`` (the sympy builder and the evaluator of
    constants walk the same grammar); any other node is refused, named when it has a name."""
    method = _METHODS.get(type(node))
    if method is None:
        what = NAMED_REFUSALS.get(type(node), f"unsupported syntax ({type(node).__name__})")
        raise ExpressionError(f"{what} not allowed")
    return getattr(walker, method)(node)


def called_function(node: ast.Call) -> str:
    """The name of the whitelisted function a call calls (a computed callee or an unknown
    name is refused)."""
    if not isinstance(node.func, ast.Name):
        what = NAMED_REFUSALS.get(type(node.func), "calling a computed value")
        raise ExpressionError(f"{what} not allowed (only plain function names may be called)")
    name = node.func.id
    if name not in FUNCTIONS:
        raise ExpressionError(f"unknown function {name!r} (allowed: {', '.join(sorted(FUNCTIONS))})")
    return name


def refuse_literal(node: ast.Constant) -> None:
    """Refuse a literal other than an int or a float (strings, bytes, None, ...)."""
    if isinstance(node.value, str):
        raise ExpressionError("string literals not allowed")
    if isinstance(node.value, bytes):
        raise ExpressionError("bytes literals not allowed")
    if type(node.value) not in (int, float):
        raise ExpressionError(f"constant {node.value!r} not allowed")


__all__ = ["MAX_TEXT_LENGTH", "MAX_NODES", "MAX_DEPTH", "MAX_CALL_DEPTH", "MAX_LITERAL_EXPONENT",
           "MAX_POWER_PRODUCT", "MAX_RESULT_BITS", "MAX_MAGNITUDE", "FUNCTIONS", "CONSTANTS", "RESERVED_NAMES",
           "BINARY", "NAMED_REFUSALS", "parse_tree", "number", "literal_value", "refuse_literal", "dispatch", "called_function"]
