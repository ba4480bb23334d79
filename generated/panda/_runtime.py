# copied verbatim by ahcgen from ahcgen/package_runtime/_runtime.py into every generated package; do not edit
"""Run-time helpers shared by the modules of a generated package: argument flattening, the
validation of every step() / step_batch() argument (one routine for both backends, so that a
bad input gives the same exception and the same message whichever backend runs), and gain
handling: a gain is a scalar (that times identity), a vector (the diagonal) or a full
matrix; each is validated once, in the controller's constructor, never per tick.

The exceptions of the controllers' steps (every one a ValueError):

    ControllerInputError(ValueError)        an argument refused before any computation;
    |                                       .argument is its name (``k`` for the tick)
    |-- InputTypeError(.., TypeError)       not real numbers: complex, strings, bytes,
    |                                       booleans, None, other objects; a non-integer tick
    |-- InputShapeError                     the wrong shape (the message gives the expected one)
    `-- NonFiniteInputError(.., DomainError)  NaN or an infinity in an argument
    DomainError(ArithmeticError, ValueError)  no finite result from finite inputs: the state
                                            is outside the model's domain (e.g. Omega's acos
                                            beyond [-1, 1]) or too large
    tablefile.TickRangeError(TableError(ValueError), IndexError)   a tick outside the table
"""
import functools
import math
import numbers
import operator

import numpy as _np


class DomainError(ArithmeticError, ValueError):
    """An input outside the region where the model is defined (e.g. Omega's acos of a
    value beyond [-1, 1]), or a result that is not finite.  An ArithmeticError like the C
    backend's non-finite status, and a ValueError like the math module's."""


class ControllerInputError(ValueError):
    """A step() or step_batch() argument refused before any computation; ``argument`` is its
    name."""

    argument = None


class InputTypeError(ControllerInputError, TypeError):
    """An argument that is not real numbers (complex, strings, bytes, booleans, None, other
    objects), or a tick that is not an integer.  Also a TypeError."""


class InputShapeError(ControllerInputError):
    """An argument of the wrong shape; the message gives the expected shape."""


class NonFiniteInputError(DomainError, ControllerInputError):
    """An argument holding NaN or an infinity (also a DomainError, an ArithmeticError)."""


def _refused(cls, argument, message):
    exc = cls(message)
    exc.argument = argument
    return exc


def domain_checked(fn):
    """``fn`` raising DomainError, naming the inputs, instead of math's bare
    'math domain error' (or an overflow / a division by zero) deep in straight-line code."""
    @functools.wraps(fn)
    def wrapper(*args):
        try:
            return fn(*args)
        except (ValueError, OverflowError, ZeroDivisionError, TypeError) as exc:
            if isinstance(exc, (ValueError, TypeError)) and not ("domain" in str(exc) or "complex" in str(exc)):
                raise  # a wrong-sized argument: keep its own message
            names = fn.__code__.co_varnames[:fn.__code__.co_argcount]
            shown = ", ".join("%s = %s" % (n, _np.array2string(_np.asarray(a, dtype=float).reshape(-1), precision=6))
                              for n, a in zip(names, args))
            raise DomainError("%s(%s): outside the domain where the model is defined (%s)"
                              % (fn.__name__, shown, exc)) from None
    return wrapper


# ---- step() arguments: one validation for both backends ------------------------------------
#: numpy kinds taken as real numbers: signed and unsigned integers, floats (booleans are not)
_REAL_KINDS = "iuf"
_KIND_NAMES = {"b": "booleans", "c": "complex numbers", "U": "strings", "S": "bytes", "O": "Python objects",
               "M": "datetimes", "m": "timedeltas", "V": "raw records"}


def _prefix(where):
    return where + ": " if where else ""


def real_array(where, name, x):
    """``x`` as a float64 array of real numbers: integers and floats of any width (also as
    lists, buffers and Python objects that are real numbers); complex, strings, bytes,
    booleans, None and other objects are refused with InputTypeError naming ``name``."""
    if x is None:
        raise _refused(InputTypeError, name, "%s%s must be real numbers, got None" % (_prefix(where), name))
    try:
        a = _np.asarray(x)
    except (ValueError, TypeError) as exc:  # a ragged list, an object numpy cannot read
        raise _refused(InputTypeError, name, "%s%s must be an array of real numbers (%s)"
                       % (_prefix(where), name, str(exc).splitlines()[0])) from None
    kind = a.dtype.kind
    if kind == "O":  # e.g. Python ints beyond int64, fractions: real numbers one by one
        flat = a.reshape(-1)
        if all(isinstance(v, numbers.Real) and not isinstance(v, (bool, _np.bool_)) for v in flat):
            try:
                return _np.array([float(v) for v in flat], dtype=float).reshape(a.shape)
            except (OverflowError, ValueError, TypeError):
                pass
        raise _refused(InputTypeError, name, "%s%s must be real numbers, got %s"
                       % (_prefix(where), name, _first_not_real(flat) or "numbers too large for a float"))
    if kind not in _REAL_KINDS:
        raise _refused(InputTypeError, name, "%s%s must be real numbers, got %s (%s)"
                       % (_prefix(where), name, _KIND_NAMES.get(kind, "dtype %s" % a.dtype), a.dtype))
    return a if a.dtype.char == "d" else a.astype(_np.float64)


