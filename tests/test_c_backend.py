"""The C backend: ctypes results equal the Python backend's, the C is strict C99 that builds
with make alone, runs clean under AddressSanitizer/UBSan and reports bad arguments."""
from __future__ import annotations

import inspect
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import SHIPPED, rel_err

CONTROLLERS = ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController")
STRICT = ["-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror"]
HAVE_GCC = shutil.which("gcc") is not None
pytestmark = pytest.mark.skipif(not HAVE_GCC, reason="gcc not installed")


def examples(slow=("ur6",), full=()):
    """The shipped examples (and a gains.structure: full build, helpers.FULL_GAINS); the big
    one's compile-heavy checks are marked slow."""
    return [pytest.param(n, marks=pytest.mark.slow) if n in slow else n for n in SHIPPED + tuple(full)]


@pytest.fixture(scope="module")
def cbuilt(built):
    """name -> (Build, package, package directory), with the C support files present."""
    from ahcgen.codegen.c_files import c_support_files

    def get(name):
        b, pkg = built(name)
        root = Path(pkg.__path__[0])
        if not (root / "_cbackend.py").is_file():  # before build.py emits them itself
            for rel, data in c_support_files(b).items():
                (root / rel).write_bytes(data)
        return b, pkg, root

    return get


# ---- random inputs -----------------------------------------------------------------------
def spd(rng, d):
    a = rng.normal(size=(d, d))
    return a @ a.T + d * np.eye(d)


def random_gains(rng, cls, b, ctrl):
    """Full (non-diagonal) SPD matrix gains, a non-symmetric positive definite Kf, and a full
    Gamma (one random SPD block per link for Newton-Euler)."""
    n, m = b.spec.n, b.spec.m
    p = len(b.regressors.base1.columns) + len(b.regressors.base2.columns)
    skew = rng.normal(size=(n - m, n - m))
    if b.spec.gains.structure == "full":
        Kv, Kp, Kf = spd(rng, m), spd(rng, m), spd(rng, n - m) + 0.3 * (skew - skew.T)
    else:  # a diagonal build takes diagonal Kv, Kp, Kf only
        Kv, Kp, Kf = (rng.uniform(0.5, 5, k) for k in (m, m, n - m))
    g = {"kr": rng.uniform(0.5, 5), "sigma": rng.uniform(0.5, 5), "rho": rng.uniform(0.5, 5),
         "Kv": Kv, "Kp": Kp, "Kf": Kf,
         "Gamma": np.array([spd(rng, 10) for _ in range(n)]) if ctrl == "NewtonEulerController" else spd(rng, p)}
    names = inspect.signature(cls).parameters
    return {k: v for k, v in g.items() if k in names}


def state(rng, pkg, q2):
    """q near the constraint at q2, random rates and force."""
    model = pkg.model
    n, m = model.N_JOINTS, model.N_INDEPENDENT
    q = np.empty(n)
    q[list(model.INDEPENDENT)] = q2
    q[list(model.DEPENDENT)] = model.omega(q2)
    q += rng.normal(scale=1e-3, size=n)
    return q, rng.normal(size=n), rng.normal(scale=5, size=n - m)


def call(ctrl, *args):
    try:
        return ctrl.step(*args)
    except ArithmeticError as exc:
        return exc


def assert_same(a, b, what):
    if isinstance(b, Exception):
        assert isinstance(a, ArithmeticError), f"{what}: python raised {b!r}, C returned {a!r}"
        return
    assert not isinstance(a, Exception), f"{what}: C raised {a!r}"
    for x, y, label in zip(a, b, ("tau", "d/dt estimate")):
        assert np.shape(x) == np.shape(y)
        assert rel_err(x, y) <= 1e-12, f"{what}: {label} differs by {rel_err(x, y):.3g}"


