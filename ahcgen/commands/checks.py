"""Checks of the command line's output paths and tools, done before any work starts, so
that a bad option ends in one line and exit 2 instead of a traceback after the run."""
from __future__ import annotations

import math
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

from ahcgen.controllers import CONTROLLERS
from ahcgen.errors import InputError

#: the gains each controller's constructor takes (the registry, ahcgen/controllers)
CONTROLLER_GAINS = {c.cli_name: c.constructor_gains for c in CONTROLLERS}
#: |gain entry| bound, the same as robot.yaml's (README, "Input limits")
MAX_GAIN = 1e9


def _nearest_existing(path: Path) -> Path:
    p = path
    while not p.exists():
        if p.parent == p:
            break
        p = p.parent
    return p


def check_writable_dir(source: str, key: str, outdir: str | Path) -> None:
    """``outdir`` is (or can be created as) a directory we may write into: its nearest
    existing ancestor is a directory in which a temporary folder can be made (and is
    removed at once)."""
    try:
        path = Path(outdir).expanduser().absolute()
        _check_name_lengths(path)
        base = _nearest_existing(path)
        if not base.is_dir():
            raise InputError(source, key, f"{str(base)!r} exists and is not a directory")
        probe = tempfile.mkdtemp(prefix=".ahcgen-probe.", dir=base)
    except OSError as exc:  # a name too long, a loop of symbolic links, ...
        raise InputError(source, key, f"cannot write into {str(outdir)!r}: {exc.strerror or exc}") from None
    os.rmdir(probe)


def _check_name_lengths(path: Path) -> None:
    """OSError (ENAMETOOLONG) for a component longer than the file system's NAME_MAX
    (255 on Linux), whether or not the folder exists yet."""
    import errno

    try:
        limit = os.pathconf(_nearest_existing(path), "PC_NAME_MAX")
    except (OSError, ValueError):
        limit = 255
    for part in path.parts:
        if len(os.fsencode(part)) > limit:
            raise OSError(errno.ENAMETOOLONG, f"a name longer than {limit} bytes ({len(os.fsencode(part))})")


