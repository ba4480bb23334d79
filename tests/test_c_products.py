"""The regressor products after a product-free kernel in the generated C step
(docs/performance.md, "Regressor products with SIMD"): the shipped default
(controllers.base.LOOP_PRODUCTS) does it for the table step; with the set widened as here,
the Lagrange and computed-torque C steps too call a kernel without the products W1 theta1,
W2 theta2 and y = [W1' E ns; W2' ns] and compute them in ``<prefix>_products``.

The oracle is the Python backend, which prints the full kernel (Controller.kernel, unchanged):
the C step equals it to 1e-12 relative on random states, with the paper's force law and the
integral one on planar3, the paper's on ur6 (and on planar3_friction, whose table controller
keeps the single kernel: its Coulomb columns are evaluated on line), through the portable
loops (the C backend's default flags) and through the AVX2/FMA path (-march=native, where the
machine has it).  The C text is checked to contain the products, so that a silent fallback to
the single kernel is caught."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from helpers import ALL_EXAMPLES, ROOT, native_has_avx2_fma, package_builder, rel_err

from ahcgen.codegen.c_files import initial_state
from ahcgen.controllers import base as controllers_base
from ahcgen.codegen.controllers import c_prefix, controller_files
from ahcgen.codegen.render import STATIC_DIR
from ahcgen.derivation import derive
from ahcgen.description.load import load_robot

#: the examples and the friction example (its regressor carries the per-joint columns)
PRODUCT_EXAMPLES = {**ALL_EXAMPLES, "planar3_friction": ROOT / "examples" / "planar3_friction.yaml"}
LOOPED = ("lagrange", "table", "computed_torque")
#: the shipped default, read before any fixture widens it
DEFAULT_LOOPED = controllers_base.LOOP_PRODUCTS
CLASSES = {"lagrange": "LagrangeController", "table": "TableController",
           "computed_torque": "ComputedTorqueController"}


@pytest.fixture(scope="module")
def robot(tmp_path_factory, monkeypatch_module):
    """Packages built with the product loops in all three controllers (the shipped default
    loops the table's only: base.LOOP_PRODUCTS, docs/performance.md)."""
    monkeypatch_module.setattr(controllers_base, "LOOP_PRODUCTS", frozenset(LOOPED))
    return package_builder(tmp_path_factory.mktemp("products_pkgs"), PRODUCT_EXAMPLES)


def _states(b, pkg, ctrl, count, seed):
    """Step arguments near the desired trajectory at t = 0, theta scattered by 30 %, the
    independent rates and the force off their desired values (so s, K and y are not 0)."""
    rng = np.random.default_rng(seed)
    st = initial_state(b)
    md = pkg.model
    n, m = md.N_JOINTS, md.N_INDEPENDENT
    integral = "Ki" in md.DEFAULT_GAINS
    out = []
    for _ in range(count):
        q = st["q"] + 0.01 * rng.standard_normal(n)
        dq = st["dq"] + 0.2 * rng.standard_normal(n)
        lam = st["lam"] + rng.standard_normal(n - m)
        theta = st["theta"] * (1 + 0.3 * rng.standard_normal(st["theta"].size))
        z = [0.05 * rng.standard_normal(n - m)] if integral else []
        if ctrl == "table":
            out.append((int(rng.integers(0, 200)), q, dq, lam, theta, *z))
        else:
            out.append((q, dq, lam, st["q2d"], st["dq2d"] + 0.1 * rng.standard_normal(m),
                        st["ddq2d"] + rng.standard_normal(m), st["lam_d"], theta, *z))
    return out


#: ur6's C takes half a minute to compile: slow.  The split Lagrange and computed-torque
#: steps are not shipped (LOOP_PRODUCTS), so one 6-joint arm checks them; the shipped table
#: split of ur6 and the Panda under both force laws is checked by tests/test_c_extension.py
KEYS = ["planar3", "planar3_integral", "planar3_friction", pytest.param("ur6", marks=pytest.mark.slow)]


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("ctrl", LOOPED)
def test_c_step_with_product_loops_equals_python(robot, key, ctrl):
    b, pkg = robot(key)
    cls = getattr(pkg, CLASSES[ctrl])
    cc, py = cls(backend="c"), cls(backend="python")
    worst = 0.0
    for args in _states(b, pkg, ctrl, 8, seed=len(key) + len(ctrl)):
        a, p = cc.step(*args), py.step(*args)
        assert len(a) == len(p) == (3 if key.endswith("_integral") else 2)
        for x, y in zip(a, p):
            assert x.shape == y.shape
            worst = max(worst, rel_err(x, y))
        if ctrl != "computed_torque":
            assert np.abs(p[1]).max() > 0.0  # the adaptation is exercised
    assert worst <= 1e-12, f"{key} {ctrl}: C and Python differ by {worst:.3g}"


@pytest.mark.parametrize("looped", [False, True])
@pytest.mark.parametrize("name", ["planar3", "ur6", "panda", "planar3_friction"])
def test_generated_c_has_the_product_loops(name, looped, monkeypatch):
    """Every looped controller's C step has the two product blocks, calling the products
    helper, and no regressor product left in its kernel; the table of a robot with Coulomb
    columns keeps the single kernel (docs/performance.md).  By default (looped False) only the
    table step is split."""
    assert DEFAULT_LOOPED == frozenset({"table"})
    monkeypatch.setattr(controllers_base, "LOOP_PRODUCTS", frozenset(LOOPED) if looped else DEFAULT_LOOPED)
    spec = load_robot(PRODUCT_EXAMPLES[name])
    d = derive(spec)
    files = controller_files(spec, d.regressors, d.controllers, d.force)
    for ctrl in LOOPED:
        c = d.controllers[ctrl]
        prefix = c_prefix(spec, c)
        text = files[f"c/{prefix}.c"].decode()
        step = text[text.index(f"int {prefix}_step("):]
        # the computed-torque tick that takes W theta by the recursion has no W to loop over
        by_recursion = ctrl == "computed_torque" and c.stages[1][0] == "recursion"
        if (name == "planar3_friction" and ctrl == "table") or (not looped and ctrl != "table") or by_recursion:
            assert c.product_kernel is None and "/* product " not in step
            assert re.search(rf"{prefix}_kernel\([^;]*tau, y\);", step)
            continue
        assert c.product_kernel is not None
        blocks = re.findall(r"/\* product (W[12]) \((\d+) x (\d+)\)", step)
        p1, p2 = d.regressors.w1.shape[1], d.regressors.w2.shape[1]
        assert blocks == [("W1", str(spec.n - spec.m), str(p1)), ("W2", str(spec.m), str(p2))]
        assert step.count("ahc_products(") == 2 and '#include "ahc_products.h"' in text  # one call per block
        calls = re.findall(r"ahc_products\(([^;]*)\);", step)
        assert all(("NULL, dot, NULL" in a) == (ctrl == "computed_torque") for a in calls), calls
        # the table's rows are stored from their first non-zero columns (ahcgen/table_layout.py),
        # a kernel's W whole
        assert [a.split(", ")[3] for a in calls] == (["start"] * 2 if ctrl == "table" else ["NULL"] * 2), calls
        header = (STATIC_DIR / "c" / "ahc_products.h").read_text()
        helper = header[header.index("static void ahc_products("):]
        assert "_mm256_fmadd_pd(w4, th4, acc[r])" in helper and "dot[r] += W[b + j] * th[j];" in helper
        # the kernel writes tau_pre, no tau and no y
        kernel = text[text.index(f"static void {prefix}_kernel("):text.index(f"void {prefix}_gains_default")]
        assert "tau_pre[0] = " in kernel and not re.search(r"\b(tau|y)\[\d+\] = ", kernel)
        # the product-free kernel is smaller than the full one by at least the products' multiplications
        full, small = c.kernel.op_counts()["mul"], c.product_kernel.op_counts()["mul"]
        assert full - small >= (spec.n - spec.m) * p1 // 2 + spec.m * p2 // 2, (ctrl, full, small)


@pytest.mark.parametrize("name", ["planar3", "ur6"])
def test_cross_check_counts_the_loops(name, monkeypatch):
    """docs/flops.md: the C text of the looped steps (product-free kernel + loops + Gamma^-1 y),
    less the structural zeros and the rest computed from the graphs, is exactly the full
    kernel's count plus Gamma^-1 y; the table's loops multiply no zero (W is its input)."""
    from ahcgen.flops import c_cross_check

    monkeypatch.setattr(controllers_base, "LOOP_PRODUCTS", frozenset(LOOPED))
    spec = load_robot(PRODUCT_EXAMPLES[name])
    d = derive(spec)
    check = c_cross_check(controller_files(spec, d.regressors, d.controllers, d.force), spec, d.controllers)
    for ctrl in LOOPED:
        v, c = check[ctrl], d.controllers[ctrl]
        assert v["c_total"] == v["graph_total"], ctrl
        if ctrl == "computed_torque" and c.stages[1][0] == "recursion":  # no W: one kernel, no loops
            assert c.product_kernel is None and v["c_products"]["total"] == 0, ctrl
            continue
        assert v["c_products"]["total"] > 0, ctrl
        assert v["c_kernel"] == c.product_kernel.op_counts(), ctrl
    # the table's loops multiply the zeros they store: a row is stored from its first non-zero
    # column rounded down to a multiple of 4, and W2 has zeros inside its rows too (c_total ==
    # graph_total above: the step's arithmetic less these is the full kernel's)
    assert check["table"]["product_rest"]["total"] == 0
    reg, table = d.regressors, d.controllers["table"]
    stored_zeros = sum(1 for pr, w in zip(table.products, (reg.w1, reg.w2)) for i in range(w.shape[0])
                       for j in range(pr.starts[i], w.shape[1]) if w[i, j].is_zero())
    assert check["table"]["product_zeros"]["mul"] == 2 * stored_zeros
    assert stored_zeros > 0
    assert check["lagrange"]["product_zeros"]["total"] > 0  # W2's zeros, multiplied by the loops


_SIMD_CHILD = """
import pickle, sys
from ahcgen import load
pkg = load(sys.argv[1])
calls = pickle.load(open(sys.argv[2], "rb"))
out = {cls: [getattr(pkg, cls)(backend="c").step(*args) for args in states] for cls, states in calls.items()}
pickle.dump(out, open(sys.argv[3], "wb"))
"""


@pytest.mark.skipif(not native_has_avx2_fma(), reason="the compiler does not target AVX2 with FMA here")
@pytest.mark.parametrize("key", ["planar3", "planar3_integral", pytest.param("ur6", marks=pytest.mark.slow)])
def test_simd_path_equals_python(robot, key, tmp_path):
    """The AVX2/FMA path of <prefix>_products and the kernels' fused multiply-adds
    (<PREFIX>_MULADD with FP_FAST_FMA) equal the Python backend to 1e-12, for every controller
    (the three looped ones and Newton-Euler).  The C library is built with AHCGEN_CFLAGS=-march=native (a library of
    its own in the cache) and called in a child process, since a process keeps the library it
    loaded first; the default flags compile the portable loops, which the tests above check.
    The FMAs round differently from Python's multiply-then-add, so a result bit-identical to
    Python would mean the SIMD path was not compiled."""
    import os
    import pickle
    import subprocess
    import sys

    b, pkg = robot(key)
    calls = {CLASSES[ctrl]: _states(b, pkg, ctrl, 8, seed=3 + len(ctrl)) for ctrl in LOOPED}
    # the Newton-Euler step has no products but its kernel's multiply-adds take the same path
    m_hat = initial_state(b)["m_hat"].reshape(b.spec.n, -1)
    scatter = np.random.default_rng(9)
    calls["NewtonEulerController"] = [(*args[:7], m_hat * (1 + 0.3 * scatter.standard_normal(m_hat.shape)), *args[8:])
                                      for args in _states(b, pkg, "lagrange", 8, seed=11)]
    (tmp_path / "calls.pkl").write_bytes(pickle.dumps(calls))
    env = dict(os.environ, AHCGEN_CFLAGS="-march=native", PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, "-c", _SIMD_CHILD, str(Path(pkg.__file__).parent), str(tmp_path / "calls.pkl"),
                        str(tmp_path / "out.pkl")], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    got = pickle.loads((tmp_path / "out.pkl").read_bytes())
    for cls, states in calls.items():
        py = getattr(pkg, cls)(backend="python")
        worst = 0.0
        for args, c_out in zip(states, got[cls]):
            for x, y in zip(c_out, py.step(*args)):
                worst = max(worst, rel_err(x, y))
        assert 0.0 < worst <= 1e-12, f"{key} {cls}: the SIMD path and Python differ by {worst:.3g}"