def _first_not_real(flat):
    for v in flat:
        if not isinstance(v, numbers.Real) or isinstance(v, (bool, _np.bool_)):
            return "%s %s" % (type(v).__name__, _short(v))
    return ""


def _short(v):
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def shape_checked(where, name, a, shape):
    """``a`` (a float array) in its declared ``shape``: a vector (n,) may also come as a row
    or a column; a matrix (rows, cols) must come exactly so (m_hat.T is refused, not
    reread).  InputShapeError naming the argument and the expected shape."""
    if a.shape == shape:
        return a
    shape = tuple(shape)
    if len(shape) == 2:
        if a.shape != shape:
            raise _refused(InputShapeError, name, "%s%s must have shape %s, got %s" % (_prefix(where), name, shape, a.shape))
        return a
    size = math.prod(shape)
    if a.size != size or sum(1 for d in a.shape if d != 1) > 1:
        raise _refused(InputShapeError, name, "%s%s must be a vector of %d entries (shape %s), got shape %s"
                       % (_prefix(where), name, size, shape, a.shape))
    return a.reshape(shape)


def _not_finite(where, name, a):
    """NonFiniteInputError for the first entry of ``a`` that is NaN or infinite, else None."""
    flat = a.reshape(-1)
    bad = _np.flatnonzero(~_np.isfinite(flat))
    if not bad.size:
        return None
    i = int(bad[0])
    index = "%s[%s]" % (name, ", ".join(str(int(j)) for j in _np.unravel_index(i, a.shape))) if a.ndim else name
    return _refused(NonFiniteInputError, name, "%s%s is not finite: %s = %r" % (_prefix(where), name, index, float(flat[i])))


def step_inputs(where, args, values):
    """The step's array arguments validated, in the order of ``args`` ((name, shape) pairs):
    real numbers (real_array), the declared shapes (shape_checked), finite.  Returns them as
    float64 arrays of the declared shapes; raises the first refusal, naming the argument.
    Both backends call this on every input that is not an exact float64 array."""
    out = tuple(shape_checked(where, name, real_array(where, name, x), shape) for (name, shape), x in zip(args, values))
    if not _np.isfinite(_np.concatenate([a.reshape(-1) for a in out])).all():  # one test; which one, only if not
        for (name, _), a in zip(args, out):
            exc = _not_finite(where, name, a)
            if exc is not None:
                raise exc
    return out


def step_failure(where, args, values):
    """The error of a step without a finite result: NonFiniteInputError naming the first
    argument that holds NaN or an infinity, else DomainError (finite inputs, the state
    outside the model's domain or too large).  Both backends raise this, with these words."""
    for (name, shape), x in zip(args, values):
        exc = _not_finite(where, name, _np.asarray(x, dtype=float))
        if exc is not None:
            return exc
    return DomainError("%sno finite torque or adaptation for these finite inputs: the state is outside "
                       "the model's domain (e.g. off the constraint's valid region) or too large" % _prefix(where))


def batch_inputs(where, args, values):
    """step_batch's arguments: real numbers (as step()), each of shape (N,) + its step
    shape with one N for all; returns (N, the float64 arrays).  Finiteness is checked row by
    row (step_failure names the row)."""
    arrays = [real_array(where, name, x) for (name, _), x in zip(args, values)]
    lengths = [a.shape[0] if a.ndim else -1 for a in arrays]
    count = max(lengths, key=lengths.count)  # N of most arguments (of the first on a tie): blame the odd one
    for a, (name, shape) in zip(arrays, args):
        if a.shape != (count,) + tuple(shape):
            raise _refused(InputShapeError, name, "%s%s must have shape (N,) + %s with N = %d (most arguments' "
                           "length), got %s" % (_prefix(where), name, tuple(shape), count, a.shape))
    return count, arrays


