"""Every function of the one table (ahcgen/functions.py) builds, prints in Python and in C,
and evaluates to the same numbers as its float reference; a robot whose expressions use
every whitelisted function (and the forms sympy rewrites them into) builds end to end."""
from __future__ import annotations

import ctypes
import importlib.util
import math
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
import sympy

from helpers import EXAMPLES

from ahcgen.codegen.printers import MATH_NAMES, c_statements, python_result, python_statements
from ahcgen.description.expressions import FUNCTIONS as WHITELIST
from ahcgen.functions import BY_SYMPY, DERIVED, FUNCTIONS, TranslationError, to_casadi
from ahcgen.kernel import make_kernel

X = sympy.Symbol("x", real=True)
Y = sympy.Symbol("y", real=True)
ROWS = FUNCTIONS + DERIVED
#: sample points inside each function's domain (x, and y for atan2)
DOMAIN = {"asin": (-0.9, 0.9), "acos": (-0.9, 0.9), "log": (0.1, 3.0), "sqrt": (0.1, 3.0),
          "acosh": (1.1, 3.0), "atanh": (-0.9, 0.9), "cot": (0.2, 2.5), "csc": (0.2, 2.5),
          "coth": (0.2, 2.0), "csch": (0.2, 2.0), "acot": (0.2, 3.0), "tan": (-1.2, 1.2),
          "sec": (-1.2, 1.2)}
GCC = shutil.which("gcc")


def _points(row) -> np.ndarray:
    lo, hi = DOMAIN.get(row.name, (-2.0, 2.0))
    xs = np.linspace(lo, hi, 7)
    if row.name in ("abs", "sign", "Heaviside"):
        xs = np.append(xs, 0.0)
    return xs


def _kernel(row):
    """A kernel f(x) (and its derivative, through casadi) for the row."""
    x = ca.SX.sym("x")
    args = (X, Y) if row.arity == 2 else (X,)
    expr = row.sympy(*args, evaluate=False) if row.name not in ("abs",) else sympy.Abs(X, evaluate=False)
    if row.arity == 2:
        y = ca.SX.sym("y")
        f = to_casadi(expr, {X: x, Y: y})
        return make_kernel(f"f_{row.name}", "", [("x", x), ("y", y)], [("f", f)]), 2
    f = to_casadi(expr, {X: x})
    return make_kernel(f"f_{row.name}", "", [("x", x)], [("f", f), ("df", ca.jacobian(f, x))]), 1