@pytest.mark.parametrize("gains", ["default", "random"])
@pytest.mark.parametrize("name", examples(full=("planar3_full",)))
def test_c_equals_python(cbuilt, name, gains):
    b, pkg, _ = cbuilt(name)
    model = pkg.model
    rng = np.random.default_rng(7 if gains == "default" else 8)
    table = pkg.load_table()
    n_ticks = len(table.t)
    n, m = model.N_JOINTS, model.N_INDEPENDENT
    p = model.N_THETA1 + model.N_THETA2
    for cname in CONTROLLERS:
        cls = getattr(pkg, cname)
        for trial in range(2 if gains == "random" else 1):
            kw = random_gains(rng, cls, b, cname) if gains == "random" else {}
            py, c = cls(**kw, backend="python"), cls(**kw, backend="c")
            if gains == "random" and "Gamma" in inspect.signature(cls).parameters:
                assert not py.gamma_diagonal
            checked = 0
            for _ in range(15):
                k = int(rng.integers(0, n_ticks))
                t = k * model.DT
                q2d, dq2d, ddq2d, lam_d = model.desired(t)
                q, dq, lam = state(rng, pkg, q2d + rng.normal(scale=0.02, size=m))
                if cname == "TableController":
                    args = (k, q, dq, lam, rng.normal(scale=3, size=p))
                elif cname in ("LagrangeController", "ComputedTorqueController"):
                    args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(scale=3, size=p))
                else:  # random, non-physical per-link parameters
                    args = (q, dq, lam, q2d, dq2d, ddq2d, lam_d, rng.normal(scale=3, size=(n, 10)))
                want = call(py, *args)
                assert_same(call(c, *args), want, f"{name} {cname} {gains} k={k}")
                checked += not isinstance(want, Exception)
            assert checked >= 10, f"{name} {cname}: too few finite samples"


def test_table_tick_range_through_ctypes(cbuilt):
    b, pkg, _ = cbuilt("planar3")
    c = pkg.TableController(backend="c")
    n_ticks = len(pkg.load_table().t)
    q, dq, lam = state(np.random.default_rng(0), pkg, pkg.model.desired(0.0)[0])
    theta = np.zeros(pkg.model.N_THETA1 + pkg.model.N_THETA2)
    for k in (-1, n_ticks):
        with pytest.raises(Exception, match="outside the table"):
            c.step(k, q, dq, lam, theta)
    c.step(n_ticks - 1, q, dq, lam, theta)


# ---- the loader -------------------------------------------------------------------------
def test_library_is_cached_and_loaded_once(cbuilt):
    b, pkg, root = cbuilt("planar3")
    from importlib import import_module

    backend = import_module(pkg.__name__ + "._cbackend")
    lib = backend.library()
    assert backend.library() is lib
    path = backend.library_path()
    assert path.name == "libplanar3.so" and path.parent.parent == Path(os.environ["AHCGEN_CACHE"])
    assert len(path.parent.name) == 64
    # no temp files left (py-*: the extension module built beside it, test_c_extension.py)
    assert not [p for p in path.parent.iterdir() if p.name != path.name and not p.name.startswith("py-")]
    text = (root / "_cbackend.py").read_text()
    assert "ahcgen" not in [line.split()[1] for line in text.splitlines()
                            if line.startswith(("import ", "from "))]


def test_concurrent_first_compiles_are_safe(cbuilt, tmp_path):
    _, _, root = cbuilt("planar3")
    code = ("import importlib.util, sys\n"
            f"spec = importlib.util.spec_from_file_location('cb', {str(root / '_cbackend.py')!r})\n"
            "mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)\n"
            "lib = mod.library(); print(mod.library_path())\n")
    env = dict(os.environ, AHCGEN_CACHE=str(tmp_path / "cache"))
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(4)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    assert len({o[0] for o in outs}) == 1
    files = [p for p in (tmp_path / "cache").rglob("*") if p.is_file()]
    assert [p.name for p in files if not p.parent.name.startswith("py-")] == ["libplanar3.so"]
    assert len([p for p in files if p.parent.name.startswith("py-")]) <= 1  # the extension, once


def _backend_module(root, tmp_path, name):
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, root / "_cbackend.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_missing_compiler_is_a_clear_error(cbuilt, tmp_path, monkeypatch):
    _, _, root = cbuilt("planar3")
    mod = _backend_module(root, tmp_path, "cb_nocc")
    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(RuntimeError, match=r"\$CC"):
        mod.library()


