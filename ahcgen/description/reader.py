"""The primitive readers every section of robot.yaml is read through: a mapping with
exactly the allowed keys, a list, a string, a bounded number, a vector, an expression.
Each problem is an :class:`ahcgen.errors.InputError` ``(file, key, problem)`` with ``key`` a
dotted path into the document (``kinematics.dh.joints[2].type``, ``gains.Kv``).

Numbers may be written as YAML numbers or as constant expressions (``alpha: pi/2``,
``dt: 1e-3`` which YAML 1.1 reads as a string); they go through the same whitelist
parser as Omega and the trajectories, never through eval.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import sympy

from ahcgen.description.expressions import evaluate_constant, parse_expression
from ahcgen.errors import ExpressionError, InputError


def join(key: str, sub: str | int) -> str:
    """Dotted key paths: ``a`` + ``b`` -> ``a.b``, ``a`` + 2 -> ``a[2]``."""
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    return f"{key}.{sub}" if key else sub


def kind_of(value) -> str:
    """A user-facing name of a YAML value's type."""
    if value is None:
        return "nothing (null)"
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


@dataclass(frozen=True)
class Reader:
    """The file being read (named in every message) and the primitive readers."""

    path: Path
    file: str

    @classmethod
    def of(cls, path) -> "Reader":
        return cls(Path(path), str(path))

    def fail(self, key: str, problem: str):
        raise InputError(self.file, key, problem)

    def mapping(self, value, key: str, required: Sequence[str] = (),
                optional: Sequence[str] = ()) -> dict:
        """A mapping with string keys, exactly the allowed ones."""
        if not isinstance(value, dict):
            self.fail(key or "<document>", f"expected a mapping, got {kind_of(value)}")
        allowed = tuple(dict.fromkeys((*required, *optional)))
        for k in value:
            if not isinstance(k, str):
                self.fail(key or "<document>", f"keys must be strings, got {k!r}")
            if k not in allowed:
                self.fail(join(key, k), f"unknown key (allowed: {', '.join(allowed)})")
        for k in required:
            if k not in value:
                self.fail(join(key, k), "missing required key")
        return value

    def sequence(self, value, key: str, nonempty: bool = True) -> list:
        if not isinstance(value, list):
            self.fail(key, f"expected a list, got {kind_of(value)}")
        if nonempty and not value:
            self.fail(key, "must not be empty")
        return value

    def string(self, value, key: str) -> str:
        if not isinstance(value, str):
            self.fail(key, f"expected a string, got {kind_of(value)}")
        return value

    def number(self, value, key: str, positive: bool = False, limit: float | None = None,
               minimum: float | None = None, unit: str = "") -> float:
        """A finite real number: a YAML number or a constant expression ("pi/2"),
        evaluated in doubles (see :func:`evaluate_constant`); ``limit`` bounds |x|."""
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            self.fail(key, f"expected a number, got {kind_of(value)}")
        try:
            x = evaluate_constant(value)
        except ExpressionError as exc:
            self.fail(key, str(exc))
        if positive and not x > 0:
            self.fail(key, f"must be > 0, got {x:g}")
        if limit is not None and abs(x) > limit:
            self.fail(key, f"{x:g} is out of range (|x| <= {limit:g}{unit})")
        if minimum is not None and x < minimum:
            self.fail(key, f"{x:g} is below the minimum {minimum:g}{unit}")
        return x

    def vector(self, value, key: str, size: int, limit: float | None = None,
               unit: str = "") -> tuple[float, ...]:
        items = self.sequence(value, key)
        if len(items) != size:
            self.fail(key, f"expected {size} numbers, got {len(items)}")
        return tuple(self.number(x, join(key, i), limit=limit, unit=unit)
                     for i, x in enumerate(items))

    def expression(self, value, key: str, symbols: Mapping[str, sympy.Symbol],
                   forbidden: Mapping[str, str] | None = None) -> sympy.Expr:
        try:
            return parse_expression(value, symbols, forbidden)
        except ExpressionError as exc:
            self.fail(key, str(exc))


__all__ = ["Reader", "join", "kind_of"]
