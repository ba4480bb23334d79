# copied verbatim by ahcgen from ahcgen/package_runtime/_cbackend.py into every generated package; do not edit
"""C backend of a generated package: compile the generated C once, cache it, load it with
ctypes.  What varies per robot (NAME, SOURCES) is read from the generated ``_build_info.py``.

    from ._cbackend import library
    lib = library()          # ctypes.CDLL of lib<NAME>.so

The shared library is built from every c/*.c of this package except the example main.c
(one compiler process per source, in parallel, then one link),
with ``$CC`` (default ``gcc``) ``-std=c99 -O2 -fPIC -shared`` plus the flags in
``$AHCGEN_CFLAGS``, linked on ELF systems with ``-Wl,-Bsymbolic`` (a library's calls to its
own functions bind to its own definitions, even when another build of the same robot,
with the same symbol names, was loaded into the process's global scope first), and
cached in ``$AHCGEN_CACHE`` (default ``~/.cache/ahcgen``) under
``<sha256 of the sources, compiler and flags>/lib<NAME>.so``.  The compiler writes to a
temporary name in that directory which is then renamed into place, so concurrent processes
are safe; each process loads the library once.

    from ._cbackend import extension
    ext = extension()        # the module _<NAME>_ext, or None

The CPython extension module ``_<NAME>_ext`` (pyext/<NAME>_pyext.c: one function per
controller calling ``<prefix>_step`` directly, no ctypes) is built the same way into the
same cache directory from the same object files plus its own source, compiled with
Python's and numpy's include directories; it is cached under
``<that digest>/py-<sha256 of its source, Python's ABI and numpy's version>/``.  It is
built only where Python's headers exist (``Python.h`` in sysconfig's include path) and
not at all when ``$AHCGEN_C_EXTENSION`` is ``0``: then ``extension()`` is None and the
controllers call the library through ctypes.  A failure to build or load it also gives None
(the ctypes path works the same, only slower); ``extension_error()`` says why.
Standard library only here (numpy only for the extension's include directory).
"""
import ctypes
import hashlib
import importlib.machinery
import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import threading
import warnings
from pathlib import Path


def _read_build_info():
    """NAME (the robot's) and SOURCES (the C sources of its library) from _build_info.py
    beside this file: imported from the package, or, with this file loaded on its own
    (importlib's spec_from_file_location, as the tests do), read from the file."""
    try:
        from ._build_info import NAME, SOURCES
    except ImportError:  # no parent package
        path = Path(__file__).resolve().parent / "_build_info.py"
        spec = importlib.util.spec_from_file_location("_ahcgen_build_info", str(path))
        info = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(info)
        NAME, SOURCES = info.NAME, info.SOURCES
    return NAME, tuple(SOURCES)


NAME, SOURCES = _read_build_info()

BASE_FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
LIBS = ("-lm",)
#: the links' own flags: on ELF, -Bsymbolic binds a library's and an extension's calls to
#: their own definitions (two builds of one robot define the same extern symbols, and a
#: process that loads extensions RTLD_GLOBAL, sys.setdlopenflags, would otherwise bind the
#: second build's calls to the first's functions)
LINK_FLAGS = ("-Wl,-Bsymbolic",) if sys.platform.startswith(("linux", "freebsd")) else ()

_HERE = Path(__file__).resolve().parent
_LOCK = threading.Lock()
_LIBRARY = None
_EXTENSION = None  # the module, False once it failed or is disabled
_EXTENSION_ERROR = ""
#: the extension's source (not in c/: it needs Python's headers, c/Makefile and plain C99 builds do not)
EXT_SOURCE = "pyext/%s_pyext.c" % NAME
EXT_MODULE = "_%s_ext" % NAME
#: the extension's static helpers, included by its source
EXT_HEADER = "pyext/ahc_pyext.h"


def _manifest_sources():
    """{relative path: sha256} of the C and extension sources, from manifest.json as it was
    when this package was imported (None without one)."""
    try:
        import json

        files = json.loads((_HERE / "manifest.json").read_text()).get("files", {})
    except (OSError, ValueError, AttributeError):
        return None
    return {rel: digest for rel, digest in files.items() if rel.startswith(("c/", "pyext/"))}


#: the sources this package's Python code was generated with: a package rebuilt in place
#: after this import (another robot.yaml, another force law) is refused, not compiled
#: behind Python code of the old one
_PINNED = _manifest_sources()


def _source_bytes(rel):
    """The bytes of source REL (e.g. ``c/x.c``), checked against the pinned manifest."""
    data = (_HERE / rel).read_bytes()
    if _PINNED is not None and _PINNED.get(rel) not in (None, hashlib.sha256(data).hexdigest()):
        raise RuntimeError("%s: %s changed after this package was imported (rebuilt in place?); "
                           "import the package again (ahcgen.load) to use the new build" % (_HERE, rel))
    return data


def compiler():
    """The compiler command from $CC (default gcc), split like a shell would."""
    cc = shlex.split(os.environ.get("CC", "") or "gcc")
    if not cc or shutil.which(cc[0]) is None:
        raise RuntimeError("C compiler %r not found: install gcc or set $CC to a C99 compiler "
                           "(the C backend of %s needs one)" % (os.environ.get("CC", "") or "gcc", NAME))
    return cc