def test_compile_failure_carries_the_compiler_stderr(cbuilt, tmp_path, monkeypatch):
    _, _, root = cbuilt("planar3")
    mod = _backend_module(root, tmp_path, "cb_bad")
    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path))
    monkeypatch.setenv("AHCGEN_CFLAGS", "-include no_such_header_ahcgen.h")
    with pytest.raises(RuntimeError, match="no_such_header_ahcgen"):
        mod.library()
    assert not [p for p in tmp_path.rglob("*") if p.is_file()]  # the temp file is removed


# ---- the C sources ------------------------------------------------------------------------
@pytest.mark.parametrize("name", SHIPPED)
def test_every_source_compiles_strict_c99(cbuilt, name, tmp_path):
    _, _, root = cbuilt(name)
    c = root / "c"
    for src in sorted(c.glob("*.c")):
        r = subprocess.run(["gcc", *STRICT, "-c", str(src), "-o", str(tmp_path / (src.stem + ".o"))],
                           capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}:\n{r.stderr}"
    for hdr in sorted(c.glob("*.h")):  # every header is self-contained
        r = subprocess.run(["gcc", *STRICT, "-fsyntax-only", "-x", "c", str(hdr)], capture_output=True, text=True)
        assert r.returncode == 0, f"{hdr.name}:\n{r.stderr}"


