"""The surfaces the MuJoCo plant can collide with (ahcgen/simulate/mujoco_model.py): a
plane or a solid sphere, recognised from a surface equation phi(x, y, z) = 0 of robot.yaml
(linear: a plane; a*|p - c|^2 + b or its root: a sphere)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy

X, Y, Z = sympy.symbols("x y z", real=True)


@dataclass(frozen=True)
class Plane:
    """The plane n . x = offset (base frame); ``normal`` is a unit vector pointing to
    the free side (where the tool is)."""

    normal: tuple[float, float, float]
    offset: float

    def __post_init__(self):
        n = np.asarray(self.normal, dtype=float)
        norm = float(np.linalg.norm(n))
        if n.shape != (3,) or not norm > 0 or not math.isfinite(float(self.offset)):
            raise ValueError("a plane needs a nonzero 3-vector normal and a finite offset")
        object.__setattr__(self, "normal", tuple(float(v) for v in n / norm))
        object.__setattr__(self, "offset", float(self.offset) / norm)


@dataclass(frozen=True)
class Sphere:
    """A solid ball |x - centre| <= radius; the tool touches it from outside."""

    centre: tuple[float, float, float]
    radius: float

    def __post_init__(self):
        c = np.asarray(self.centre, dtype=float)
        if c.shape != (3,) or not np.all(np.isfinite(c)) or not float(self.radius) > 0:
            raise ValueError("a sphere needs a finite 3-vector centre and a positive radius")
        object.__setattr__(self, "centre", tuple(float(v) for v in c))
        object.__setattr__(self, "radius", float(self.radius))


Surface = Plane | Sphere


def surface_from_phi(phi, side: float = 1.0) -> Surface:
    """A :class:`Plane` or :class:`Sphere` from a surface equation phi(x, y, z) = 0
    (a sympy expression in x, y, z, or a string in the robot.yaml expression language).

    * linear phi: the plane; its normal points along ``side * grad phi`` (``side=1``:
      the tool is where phi > 0; ``-1``: where phi < 0);
    * ``a*|p - c|^2 + b`` (quadratic, isotropic) or ``a*sqrt(|p - c|^2) + b``: the ball,
      touched from outside (``side`` is ignored).

    Anything else raises ValueError (MuJoCo has no geom for it here)."""
    expr = _as_expr(phi)
    extra = expr.free_symbols - {X, Y, Z}
    if extra:
        raise ValueError(f"phi may only use x, y, z (found {sorted(map(str, extra))})")
    if side not in (1, -1, 1.0, -1.0):
        raise ValueError("side must be +1 or -1")
    poly = _poly(expr)
    if poly is not None and poly.total_degree() <= 1:
        grad = np.array([float(poly.coeff_monomial(s)) for s in (X, Y, Z)])
        const = float(poly.coeff_monomial(1))
        if not np.linalg.norm(grad) > 0:
            raise ValueError("phi is constant: not a surface")
        # grad . p + const = 0  <=>  (s grad) . p = -s const
        return Plane(tuple(side * grad), -side * const)
    if poly is not None and poly.total_degree() == 2:
        return _sphere_from_quadratic(poly, root=False)
    const, rest = expr.as_independent(X, Y, Z, as_Add=True)
    coeff, root = rest.as_independent(X, Y, Z, as_Add=False)
    if (isinstance(root, sympy.Pow) and root.exp == sympy.Rational(1, 2)
            and coeff.is_number and float(coeff) > 0):
        inner = _poly(sympy.expand(root.base))
        if inner is not None and inner.total_degree() == 2:
            # coeff sqrt(Q) + const = 0  <=>  Q = (const / coeff)^2
            target = (float(const) / float(coeff)) ** 2
            if float(const) >= 0:
                raise ValueError("phi = a*sqrt(..) + b with b >= 0 has no outside")
            return _sphere_from_quadratic(inner - target, root=True)
    raise ValueError(f"phi = {expr} is neither linear (a plane) nor a sphere")


def _sphere_from_quadratic(poly, root: bool) -> Sphere:
    """alpha |p|^2 + g . p + c (alpha > 0, no cross terms) = 0 -> the ball."""
    sq = [float(poly.coeff_monomial(s ** 2)) for s in (X, Y, Z)]
    cross = [float(poly.coeff_monomial(a * b)) for a, b in ((X, Y), (X, Z), (Y, Z))]
    alpha = sq[0]
    if not alpha > 0 or any(abs(v - alpha) > 1e-12 * abs(alpha) for v in sq) \
            or any(abs(v) > 1e-12 * abs(alpha) for v in cross):
        raise ValueError("a quadratic phi must be a*|p - c|^2 + b with a > 0 (a sphere)")
    g = np.array([float(poly.coeff_monomial(s)) for s in (X, Y, Z)])
    c0 = float(poly.coeff_monomial(1))
    centre = -g / (2.0 * alpha)
    r2 = centre @ centre - c0 / alpha
    if not r2 > 0:
        raise ValueError("phi describes an empty or degenerate sphere")
    return Sphere(tuple(centre), math.sqrt(r2))


def _as_expr(phi) -> sympy.Expr:
    if isinstance(phi, sympy.Expr):
        return phi.subs({sympy.Symbol(n): s for n, s in zip("xyz", (X, Y, Z))})
    from ahcgen.description.expressions import parse_expression
    from ahcgen.errors import ExpressionError
    try:
        return parse_expression(phi, {"x": X, "y": Y, "z": Z})
    except ExpressionError as exc:
        raise ValueError(f"phi: {exc}") from None


def _poly(expr):
    try:
        poly = sympy.Poly(sympy.expand(expr), X, Y, Z)
    except sympy.PolynomialError:
        return None
    if not all(c.is_number for c in poly.coeffs()):
        return None
    return poly


__all__ = ["Plane", "Sphere", "Surface", "surface_from_phi"]