def flags():
    """Compiler flags: the fixed ones, then $AHCGEN_CFLAGS."""
    return list(BASE_FLAGS) + shlex.split(os.environ.get("AHCGEN_CFLAGS", ""))


def cache_root():
    root = os.environ.get("AHCGEN_CACHE", "")
    return Path(root).expanduser() if root else Path.home() / ".cache" / "ahcgen"


def _compiler_identity(cc):
    """First line of `cc --version`, so that another compiler behind the same name rebuilds."""
    try:
        out = subprocess.run(cc + ["--version"], capture_output=True, text=True, timeout=60)
        return out.stdout.splitlines()[0] if out.stdout else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def _digest(cc, cflags):
    h = hashlib.sha256()
    for path in sorted((_HERE / "c").glob("*.[ch]")):
        if path.name == "main.c":
            continue
        data = _source_bytes("c/" + path.name)
        h.update(b"file\0%s\0%d\0" % (path.name.encode(), len(data)))
        h.update(data)
    h.update(b"cc\0" + "\0".join(cc).encode() + b"\0" + _compiler_identity(cc).encode())
    h.update(b"\0flags\0" + "\0".join(cflags + list(LINK_FLAGS) + list(LIBS)).encode())
    return h.hexdigest()


def _run_all(commands, cc):
    """Run the compiler commands, at most os.cpu_count() at a time; RuntimeError with the
    compiler's stderr on the first failure."""
    try:
        width = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        width = os.cpu_count() or 1
    pending, running = list(commands), []
    failure = None
    while pending or running:
        while pending and len(running) < width and failure is None:
            cmd = pending.pop(0)
            try:
                proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            except OSError as exc:
                failure = "cannot run the C compiler %r ($CC): %s" % (cc[0], exc)
                break
            running.append((cmd, proc))
        if not running:
            break
        cmd, proc = running.pop(0)
        out, err = proc.communicate()
        if proc.returncode != 0 and failure is None:
            failure = ("compiling the C backend of %s failed (exit %d):\n$ %s\n%s"
                       % (NAME, proc.returncode, " ".join(shlex.quote(c) for c in cmd), (err or out).strip()))
    if failure is not None:
        raise RuntimeError(failure)


def _compile_flags(cflags):
    """The flags of one compile (-c): the link's without -shared."""
    return [f for f in cflags if f != "-shared"]


def _cache_dir(cc, cflags):
    """The cache directory of the library (and its extension) built by CC with CFLAGS."""
    return cache_root() / _digest(cc, cflags)


def _objects(cc, cflags, work):
    """Compile every library source into WORK (one compiler per source, in parallel: the big
    kernels take seconds each); their paths, in SOURCES' order."""
    compile_flags = _compile_flags(cflags)
    objects = [os.path.join(work, "%d.o" % i) for i in range(len(SOURCES))]
    jobs = [cc + compile_flags + ["-c", str(_HERE / "c" / s), "-o", o] for s, o in zip(SOURCES, objects)]
    _run_all(sorted(jobs, key=lambda cmd: -os.path.getsize(cmd[-3])), cc)  # biggest first
    return objects


def library_path():
    """Path of the compiled shared library, compiling it first if it is not cached yet."""
    cc, cflags = compiler(), flags()
    target_dir = _cache_dir(cc, cflags)
    target = target_dir / ("lib%s.so" % NAME)
    if target.is_file():
        try:
            os.utime(str(target_dir))  # its last use: `ahcgen cache prune` evicts the least recent
        except OSError:
            pass
        return target
    target_dir.mkdir(parents=True, exist_ok=True)
    work = tempfile.mkdtemp(prefix=".build.", dir=str(target_dir))
    try:
        tmp = os.path.join(work, "lib%s.so" % NAME)
        objects = _objects(cc, cflags, work)
        _run_all([cc + cflags + objects + ["-o", tmp] + list(LINK_FLAGS) + list(LIBS)], cc)
        if extension_enabled():  # the extension from the same objects, while they are here
            try:
                ext = _extension_target(target_dir)
                if not ext.is_file():
                    _link_extension(cc, cflags, work, objects, ext)
            except (RuntimeError, OSError):
                pass  # extension() retries and keeps the reason; the library stands alone
        os.replace(tmp, target)  # atomic: a concurrent process sees no file or a whole one
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def library():
    """The shared library of this package as a ctypes.CDLL, compiled and loaded once per process."""
    global _LIBRARY
    with _LOCK:
        if _LIBRARY is None:
            _LIBRARY = ctypes.CDLL(str(library_path()))
        return _LIBRARY


# ---- the CPython extension module (docs/performance.md, "The Python call") ---------------
def python_include():
    """Python's include directory if it has Python.h, else None."""
    include = sysconfig.get_paths().get("include") or ""
    return include if include and os.path.isfile(os.path.join(include, "Python.h")) else None