def check_output_file(source: str, key: str, path: str | Path, suffixes: tuple[str, ...] | None = None) -> None:
    """``path`` can be written: its folder exists and is writable, it is not a folder,
    and (for figures) its extension is a supported one."""
    p = Path(path).expanduser()
    if p.is_dir():
        raise InputError(source, key, f"{str(path)!r} is a directory")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(source, key, f"folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(source, key, f"cannot write {str(path)!r} (permission denied)")
    _check_writable_kind(source, key, p)
    if suffixes is not None:
        ext = p.suffix.lower().lstrip(".")
        if ext not in suffixes:
            raise InputError(source, key, f"unknown figure format {p.suffix or '(none)'!r} "
                                          f"(use one of: {', '.join('.' + s for s in suffixes)})")


#: devices an output may be (everything else that exists must be a regular file)
OUTPUT_DEVICES = ("/dev/null", "/dev/stdout", "/dev/stderr")


def _check_writable_kind(source: str, key: str, p: Path) -> None:
    """An existing output is a regular file outside the kernel's /proc and /sys (whose
    files refuse writes only when written, after the run), or /dev/null; a device such
    as /dev/full is refused before the run starts."""
    import stat

    try:
        real = os.path.realpath(p)
        st = os.stat(p) if p.exists() else None
    except OSError as exc:
        raise InputError(source, key, f"cannot use {str(p)!r}: {exc.strerror or exc}") from None
    if real.startswith(("/proc/", "/sys/")):
        raise InputError(source, key, f"{str(p)!r} is a kernel file (/proc, /sys), not a file to write into")
    if st is not None and not stat.S_ISREG(st.st_mode) and real not in OUTPUT_DEVICES \
            and not real.startswith("/dev/fd/") and not real.startswith("/proc/self/fd/"):
        raise InputError(source, key, f"{str(p)!r} is not a regular file")


def figure_formats() -> tuple[str, ...]:
    """The file extensions matplotlib can write."""
    from matplotlib.figure import Figure

    return tuple(sorted(Figure().canvas.get_supported_filetypes()))


def check_c_compiler(source: str) -> None:
    """$CC exists and compiles a tiny C99 file with $AHCGEN_CFLAGS (what the C backend
    will do), or one line saying which of the two is wrong."""
    try:
        cc = shlex.split(os.environ.get("CC", "") or "gcc")
    except ValueError as exc:
        raise InputError(source, "$CC", f"cannot split {os.environ.get('CC')!r}: {exc}") from None
    if not cc or shutil.which(cc[0]) is None:
        raise InputError(source, "$CC", f"C compiler {(os.environ.get('CC', '') or 'gcc')!r} not found "
                                        "(the C backend needs one: install gcc or set $CC)")
    try:
        cflags = shlex.split(os.environ.get("AHCGEN_CFLAGS", ""))
    except ValueError as exc:
        raise InputError(source, "$AHCGEN_CFLAGS", f"cannot split {os.environ.get('AHCGEN_CFLAGS')!r}: "
                                                   f"{exc}") from None
    with tempfile.TemporaryDirectory(prefix="ahcgen-cc-") as work:
        src = Path(work) / "probe.c"
        src.write_text("#include <math.h>\ndouble ahcgen_probe(double x) { return sin(x); }\n")
        cmd = cc + ["-std=c99", "-O2", "-fPIC", *cflags, "-c", str(src), "-o", str(Path(work) / "probe.o")]
        try:
            res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        except (OSError, subprocess.SubprocessError) as exc:
            raise InputError(source, "$CC", f"cannot run {cc[0]!r}: {exc}") from None
    if res.returncode != 0:
        first = next((line for line in (res.stderr or res.stdout).splitlines() if line.strip()), "")
        key = "$AHCGEN_CFLAGS" if cflags else "$CC"
        raise InputError(source, key, f"the C compiler fails with these flags (exit {res.returncode}): "
                                      f"{first.strip()}")


def check_gain(source: str, controller: str, name: str, value, force_law: str = "paper") -> None:
    """A --gain override: a gain of this controller (and of the integral force law: Ki,
    f_max, lift_off), finite, > 0 with a finite inverse (lift_off: any sign) and bounded."""
    allowed = CONTROLLER_GAINS[controller] + (("Ki", "f_max", "lift_off") if force_law == "integral" else ())
    if name not in allowed:
        raise InputError(source, "--gain", f"{name} is not a gain of the {controller} controller "
                                           f"(its gains: {' '.join(allowed)})")
    for x in value if isinstance(value, list) else [value]:
        if name == "lift_off" and math.isfinite(x) and abs(x) <= MAX_GAIN:
            continue
        if not math.isfinite(x) or not x > 0:
            raise InputError(source, "--gain", f"{name}: must be finite and > 0, got {x!r}")
        if x > MAX_GAIN:
            raise InputError(source, "--gain", f"{name}: {x:g} is out of range (<= {MAX_GAIN:g})")
        if not math.isfinite(1.0 / x):  # e.g. Gamma = 1e-320: Gamma^-1 would be infinite
            raise InputError(source, "--gain", f"{name}: {x!r} is too small (its inverse is not finite)")


#: bounds of the simulate options (README, "Input limits")
MAX_INITIAL_ERROR = 10.0  # rad or m
MAX_PARAM_SCALE = 1e3


def check_simulation_bounds(source: str, initial_error: float, param_scale: float, kf: float | None) -> None:
    """Magnitudes of --initial-error, --param-scale and --kf (their signs and finiteness are
    checked by the options' own validation)."""
    if math.isfinite(initial_error) and abs(initial_error) > MAX_INITIAL_ERROR:
        raise InputError(source, "--initial-error", f"{initial_error:g} is out of range "
                                                    f"(|x| <= {MAX_INITIAL_ERROR:g} rad or m)")
    if math.isfinite(param_scale) and param_scale > MAX_PARAM_SCALE:
        raise InputError(source, "--param-scale", f"{param_scale:g} is out of range (<= {MAX_PARAM_SCALE:g})")
    if kf is not None and math.isfinite(kf) and kf > MAX_GAIN:
        raise InputError(source, "--kf", f"{kf:g} is out of range (<= {MAX_GAIN:g})")