@pytest.mark.parametrize("name", examples())
def test_make_builds_and_runs_the_example(cbuilt, name, tmp_path):
    b, _, root = cbuilt(name)
    shutil.copytree(root / "c", tmp_path / "c")
    shutil.copy(root / "table.bin", tmp_path / "table.bin")
    env = {k: v for k, v in os.environ.items() if k not in ("CFLAGS", "CC", "MAKEFLAGS")}
    r = subprocess.run(["make", "-j2"], cwd=tmp_path / "c", capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "c" / f"lib{name}.a").is_file()
    r = subprocess.run(["./example"], cwd=tmp_path / "c", capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr
    for ctrl in b.controllers:
        assert f"{name} {ctrl}: ok" in r.stdout
    r = subprocess.run(["./example", str(tmp_path / "missing.bin")], cwd=tmp_path / "c",
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    if hasattr(os, "mkfifo"):  # a FIFO is refused at once, not waited on (the timeout would fire)
        os.mkfifo(tmp_path / "fifo.bin")
        r = subprocess.run(["./example", str(tmp_path / "fifo.bin")], cwd=tmp_path / "c",
                           capture_output=True, text=True, timeout=60)
        assert r.returncode != 0 and "fifo.bin" in r.stderr, r.stdout + r.stderr
    r = subprocess.run(["make", "clean"], cwd=tmp_path / "c", capture_output=True, text=True, env=env)
    assert r.returncode == 0 and not list((tmp_path / "c").glob("*.o"))
    assert not (tmp_path / "c" / "example").exists()


# ---- sanitizers ---------------------------------------------------------------------------
DRIVER_HEAD = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
%(includes)s

static unsigned long long lcg = 0x2545f4914f6cdd1dULL;
static double urand(void) /* uniform in [-1, 1) */
{
    lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(lcg >> 11) * (2.0 / 9007199254740992.0) - 1.0;
}
static double *vec(size_t n, const double *around, double scale)
{
    double *p = malloc(n * sizeof *p); /* exact size: ASan sees any overrun */
    size_t i;
    if (p == NULL) exit(3);
    for (i = 0; i < n; ++i) p[i] = (around ? around[i] : 0.0) + scale * urand();
    return p;
}
static int failures = 0;
#define EXPECT(cond, what) do { if (!(cond)) { fprintf(stderr, "FAIL %%s (line %%d)\n", what, __LINE__); ++failures; } } while (0)
"""


def _driver(b, ticks: int) -> str:
    from ahcgen.codegen.c_files import initial_state
    from ahcgen.codegen.controllers import c_context, c_prefix

    name, NAME = b.spec.name, b.spec.name.upper()
    st = initial_state(b)
    out = [DRIVER_HEAD % {"includes": "\n".join(f'#include "{c_prefix(b.spec, c)}.h"'
                                                for c in b.controllers.values())}]
    for key, v in st.items():
        if key == "theta":  # estimates are random
            continue
        out.append(f"static const double {key}0[{len(v)}] = {{{', '.join(repr(float(x)) for x in v)}}};")
    main = ["int main(int argc, char **argv)", "{",
            f"    {name}_table table;", "    size_t bytes = 0;", "    double *buffer;", "    long t;",
            "    if (argc < 2) return 2;",
            f"    EXPECT({name}_table_bytes(argv[1], &bytes) == {NAME}_OK, \"table_bytes\");",
            "    buffer = malloc(bytes);",
            f"    EXPECT({name}_table_load(argv[1], buffer, bytes, &table) == {NAME}_OK, \"table_load\");",
            "    if (failures) return 1;"]
    for c in b.controllers.values():
        ctx = c_context(b.spec, c, b.force)
        prefix, est = ctx["prefix"], ctx["estimate_name"]
        sizes = {p.name: p.size for p in c.kernel.inputs}
        ptrs = [s["name"] for s in ctx["step_args"] if s["pointer"] and s["name"] != "table"]
        around = {"theta": None, "m_hat": "m_hat0"}
        body = [f"    {{ /* {prefix} */",
                f"        {prefix}_gains g, g0;", "        int status, n_ok = 0, n_nonfinite = 0;",
                "        long k = 0;" if c.name == "table" else "        long k = 0; (void)k;",
                f"        {prefix}_gains_default(&g0);",
                f"        EXPECT({prefix}_gains_check(&g0) == {NAME}_OK, \"{prefix} default gains\");",
                f"        EXPECT({prefix}_gains_check(NULL) == {NAME}_ERR_NULL, \"{prefix} gains NULL\");",
                f"        for (t = 0; t < {ticks}; ++t) {{",
                f"            double *tau = malloc({b.spec.n} * sizeof(double));",
                f"            double *{est} = malloc({ctx['n_estimate']} * sizeof(double));"]
        for s in ptrs:
            ref = around.get(s, f"{s}0")
            scale = "3.0" if s in ("theta", "m_hat") else "0.05"
            body.append(f"            double *{s} = vec({sizes[s]}, {ref or 'NULL'}, {scale});")
        body += ["            size_t i;",
                 "            g = g0;",
                 "            if (t % 2) { /* random positive gains, full Gamma^-1 half of the time */"]
        for gdef in ctx["gains"]:
            if gdef.get("array", gdef["size"] > 1):
                body.append(f"                for (i = 0; i < {gdef['size']}; ++i) g.{gdef['name']}[i] = 0.1 * urand();")
                # a diagonal gain (gains.structure: diagonal) stores its diagonal only
                stride = 1 if gdef.get("diagonal") else gdef["dim"] + 1
                body.append(f"                for (i = 0; i < {gdef['dim']}; ++i) g.{gdef['name']}[i * {stride}] = 2.0 + urand();")
            else:
                body.append(f"                g.{gdef['name']} = 2.0 + urand();")
        body += [f"                for (i = 0; i < {ctx['gamma_storage']}; ++i) g.Gamma_inv[i] = 0.05 * urand();",
                 f"                for (i = 0; i < {ctx['n_estimate']}; ++i) g.Gamma_inv[(i / {ctx['gamma_blocks'][0]}) * {ctx['gamma_blocks'][0] ** 2} + (i % {ctx['gamma_blocks'][0]}) * {ctx['gamma_blocks'][0] + 1}] = 1.0 + urand();",
                 "                g.Gamma_diagonal = (t / 2) % 2;",
                 "            }"]
        if c.name == "table":
            body.append("            k = (long)((urand() + 1.0) * 0.5 * (double)table.n_ticks);")
            body.append("            if (k >= table.n_ticks) k = table.n_ticks - 1;")

        def step(**override):
            names = ["gains"] + [s["name"] for s in ctx["step_args"]] + ["tau", est]
            default = {"gains": "&g", "table": "&table"}
            return f"{prefix}_step({', '.join(override.get(x, default.get(x, x)) for x in names)})"

        body += [f"            status = {step()};",
                 f"            if (status == {NAME}_OK) ++n_ok;",
                 f"            else if (status == {NAME}_ERR_NONFINITE) ++n_nonfinite;",
                 f"            else EXPECT(0, \"{prefix} unexpected status\");",
                 "            if (t == 0) { /* NULL pointers, ticks outside the table */"]
        pointers = ["gains"] + [s["name"] for s in ctx["step_args"] if s["pointer"]] + ["tau", est]
        for x in pointers:
            body.append(f"                EXPECT({step(**{x: 'NULL'})} == {NAME}_ERR_NULL, \"{prefix} NULL {x}\");")
        if c.name == "table":
            for kk in ("-1L", "table.n_ticks"):
                body.append(f"                EXPECT({step(k=kk)} == {NAME}_ERR_TICK_RANGE, \"{prefix} k={kk}\");")
            body.append(f"                {{ {name}_table empty = table; empty.rows = NULL;")
            body.append(f"                  EXPECT({step(table='&empty', k='0L')} == {NAME}_ERR_NULL, \"{prefix} rows NULL\"); }}")
        body.append("            }")
        body += ["            free(tau);", f"            free({est});"] + [f"            free({s});" for s in ptrs]
        body += ["        }",
                 f"        printf(\"{prefix}: %d ok, %d non-finite\\n\", n_ok, n_nonfinite);",
                 f"        EXPECT(n_ok > {ticks} / 2, \"{prefix} mostly finite\");",
                 "    }"]
        main += body
    main += ["    free(buffer);", "    return failures != 0;", "}"]
    return "\n".join(out + main) + "\n"


@pytest.mark.slow
@pytest.mark.parametrize("name", SHIPPED)
def test_sanitizers_on_random_ticks(cbuilt, name, tmp_path):
    b, _, root = cbuilt(name)
    driver = tmp_path / "driver.c"
    driver.write_text(_driver(b, 10_000))
    sources = [str(p) for p in sorted((root / "c").glob("*.c")) if p.name != "main.c"]
    exe = tmp_path / "driver"
    r = subprocess.run(["gcc", "-std=c99", "-O0", "-g", "-Wall", "-Wextra", "-Werror", "-fno-omit-frame-pointer",
                        "-fsanitize=address,undefined", "-fno-sanitize-recover=all", f"-I{root / 'c'}",
                        str(driver), *sources, "-o", str(exe), "-lm"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-5000:]
    env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=99",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=98")
    r = subprocess.run([str(exe), str(root / "table.bin")], capture_output=True, text=True, env=env, timeout=300)
    assert r.returncode == 0, (r.stdout + r.stderr)[-5000:]
    assert "runtime error" not in r.stderr and "Sanitizer" not in r.stderr, r.stderr[-5000:]
    assert r.stdout.count(" ok, ") == len(b.controllers), r.stdout


def test_a_package_rebuilt_in_place_is_imported_afresh(built, tmp_path):
    """A package directory rewritten by another build (here the integral force law over the
    paper law's files) loads as a new module, and the module imported before refuses to
    compile the new C sources behind its old Python code (both used to happen: the old
    module came back from ahcgen.load and compiled the integral law's extension)."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import with_force_law

    b, _ = built("planar3_wall")
    out = tmp_path / "planar3_wall"
    write_atomically(b.files, out)
    paper = load(out)
    assert load(out) is paper  # unchanged: the module already imported
    write_atomically(build(with_force_law(b.spec, "integral"), lambda _m: None).files, out)
    integral = load(out)
    assert integral is not paper
    assert "z" in inspect.signature(integral.LagrangeController.step).parameters
    assert "z" not in inspect.signature(paper.LagrangeController.step).parameters
    integral.LagrangeController(backend="c")  # the new sources compile
    with pytest.raises(RuntimeError, match="changed after this package was imported"):
        paper.LagrangeController(backend="c")