def tick_index(k, n_ticks=None, path=None, where=""):
    """A control tick: a Python or numpy integer (1.5, 2.0, True and numpy booleans are
    refused with InputTypeError, not truncated); with ``n_ticks``, inside [0, n_ticks)
    (TickRangeError, never wrapped or clamped: 2**64 + 10 is not tick 10)."""
    if isinstance(k, (bool, _np.bool_)):
        raise _refused(InputTypeError, "k", "%stick must be an integer, got bool" % _prefix(where))
    try:
        k = operator.index(k)
    except TypeError:
        raise _refused(InputTypeError, "k", "%stick must be an integer, got %s" % (_prefix(where), type(k).__name__)) from None
    if n_ticks is not None and not 0 <= k < n_ticks:
        from .tablefile import TickRangeError

        raise _refused(TickRangeError, "k", "%s%s: tick %d outside the table [0, %d)" % (_prefix(where), path, k, n_ticks))
    return k


def batch_ticks(where, k, count, n_ticks, path):
    """step_batch's ticks: ``count`` integers (a numpy integer array or a list of Python
    ints), each inside [0, n_ticks); returns them as int64.  The C backend checks them here,
    before any conversion to a C long could wrap them."""
    if isinstance(k, (list, tuple)) and any(isinstance(t, (bool, _np.bool_)) for t in k):  # numpy reads True as 1
        raise _refused(InputTypeError, "k", "%sk must be %d integer ticks, got a bool among them" % (_prefix(where), count))
    ticks = _np.asarray(k)
    if ticks.size == 0 and count == 0 and ticks.dtype.kind in "iuf":  # an empty list is zero ticks
        return _np.zeros(0, dtype=_np.int64)
    if ticks.dtype.kind == "O" and ticks.shape == (count,):
        ticks = _np.array([tick_index(t, where=where) for t in ticks.tolist()], dtype=object)
    if ticks.shape != (count,) or ticks.dtype.kind not in "iuO":
        raise _refused(InputTypeError, "k", "%sk must be %d integer ticks, got %s %s"
                       % (_prefix(where), count, ticks.dtype, ticks.shape))
    if ticks.dtype.kind == "O":
        bad = [r for r, t in enumerate(ticks.tolist()) if not 0 <= t < n_ticks]  # Python ints: no wrap-around
    else:
        bad = _np.flatnonzero((ticks < 0) | (ticks >= n_ticks)).tolist()
    if bad:
        tick_index(int(ticks[bad[0]]), n_ticks, path, "%srow %d" % (where + " " if where else "", bad[0]))
    return ticks.astype(_np.int64)


def check_shapes(shapes, values):
    """Each argument has its declared shape (``shapes``: name -> shape), as shape_checked;
    raises InputShapeError (a ValueError) naming the argument."""
    for (name, shape), x in zip(shapes.items(), values):
        shape_checked("", name, real_array("", name, x), shape)


def _flat(x, size, name):
    """x as a flat list of floats of the given size (fast to index in straight-line code)."""
    a = _np.asarray(x, dtype=float).reshape(-1)
    if a.size != size:
        raise ValueError("%s must have %d entries, got %d" % (name, size, a.size))
    return a.tolist()


def _finite_inverse(x):
    """1 / x is finite (x >= about 5.6e-309: a gain so small that its inverse overflows is
    refused like an infinite one)."""
    with _np.errstate(divide="ignore", over="ignore"):
        return bool(_np.isfinite(1.0 / _np.asarray(x, dtype=float)).all())


def _gain_array(name, value):
    try:
        return _np.asarray(real_array("", "gain " + name, value), dtype=float)
    except InputTypeError as exc:
        raise ValueError(str(exc)) from None


def scalar_gain(name, value):
    v = _gain_array(name, value)
    if v.size != 1 or not _np.isfinite(v).all() or float(v.reshape(-1)[0]) <= 0.0:
        raise ValueError("gain %s must be a positive scalar, got %r" % (name, value))
    if not _finite_inverse(v):
        raise ValueError("gain %s is too small: its inverse is not finite, got %r" % (name, value))
    return float(v.reshape(-1)[0])


def vector_gain(name, value, size):
    """A diagonal gain as its size positive entries, from a scalar (every entry) or a list."""
    a = _gain_array(name, value)
    if a.ndim == 0:
        a = _np.full(size, float(a))
    if a.shape != (size,) or not _np.isfinite(a).all() or (a <= 0.0).any():
        raise ValueError("gain %s must be a positive scalar or %d positive entries, got %r" % (name, size, value))
    if not _finite_inverse(a):
        raise ValueError("gain %s is too small: an entry's inverse is not finite, got %r" % (name, value))
    return a


