"""The CPython extension module _<name>_ext (pyext/<name>_pyext.c, docs/performance.md "The
Python call"): backend="c" step() through it equals step() through ctypes bit for bit (the
same compiled <prefix>_step) and the Python backend to rounding, for every controller of
planar3, ur6 and the Panda, with the paper's force law and the integral one (z / dz,
docs/theory.md section 9.6); other inputs (lists, row/column vectors, other dtypes,
strided arrays) give the same results and bad ones the same errors as the ctypes path;
C status codes raise as before; AHCGEN_C_EXTENSION=0 and missing Python headers fall back
to ctypes."""
from __future__ import annotations

import array
import importlib
import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

from helpers import ALL_EXAMPLES, cli_env, package_builder, rel_err

from ahcgen.codegen.c_files import initial_state

CONTROLLERS = ("LagrangeController", "TableController", "NewtonEulerController", "ComputedTorqueController")


@pytest.fixture(scope="module")
def cache(session_cache, monkeypatch_module):
    """The session's $AHCGEN_CACHE (conftest.py; keyed by content, so the extension found
    there is the one of these sources), the extension enabled."""
    monkeypatch_module.delenv("AHCGEN_C_EXTENSION", raising=False)
    return session_cache


@pytest.fixture(scope="module")
def robot(tmp_path_factory, cache):
    """name or name + "_integral" -> (Build, package), built once per module."""
    return package_builder(tmp_path_factory.mktemp("ext_pkgs"), ALL_EXAMPLES)


def controllers(pkg, cls_name, monkeypatch):
    """(through the extension, through ctypes, Python backend) controllers of cls_name."""
    cls = getattr(pkg, cls_name)
    ext = cls(backend="c")
    assert ext._ext is not None, pkg._cbackend.extension_error()  # Python's headers are here
    with monkeypatch.context() as mp:
        mp.setenv("AHCGEN_C_EXTENSION", "0")
        plain = cls(backend="c")
    assert plain._ext is None
    return ext, plain, cls(backend="python")


def states(b, pkg, cls_name, count, seed):
    """count argument tuples of step(): small perturbations of the state on the desired
    trajectory at t = 0 (initial_state), so that every model function is defined."""
    rng = np.random.default_rng(seed)
    st = initial_state(b)
    md = pkg.model
    n, nd = md.N_JOINTS, md.N_JOINTS - md.N_INDEPENDENT
    integral = "Ki" in md.DEFAULT_GAINS
    out = []
    for _ in range(count):
        q = st["q"] + 0.01 * rng.standard_normal(n)
        dq = st["dq"] + 0.1 * rng.standard_normal(n)
        lam = st["lam"] + rng.standard_normal(nd)
        z = [0.05 * rng.standard_normal(nd)] if integral else []
        if cls_name == "TableController":
            theta = st["theta"] * (1 + 0.1 * rng.standard_normal(st["theta"].size))
            out.append((int(rng.integers(0, 200)), q, dq, lam, theta, *z))
            continue
        if cls_name == "NewtonEulerController":
            est = (st["m_hat"] * (1 + 0.1 * rng.standard_normal(st["m_hat"].size))).reshape(n, -1)
        else:
            est = st["theta"] * (1 + 0.1 * rng.standard_normal(st["theta"].size))
        out.append((q, dq, lam, st["q2d"], st["dq2d"], st["ddq2d"] + rng.standard_normal(md.N_INDEPENDENT),
                    st["lam_d"], est, *z))
    return out


class Raised(tuple):
    """(exception type, message) of a call that raised."""