def _python_module(tmp_path: Path, kernels) -> object:
    lines = [f"from math import {', '.join(MATH_NAMES)}", "import numpy as _np", ""]
    for k, arity in kernels:
        args = [p.name for p in k.inputs]
        lines.append(f"def {k.name}({', '.join(args)}):")
        lines += [f"    {s}" for s in python_statements(k, [f"[{a}]" for a in args])]
        lines.append("    return " + ", ".join(python_result(k, o) for o in range(len(k.outputs))))
        lines.append("")
    path = tmp_path / "funcs.py"
    path.write_text("\n".join(lines))
    spec = importlib.util.spec_from_file_location("funcs_under_test", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _c_library(tmp_path: Path, kernels):
    src = ["#include <math.h>", ""]
    for k, arity in kernels:
        ins = ", ".join(f"const double *{p.name}" for p in k.inputs)
        outs = ", ".join(f"double *{p.name}" for p in k.outputs)
        src.append(f"void {k.name}({ins}, {outs})")
        src.append("{")
        src += ["    " + s for s in c_statements(k, [p.name for p in k.inputs], [p.name for p in k.outputs])]
        src.append("}")
    (tmp_path / "funcs.c").write_text("\n".join(src) + "\n")
    lib = tmp_path / "libfuncs.so"
    subprocess.run([GCC, "-std=c99", "-pedantic", "-Wall", "-Werror", "-Wno-unused-variable", "-O2",
                    "-fPIC", "-shared", str(tmp_path / "funcs.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    return ctypes.CDLL(str(lib))


def test_the_whitelist_is_the_table():
    assert set(WHITELIST) == {f.name for f in FUNCTIONS}
    assert all(BY_SYMPY[f.sympy] is f for f in ROWS)


@pytest.mark.skipif(GCC is None, reason="needs gcc")
def test_every_function_prints_and_evaluates_the_same_in_python_and_c(tmp_path):
    kernels = [_kernel(row) for row in ROWS]
    py = _python_module(tmp_path, kernels)
    lib = _c_library(tmp_path, kernels)
    for row, (k, arity) in zip(ROWS, kernels):
        cfun = getattr(lib, k.name)
        cfun.restype = None
        for x in map(float, _points(row)):  # generated code reads Python floats (_flat)
            y = 0.7
            ref = row.reference(x, y) if arity == 2 else row.reference(x)
            out = [ctypes.c_double() for _ in k.outputs]
            cargs = [ctypes.byref(ctypes.c_double(v)) for v in ((x, y) if arity == 2 else (x,))]
            cfun(*cargs, *[ctypes.byref(o) for o in out])
            pyout = getattr(py, k.name)(*((x, y) if arity == 2 else (x,)))
            pyval = float(np.asarray(pyout[0] if isinstance(pyout, tuple) else pyout).ravel()[0])
            assert math.isclose(pyval, ref, rel_tol=1e-12, abs_tol=1e-12), (row.name, x, pyval, ref)
            assert math.isclose(out[0].value, ref, rel_tol=1e-12, abs_tol=1e-12), (row.name, x, out[0].value, ref)
            if arity == 1:  # the derivative prints and agrees between the languages too
                dpy = float(np.asarray(pyout[1]).ravel()[0])
                assert math.isclose(dpy, out[1].value, rel_tol=1e-12, abs_tol=1e-12), (row.name, x)


def test_no_kernel_needs_a_c_function_missing_from_math_h():
    """abs and sign are comparisons: no casadi sign/fabs op in a function or its derivatives."""
    for row in ROWS:
        k, _ = _kernel(row)
        names = {ins.symbol for ins in k.body if ins.op == "call"}
        assert names <= {"sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
                          "exp", "log", "sqrt", "pow"}, (row.name, names)


@pytest.mark.parametrize("expr, why", [(sympy.I * X, "not real"), (sympy.zoo * X, "not finite"),
                                       (sympy.nan + X, "not finite"),
                                       (sympy.Function("mystery")(X), "cannot translate")])
def test_untranslatable_nodes_raise_translation_error(expr, why):
    with pytest.raises(TranslationError, match=why if why != "not real" else "imaginary|not real"):
        to_casadi(expr, {X: ca.SX.sym("x")})


def test_sympy_rewrites_are_translated():
    """The forms the fuzzer found: tan(q + pi/2) -> -cot(q), sqrt((t-5)**2) -> Abs(t - 5),
    and the derivatives sign, DiracDelta."""
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [to_casadi(sympy.tan(X + sympy.pi / 2), {X: x}),
                               to_casadi(sympy.sqrt((X - 5) ** 2), {X: x}),
                               to_casadi(sympy.diff(sympy.Abs(X - 5), X, 2), {X: x})])
    a, b, c = (float(v) for v in f(1.0))
    assert a == pytest.approx(math.tan(1.0 + math.pi / 2)) and b == 4.0 and c == 0.0


def test_a_robot_using_every_whitelisted_function_builds(tmp_path):
    """End to end: each whitelisted function in the trajectory, Omega using abs/tan rewritten."""
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    text = EXAMPLES["planar3"].read_text()
    lam = ("5 + 0.1*sin(t) + 0.1*cos(t) + 0.01*tan(t/20) + 0.1*asin(t/20) + 0.1*acos(t/20) + 0.1*atan(t)"
           " + 0.1*atan2(t, 2) + 0.01*sinh(t/10) + 0.01*cosh(t/10) + 0.1*tanh(t) + 0.01*exp(-t)"
           " + 0.01*log(t + 1) + 0.01*sqrt((t - 5)**2) + 0.01*abs(t - 3) + 0.001*tan(t/20 + 1 + pi/2)")
    text = text.replace('lambda_d: {q3: "5 + sin(t)"}', f'lambda_d: {{q3: "{lam}"}}')
    text = text.replace('q1: "0.6 + 0.2*sin(0.5*t) + 0.05*sin(1.3*t)"',
                        'q1: "0.6 + 0.2*sin(0.5*t) + 0.01*abs(sin(t)) + 0.001*sqrt((t-5)**2)"')
    text = text.replace("duration: 10.0", "duration: 1.0")
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    b = build(load_robot(path))
    assert "table.bin" in b.files and b"sign" not in b.files["model.py"]
    model_py = b.files["model.py"].decode()
    assert "<" in model_py  # abs, sign: printed as comparisons