def threshold(name, value):
    """A finite scalar of either sign (e.g. the integral force law's lift_off force)."""
    v = _gain_array(name, value)
    if v.size != 1 or not _np.isfinite(v).all():
        raise ValueError("%s must be a finite scalar, got %r" % (name, value))
    return float(v.reshape(-1)[0])


def matrix_gain(name, value, size, symmetric=True, diagonal=False):
    """size x size matrix from a scalar, a diagonal or a full matrix; SPD (symmetric=True) or
    positive definite in the sense x' K x > 0 (symmetric=False, e.g. Kf), with a finite
    inverse (its smallest eigenvalue's inverse finite: Gamma = 1e-320 is refused, its
    Gamma^-1 would be infinite).  diagonal=True: the build fixed the gain diagonal
    (robot.yaml gains.structure: diagonal), so an off-diagonal entry is refused."""
    a = _gain_array(name, value)
    if not _np.isfinite(a).all():
        raise ValueError("gain %s is not finite" % name)
    if a.ndim == 0:
        a = float(a) * _np.eye(size)
    elif a.ndim == 1 and a.shape == (size,):
        a = _np.diag(a)
    elif a.shape != (size, size):
        raise ValueError("gain %s must be a scalar, %d diagonal entries or a %dx%d matrix, got shape %s"
                         % (name, size, size, size, a.shape))
    if not _np.isfinite(a).all():
        raise ValueError("gain %s is not finite" % name)
    if symmetric and not _np.allclose(a, a.T, rtol=1e-12, atol=0.0):
        raise ValueError("gain %s must be symmetric" % name)
    moments = _np.linalg.eigvalsh(a / 2.0 + a.T / 2.0)  # halves first: 1e308 + 1e308 overflows
    if not _np.isfinite(moments).all() or moments.min() <= 0.0:
        raise ValueError("gain %s must be positive definite (and finite)" % name)
    if not _finite_inverse(moments.min()):
        raise ValueError("gain %s is too small: its inverse is not finite (smallest eigenvalue %r)"
                         % (name, float(moments.min())))
    if diagonal and _np.count_nonzero(a - _np.diag(_np.diag(a))):
        raise ValueError("gain %s must be diagonal: this package was built with diagonal gains "
                         "(robot.yaml gains.structure: diagonal); build with gains.structure: full "
                         "for full matrices" % name)
    return a


def gamma_inverse(value, blocks):
    """Gamma^-1 for a block-diagonal Gamma with the given block sizes, as a list of blocks,
    and whether every block is diagonal.  Each block's inverse must be finite and positive
    definite (ValueError naming the block otherwise)."""
    inv, diagonal = [], True
    for b, (size, g) in enumerate(zip(blocks, _per_block(value, blocks))):
        label = "Gamma[%d]" % b if len(blocks) > 1 else "Gamma"
        m = matrix_gain(label, g, size)
        diagonal = diagonal and not _np.count_nonzero(m - _np.diag(_np.diag(m)))
        with _np.errstate(all="ignore"):
            mi = _np.linalg.inv(m)
        if not _np.isfinite(mi).all() or _np.linalg.eigvalsh(mi / 2.0 + mi.T / 2.0).min() <= 0.0:
            raise ValueError("gain %s: its inverse is not finite and positive definite (Gamma too small or "
                             "too badly conditioned)" % label)
        inv.append(mi)
    return inv, diagonal


def _per_block(value, blocks):
    """Split Gamma into one value per block: a scalar (every block), the diagonal of all
    blocks, one block's diagonal or matrix (every block), or one value per block."""
    nb, total = len(blocks), sum(blocks)
    try:
        raw = _np.asarray(value)
    except ValueError:  # ragged: one entry per block
        if len(value) != nb:
            raise ValueError("Gamma must have one entry per block (%d), got %d" % (nb, len(value)))
        return list(value)
    a = _gain_array("Gamma", raw)
    if a.ndim == 0:
        return [a] * nb
    if a.ndim == 1 and a.size == total:
        return _np.split(a, _np.cumsum(blocks)[:-1])
    if nb > 1 and a.shape in ((blocks[0],), (blocks[0], blocks[0])):
        return [a] * nb
    if nb > 1 and a.shape[0] == nb:
        return list(a)
    if nb == 1 and a.shape == (total, total):
        return [a]
    raise ValueError("Gamma of shape %s does not fit %d block(s) of size %d" % (a.shape, nb, blocks[0]))