def outcome(fn, *args, **kwargs):
    """fn(*args)'s result, or Raised((exception type, message))."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 -- the point is to compare them
        return Raised((type(exc), str(exc)))


#: ur6's and the Panda's packages (two force laws each) take long to build and compile: slow
KEYS = ["planar3", "planar3_integral",
        *(pytest.param(k, marks=pytest.mark.slow) for k in ("ur6", "panda", "ur6_integral", "panda_integral"))]


@pytest.mark.parametrize("key", KEYS)
@pytest.mark.parametrize("cls_name", CONTROLLERS)
def test_extension_equals_ctypes_equals_python(robot, key, cls_name, monkeypatch):
    b, pkg = robot(key)
    ext, plain, py = controllers(pkg, cls_name, monkeypatch)
    integral = key.endswith("_integral")
    for args in states(b, pkg, cls_name, 5, seed=len(key)):
        a, c, p = ext.step(*args), plain.step(*args), py.step(*args)
        assert type(a) is tuple and len(a) == len(c) == len(p) == (3 if integral else 2)
        for x, y, z in zip(a, c, p):
            assert type(x) is np.ndarray and x.dtype == np.float64 and x.shape == y.shape == z.shape
            assert x.flags.c_contiguous and x.flags.writeable and x.flags.owndata
            assert np.array_equal(x, y), f"{key} {cls_name}: extension and ctypes differ"  # the same C
            assert rel_err(x, z) <= 1e-12, f"{key} {cls_name}: C and Python differ by {rel_err(x, z):.3g}"
    # fresh arrays on every call: the next step does not overwrite the last one's results
    first = ext.step(*args)
    kept = [x.copy() for x in first]
    ext.step(*states(b, pkg, cls_name, 1, seed=99)[0])
    assert all(np.array_equal(x, y) for x, y in zip(first, kept))


def variants(args):
    """Inputs that are not exact float64 arrays but that step() accepts, with what they
    stand for: lists, row and column vectors, int/float32 dtypes, strided views, Fortran
    order, array.array and memoryview buffers (read by the extension's buffer path)."""
    out = []
    for i, a in enumerate(args):
        if not isinstance(a, np.ndarray):
            continue
        def put(v, i=i):
            return args[:i] + (v,) + args[i + 1:]
        out.append(put(a.tolist()))
        out.append(put(np.repeat(a, 2, axis=-1)[..., ::2]))  # strided: same values, not contiguous
        out.append(put(memoryview(a)))
        if a.ndim == 1:
            out.append(put(a.reshape(1, -1)))
            out.append(put(a.reshape(-1, 1)))
            out.append(put(array.array("d", a)))
            out.append(put(a.astype(np.float32)))
            out.append(put(np.round(a).astype(np.int64)))
            out.append(put(a.astype(">f8")))  # non-native byte order
        else:
            out.append(put(np.asfortranarray(a)))
    return out


@pytest.mark.parametrize("cls_name", CONTROLLERS)
def test_other_inputs_give_the_same_results(robot, cls_name, monkeypatch):
    b, pkg = robot("planar3")
    ext, plain, _ = controllers(pkg, cls_name, monkeypatch)
    args = states(b, pkg, cls_name, 1, seed=5)[0]
    for v in variants(args):
        a, c = outcome(ext.step, *v), outcome(plain.step, *v)
        assert type(a) is tuple and type(c) is tuple, (a, c)
        for x, y in zip(a, c):
            assert np.array_equal(x, y)
    if cls_name == "TableController":  # a numpy integer tick is a tick
        assert all(np.array_equal(x, y) for x, y in zip(ext.step(np.int64(args[0]), *args[1:]), ext.step(*args)))


def bad_inputs(args):
    """Arguments step() refuses: wrong sizes, a transposed matrix, 0-d, strings, None, a
    ragged list, and (the table) a fractional tick."""
    out = []
    for i, a in enumerate(args):
        def put(v, i=i):
            return args[:i] + (v,) + args[i + 1:]
        if isinstance(a, np.ndarray):
            out += [put(a.reshape(-1)[:-1]), put(np.append(a.reshape(-1), 1.0)), put(np.float64(1.0)),
                    put(np.array(["x"] * a.size).reshape(a.shape)), put(None), put([[1.0, 2.0], [3.0]])]
            if a.ndim == 2:
                out += [put(a.T.copy()), put(a.reshape(-1))]
            else:
                out += [put(np.stack([a, a]))]
        else:  # the table's tick
            out += [put(1.5), put("3"), put(None), put(10 ** 30)]
    return out


@pytest.mark.parametrize("cls_name", CONTROLLERS)
def test_bad_inputs_give_the_same_errors(robot, cls_name, monkeypatch):
    b, pkg = robot("planar3")
    ext, plain, py = controllers(pkg, cls_name, monkeypatch)
    args = states(b, pkg, cls_name, 1, seed=6)[0]
    refused = 0
    for v in bad_inputs(args):
        if type(outcome(py.step, *v)) is not Raised:
            continue  # e.g. a scalar for a 1-entry lam is a fine lam
        refused += 1
        a, c = outcome(ext.step, *v), outcome(plain.step, *v)
        assert type(a) is Raised and a == c, (v, a, c)
    assert refused >= 5 * len(args)


def test_status_errors_propagate(robot, monkeypatch):
    """A non-finite input and a tick outside the table raise exactly as through ctypes and
    as the Python backend: the input named, an ArithmeticError as the C status was."""
    b, pkg = robot("planar3")
    for cls_name in CONTROLLERS:
        ext, plain, py = controllers(pkg, cls_name, monkeypatch)
        args = list(states(b, pkg, cls_name, 1, seed=7)[0])
        args[2] = args[2].copy()
        args[2][0] = np.nan  # lam (dq for the table's step)
        a, c, p = outcome(ext.step, *args), outcome(plain.step, *args), outcome(py.step, *args)
        assert type(a) is Raised and a == c == p and issubclass(a[0], ArithmeticError), (a, c, p)
        assert a[0].__name__ == "NonFiniteInputError" and " is not finite: " in a[1], a
        args[2][0] = np.inf
        assert outcome(ext.step, *args) == outcome(plain.step, *args) == outcome(py.step, *args)
    ext, plain, _ = controllers(pkg, "TableController", monkeypatch)
    args = states(b, pkg, "TableController", 1, seed=8)[0]
    for k in (-1, ext.table.n_ticks, ext.table.n_ticks + 10):
        a, c = outcome(ext.step, k, *args[1:]), outcome(plain.step, k, *args[1:])
        assert type(a) is Raised and a == c and issubclass(a[0], IndexError) and "outside the table" in a[1], (a, c)


def test_two_builds_of_one_robot_keep_their_own_extension(robot, tmp_path, monkeypatch):
    """Two builds of planar3 (the paper's force law and the integral one) and a copy of each
    in another folder, loaded in one process in the order paper, integral, paper copy,
    integral copy: each package's step runs its own build's C.  Under the plain module name
    _planar3_ext the paper copy was handed the integral build's module (CPython re-imports
    an extension file it has seen by refilling sys.modules[name], the other build's module
    by then), whose lagrange() takes z: "lagrange() takes 10 arguments (9 given)"."""
    import shutil

    from ahcgen import load

    dirs = {}
    for key in ("planar3", "planar3_integral"):
        _, pkg = robot(key)
        src = pkg.__path__[0]
        copy = tmp_path / key / "planar3"
        shutil.copytree(src, copy)
        dirs[key] = (src, copy)
    order = [dirs["planar3"][0], dirs["planar3_integral"][0], dirs["planar3"][1], dirs["planar3_integral"][1]]
    loaded = [load(d) for d in order]
    exts = [p._cbackend.extension() for p in loaded]
    assert exts[0] is exts[2] and exts[1] is exts[3] and exts[0] is not exts[1]  # one module per file
    for d, pkg in zip(order, loaded):
        integral = "Ki" in pkg.model.DEFAULT_GAINS
        b, _ = robot("planar3_integral" if integral else "planar3")
        for cls_name in ("LagrangeController", "TableController"):
            ext, _, py = controllers(pkg, cls_name, monkeypatch)
            for args in states(b, pkg, cls_name, 2, seed=11):
                got, want = ext.step(*args), py.step(*args)
                assert len(got) == len(want) == (3 if integral else 2), (d, cls_name)
                assert all(rel_err(g, w) < 1e-12 for g, w in zip(got, want)), (d, cls_name)
        # a C status still raises the wrapper's own error through each package's module
        c = pkg.LagrangeController(backend="c")
        args = list(states(b, pkg, "LagrangeController", 1, seed=12)[0])
        args[2] = np.full_like(args[2], np.nan)
        with pytest.raises(ArithmeticError, match="is not finite"):
            c.step(*args)


def test_gains_are_checked_as_before(robot, monkeypatch):
    """The constructor refuses bad gains on both C paths alike (before any C call)."""
    _, pkg = robot("planar3")
    for bad in (dict(kr=-1.0), dict(Kv=[1.0, -2.0]), dict(Gamma=0.0)):
        with monkeypatch.context() as mp:
            errors = [outcome(pkg.LagrangeController, **bad, backend=bk) for bk in ("c", "python")]
            mp.setenv("AHCGEN_C_EXTENSION", "0")
            errors.append(outcome(pkg.LagrangeController, **bad, backend="c"))
        assert type(errors[0]) is Raised and errors[0][0] is ValueError and errors[0] == errors[1] == errors[2], errors


def test_extension_functions_check_their_arguments(robot, monkeypatch):
    """Called directly (not the public API): wrong argument count and wrong gains bytes are
    TypeErrors, not a crash."""
    b, pkg = robot("planar3")
    ext, _, _ = controllers(pkg, "LagrangeController", monkeypatch)
    args = states(b, pkg, "LagrangeController", 1, seed=9)[0]
    with pytest.raises(TypeError, match="takes 9 arguments"):
        ext._ext(ext._cgbytes, *args[:-1])
    with pytest.raises(TypeError, match="gains must be the"):
        ext._ext(ext._cgbytes[:-8], *args)
    with pytest.raises(TypeError, match="gains must be the"):
        ext._ext(bytearray(ext._cgbytes), *args)
    assert np.array_equal(ext._ext(ext._cgbytes, *args)[0], ext.step(*args)[0])


def test_fallback_without_the_extension(robot, monkeypatch):
    """AHCGEN_C_EXTENSION=0, or no Python.h: extension() is None, step() goes through ctypes."""
    b, pkg = robot("planar3")
    backend = pkg._cbackend
    args = states(b, pkg, "LagrangeController", 1, seed=10)[0]
    want = pkg.LagrangeController(backend="python").step(*args)
    monkeypatch.setenv("AHCGEN_C_EXTENSION", "0")
    assert backend.extension() is None and not backend.extension_enabled()
    monkeypatch.delenv("AHCGEN_C_EXTENSION")
    assert backend.extension() is not None
    monkeypatch.setattr(backend, "python_include", lambda: None)  # as where the headers are missing
    assert backend.extension() is None
    ctrl = pkg.LagrangeController(backend="c")
    assert ctrl._ext is None
    for x, y in zip(ctrl.step(*args), want):
        assert rel_err(x, y) <= 1e-12


def test_a_failed_extension_build_warns_once_and_falls_back(robot, monkeypatch):
    """A compiler error (here: extension_path raising as _compile does) gives one
    RuntimeWarning naming the cause and AHCGEN_C_EXTENSION, then ctypes, silently."""
    b, pkg = robot("planar3")
    backend = importlib.reload(pkg._cbackend)  # a fresh process's view: nothing loaded yet

    def broken():
        raise RuntimeError("gcc failed on _planar3_ext.c\nsecond line")

    monkeypatch.setattr(backend, "extension_path", broken)
    with pytest.warns(RuntimeWarning, match=r"planar3: the C extension .*gcc failed on _planar3_ext\.c; "
                                            r"set AHCGEN_C_EXTENSION=0") as record:
        assert backend.extension() is None
    assert len(record) == 1 and "second line" not in str(record[0].message)
    assert backend.extension_error().startswith("gcc failed")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the second lookup says nothing
        assert backend.extension() is None
    importlib.reload(backend)  # leave a working backend for the tests after this one


def test_extension_is_cached_beside_the_library(robot, cache):
    """Built once into the library's cache directory (atomic rename: no temporary left),
    loaded by importlib; a second lookup compiles nothing."""
    _, pkg = robot("planar3")
    backend = pkg._cbackend
    path = backend.extension_path()
    lib = backend.library_path()
    assert path.is_file() and path.parent.parent == lib.parent and lib.parent.parent == cache
    assert path.name.startswith("_planar3_ext.") and path.parent.name.startswith("py-")
    assert not [p for p in lib.parent.rglob(".build.*")]
    stamp = path.stat().st_mtime_ns
    fresh = importlib.reload(backend)  # a new process's view: the cache, not the compiler
    assert fresh.extension_path() == path and path.stat().st_mtime_ns == stamp
    mod = fresh.extension()
    # imported under a name unique to its file, whose last part is the module's own
    assert mod.__name__.endswith("._planar3_ext") and mod.__name__.startswith("_ahcgen_ext_")
    assert mod.__file__ == str(path)
    assert {"lagrange", "table", "newton_euler", "computed_torque", "Status"} <= set(dir(mod))


def test_concurrent_first_builds_are_safe(robot, tmp_path):
    """Processes that build the library and the extension at the same time into one empty
    cache all load the same extension file; no temporary is left."""
    import os
    import subprocess
    import sys

    _, pkg = robot("planar3")
    source = os.path.join(pkg.__path__[0], "_cbackend.py")
    code = ("import importlib.util\n"
            f"spec = importlib.util.spec_from_file_location('cb', {source!r})\n"
            "mod = importlib.util.module_from_spec(spec); spec.loader.exec_module(mod)\n"
            "ext = mod.extension(); print(ext.__file__ if ext else mod.extension_error())\n")
    env = dict(os.environ, AHCGEN_CACHE=str(tmp_path / "cache"))
    env.pop("AHCGEN_C_EXTENSION", None)
    procs = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    paths = {o[0].strip() for o in outs}
    assert len(paths) == 1 and paths.pop().endswith(".so")
    files = sorted(p.name for p in (tmp_path / "cache").rglob("*") if p.is_file())
    assert len(files) == 2 and files[1] == "libplanar3.so" and files[0].startswith("_planar3_ext."), files


@pytest.mark.slow  # a child process compiling two packages: seconds
def test_two_builds_in_one_global_symbol_scope_call_their_own_c(robot, tmp_path):
    """With the extensions loaded RTLD_GLOBAL (sys.setdlopenflags, as some embedding
    programs do), the paper-law and the integral-law builds of planar3 define the same C
    symbols (planar3_lagrange_step, ...); each extension must still call its own C, which
    the links' -Bsymbolic makes them do (without it the integral build's extension called
    the paper build's step, loaded first).  Run in a child process: the flag is per process."""
    packages = {key: robot(key) for key in ("planar3", "planar3_integral")}
    cases = []
    for key, (b, pkg) in packages.items():
        args = states(b, pkg, "LagrangeController", 2, seed=21)
        cases.append({"dir": pkg.__path__[0], "args": [[np.asarray(a).tolist() for a in s] for s in args]})
    script = tmp_path / "global_scope.py"
    script.write_text(CHILD)
    (tmp_path / "cases.json").write_text(json.dumps(cases))
    proc = subprocess.run([sys.executable, str(script), str(tmp_path / "cases.json")], capture_output=True,
                          text=True, timeout=600, env=cli_env())
    assert proc.returncode == 0, proc.stderr[-3000:]
    worst = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(worst) == 2 and all(w < 1e-12 for w in worst), worst


CHILD = r"""
import json, os, sys
import numpy as np
sys.setdlopenflags(os.RTLD_GLOBAL | os.RTLD_NOW)
from ahcgen import load
cases = json.load(open(sys.argv[1]))
pkgs = [load(c["dir"]) for c in cases]  # both extensions loaded before either is called
worst = []
for c, pkg in zip(cases, pkgs):
    assert pkg._cbackend.extension(), pkg._cbackend._EXTENSION_ERROR
    ext, py = pkg.LagrangeController(backend="c"), pkg.LagrangeController(backend="python")
    err = 0.0
    for s in c["args"]:
        args = [np.asarray(a) if isinstance(a, list) else a for a in s]
        got, want = ext.step(*args), py.step(*args)
        assert len(got) == len(want), (len(got), len(want))
        for g, w in zip(got, want):
            g, w = np.asarray(g, float), np.asarray(w, float)
            err = max(err, float(np.max(np.abs(g - w)) / max(1.0, float(np.max(np.abs(w))))))
    worst.append(err)
print(json.dumps(worst))
"""