def extension_enabled():
    """Whether to build and use the extension: $AHCGEN_C_EXTENSION is not 0, Python's
    headers and numpy's are there."""
    if os.environ.get("AHCGEN_C_EXTENSION", "").strip() == "0" or python_include() is None:
        return False
    return _numpy_include() is not None


def _numpy_include():
    try:
        import numpy
    except ImportError:
        return None
    include = numpy.get_include()
    return include if os.path.isfile(os.path.join(include, "numpy", "arrayobject.h")) else None


def _extension_target(target_dir):
    """<library's cache dir>/py-<digest>/_<NAME>_ext<EXT_SUFFIX>: the digest covers the
    extension's source and its header, Python's version, ABI and include directory, numpy's version and
    include directory (the library's digest covers the rest)."""
    import numpy

    h = hashlib.sha256()
    for rel in (EXT_SOURCE, EXT_HEADER):
        data = _source_bytes(rel)
        h.update(b"ext\0%d\0" % len(data) + data)
    for part in (sysconfig.get_config_var("EXT_SUFFIX") or ".so", sysconfig.get_config_var("SOABI") or "",
                 python_include(), numpy.__version__, _numpy_include()):
        h.update(b"\0" + str(part).encode())
    suffix = sysconfig.get_config_var("EXT_SUFFIX") or ".so"
    return Path(target_dir) / ("py-" + h.hexdigest()[:32]) / (EXT_MODULE + suffix)


def _link_extension(cc, cflags, work, objects, target):
    """Compile the extension's source and link it with the library's OBJECTS into TARGET
    (a temporary name in its directory, then an atomic rename)."""
    compile_flags = _compile_flags(cflags)
    obj = os.path.join(work, "pyext.o")
    _run_all([cc + compile_flags + ["-I" + python_include(), "-I" + _numpy_include(), "-I" + str(_HERE / "c"),
                                    "-c", str(_HERE / EXT_SOURCE), "-o", obj]], cc)
    tmp = os.path.join(work, EXT_MODULE + ".so")
    _run_all([cc + cflags + objects + [obj, "-o", tmp] + list(LINK_FLAGS) + list(LIBS)], cc)
    target.parent.mkdir(parents=True, exist_ok=True)
    os.replace(tmp, target)  # atomic, as the library


def extension_path():
    """Path of the compiled extension module, building it (and the library) if not cached
    yet.  Call it only where extension_enabled()."""
    library_path()  # builds both when neither is cached
    cc, cflags = compiler(), flags()
    target_dir = _cache_dir(cc, cflags)
    target = _extension_target(target_dir)
    if target.is_file():
        return target
    work = tempfile.mkdtemp(prefix=".build.", dir=str(target_dir))
    try:
        _link_extension(cc, cflags, work, _objects(cc, cflags, work), target)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return target


def _extension_name(path):
    """The import name of the extension file PATH: ``_ahcgen_ext_<digest of PATH>._<NAME>_ext``.
    Its last part is the module's own name (Python calls PyInit__<NAME>_ext); the rest is
    unique to the file.  Under the plain name _<NAME>_ext, two builds of one robot (another
    force law, say) would share one module object: CPython re-imports a single-phase
    extension it has seen from the same file by refilling sys.modules[name], which may
    be the other build's module, and hands that back (tests/test_c_extension.py)."""
    return "_ahcgen_ext_%s.%s" % (hashlib.sha256(str(path).encode()).hexdigest()[:16], EXT_MODULE)


def _import_extension(path):
    """The extension module of file PATH, imported once per process and file: packages
    whose extension is the same file (copies of one build) share its module."""
    name = _extension_name(path)
    module = sys.modules.get(name)
    if module is None:
        loader = importlib.machinery.ExtensionFileLoader(name, str(path))
        spec = importlib.util.spec_from_file_location(name, str(path), loader=loader)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        sys.modules[name] = module
    return module


def extension():
    """The extension module _<NAME>_ext, built and loaded once per process; None where it
    is disabled ($AHCGEN_C_EXTENSION=0), Python's headers are missing, or it failed to build
    or load (extension_error() then says why, and a RuntimeWarning said so once)."""
    global _EXTENSION, _EXTENSION_ERROR
    if not extension_enabled():  # read each time: a controller made after setting it obeys
        return None
    with _LOCK:
        if _EXTENSION is None:
            _EXTENSION = False
            try:
                _EXTENSION = _import_extension(extension_path())
            except (RuntimeError, OSError, ImportError) as exc:
                _EXTENSION_ERROR = str(exc)
                # said once per process: the controllers still work, through ctypes
                warnings.warn("%s: the C extension module could not be built or loaded, so the C "
                              "backend calls the library through ctypes (slower): %s; set "
                              "AHCGEN_C_EXTENSION=0 to use ctypes without trying"
                              % (NAME, _EXTENSION_ERROR.splitlines()[0] if _EXTENSION_ERROR else type(exc).__name__),
                              RuntimeWarning, stacklevel=2)
        return _EXTENSION or None


def extension_error():
    """Why extension() is None ("" if it loaded or was not tried yet)."""
    return _EXTENSION_ERROR
