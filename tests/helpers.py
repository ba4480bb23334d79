"""What the test modules share (docs/testing.md, "Test helpers"): where the examples are,
robot.yaml variants written into a temporary folder, one way to run the command line, and the
golden comparison of generated/ with its update path.  Fixtures stay in conftest.py.

- ``write_variant(directory, source, edit, name=...)``: a copy of a robot.yaml (or a document)
  with an edit, written into ``directory`` (never into the repository tree); the files the
  source names by a relative path (its URDF, a task's CSV) are copied beside it.
- ``run_cli(*args, ...)``: ``ahcgen ARGS`` in this process (click's runner) or, with
  ``in_process=False``, in a fresh interpreter (the exit code and stderr a user sees).
- ``compare_or_update_goldens(name, update)``: ``ahcgen build --check`` of a shipped example
  against generated/, or with ``update`` (``pytest --update-goldens``) a fresh build into it.
"""
from __future__ import annotations

import copy
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"  # URDFs and references of the tests
GOLDENS = ROOT / "generated"
EXAMPLES = {
    "planar3": ROOT / "examples" / "planar3.yaml",
    "ur6": ROOT / "examples" / "ur6" / "ur6.yaml",
    "scara4": ROOT / "examples" / "scara4.yaml",
    "chain7": ROOT / "benchmarks" / "chain7.yaml",
}
#: surface-constrained examples (constraint.surface): their model functions take the full q
SURFACES = {
    "planar3_wall": ROOT / "examples" / "planar3_wall.yaml",
    "ur6_plane": ROOT / "examples" / "ur6" / "ur6_plane.yaml",
    "ur6_groove": ROOT / "examples" / "ur6" / "ur6_groove.yaml",
    "panda": ROOT / "examples" / "panda" / "panda.yaml",
}
SHIPPED = ("planar3", "ur6", "scara4")  # explicit-Omega examples with checked-in generated/ output
SHIPPED_SURFACES = ("planar3_wall", "panda")  # surface examples with checked-in generated/ output
ALL_EXAMPLES = {**EXAMPLES, **SURFACES}
#: examples rebuilt with robot.yaml's gains.structure: full under another name (the shipped
#: ones are diagonal: the kernels take the diagonals of Kv, Kp, Kf; docs/performance.md)
FULL_GAINS = {"planar3_full": "planar3"}

# ---- robot.yaml variants ----------------------------------------------------------------------

#: the keys of robot.yaml that name a file relative to the robot.yaml's folder
FILE_KEYS = (("kinematics", "urdf", "file"), ("trajectory", "task", "file"))

Edit = Callable[[dict], "dict | None"] | Mapping[str, object] | None


def edited(doc: dict, edit: Edit) -> dict:
    """A deep copy of ``doc`` with ``edit`` applied: a function of the document (it may change
    it in place or return a new one), or a mapping of dotted keys to values
    (``{"trajectory.duration": 0.5}``; the value None removes the key; the keys above the
    last must exist)."""
    doc = copy.deepcopy(doc)
    if edit is None:
        return doc
    if callable(edit):
        out = edit(doc)
        return doc if out is None else out
    for key, value in edit.items():
        *parents, last = key.split(".")
        node = doc
        for part in parents:
            node = node[part]  # a KeyError: the edit names a key the document does not have
        if value is None:
            node.pop(last)
        else:
            node[last] = value
    return doc


def _copy_referenced_files(doc: dict, source_dir: Path, directory: Path) -> None:
    for keys in FILE_KEYS:
        node = doc
        for part in keys:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, str) or Path(node).is_absolute():
            continue
        src, dst = source_dir / node, directory / node
        if not src.is_file() or src.resolve() == dst.resolve():
            continue
        if dst.exists():
            assert dst.read_bytes() == src.read_bytes(), f"{dst} exists with other content than {src}"
            continue
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)


def write_variant(directory: Path, source: Path | Mapping, edit: Edit = None, name: str | None = None,
                  *, filename: str | None = None, base: Path | None = None) -> Path:
    """Write a variant of ``source`` (a robot.yaml path, or a document) into ``directory``.

    ``edit`` is applied to a copy of the document (see ``edited``); ``name`` sets its ``name``.
    The file is ``directory / filename`` (default: ``<name>.yaml``, the document's name).  The
    files that the document names by a relative path (``kinematics.urdf.file``,
    ``trajectory.task.file``) are copied into ``directory`` from the source robot.yaml's
    folder (or from ``base``, for a document), so the variant's relative paths resolve as the
    original's do; the edit's own file names are left as they are.  Returns the path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    if isinstance(source, Mapping):
        doc = dict(source)
    else:
        source = Path(source)
        doc = yaml.safe_load(source.read_text())
        base = source.parent if base is None else base
    if base is not None:
        _copy_referenced_files(doc, Path(base), directory)
    doc = edited(doc, edit)
    if name is not None:
        doc["name"] = name
    path = directory / (filename or f"{doc['name']}.yaml")
    path.write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
    return path


def full_gains_yaml(name: str, directory: Path) -> Path:
    """FULL_GAINS[name]'s robot.yaml with gains.structure: full and the name ``name``."""
    return write_variant(directory, ALL_EXAMPLES[FULL_GAINS[name]],
                         lambda doc: doc.setdefault("gains", {}).update(structure="full"), name=name)


def package_builder(out: Path, examples: dict):
    """key -> (Build, loaded package) for key = an example's name, or its name + "_integral"
    for the integral force law; built into OUT with its own table, once per key."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot, with_force_law

    got = {}

    def get(key):
        if key not in got:
            name, integral = key.removesuffix("_integral"), key.endswith("_integral")
            spec = load_robot(examples[name])
            if integral:
                spec = with_force_law(spec, "integral")
            b = build(spec, table_dir=out / key)
            write_atomically(b.files, out / key / spec.name)
            got[key] = (b, load(out / key / spec.name))
        return got[key]

    return get


# ---- the command line -------------------------------------------------------------------------

@dataclass
class CliResult:
    """What a run of ``ahcgen`` left: unpacks as ``returncode, stdout, stderr``; ``output`` is
    stdout and stderr together (interleaved as written, in process)."""

    returncode: int
    stdout: str
    stderr: str
    output: str

    def __iter__(self):
        return iter((self.returncode, self.stdout, self.stderr))


def cli_env(env: Mapping[str, str | None] | None = None) -> dict:
    """os.environ with this checkout first on PYTHONPATH and ``env`` on top (None unsets)."""
    full = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    for key, value in (env or {}).items():
        if value is None:
            full.pop(key, None)
        else:
            full[key] = value
    return full


def run_cli(*args, env: Mapping[str, str | None] | None = None, cwd: Path | None = None,
            in_process: bool = True, timeout: float = 600, **popen) -> CliResult:
    """``ahcgen ARGS`` (arguments str()-ed).  ``env`` is laid over os.environ (a value None
    unsets the variable), ``cwd`` the working folder.

    In process (default) it runs ``ahcgen.cli.main`` under click's runner: no interpreter
    start-up; an exception the command does not turn into an exit code propagates.  With
    ``in_process=False`` it runs ``python -m ahcgen.cli`` as a subprocess with this checkout
    on PYTHONPATH (for a real exit code, one line on a real stderr, signals, umask,
    concurrency); ``timeout`` and ``popen`` (e.g. ``preexec_fn``) go to subprocess.run."""
    args = [str(a) for a in args]
    if not in_process:
        r = subprocess.run([sys.executable, "-m", "ahcgen.cli", *args], cwd=cwd, env=cli_env(env),
                           capture_output=True, text=True, timeout=timeout, **popen)
        return CliResult(r.returncode, r.stdout, r.stderr, r.stdout + r.stderr)
    from click.testing import CliRunner

    from ahcgen.cli import main

    old = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        r = CliRunner().invoke(main, args, env=dict(env or {}), catch_exceptions=False)
    finally:
        os.chdir(old)
    return CliResult(r.exit_code, r.stdout, r.stderr, r.output)


#: the child of run_cli_batch: every job through click's runner, one after the other, every
#: warning shown (the filter "always", printed to the job's stderr as a real process would),
#: an unexpected exception as its traceback on stderr and exit code 1
_BATCH = r"""
import json, os, sys, traceback, warnings
from click.testing import CliRunner
from ahcgen.cli import main
jobs = json.load(open(sys.argv[1]))
out = []
for args, cwd, env in jobs:
    here = os.getcwd()
    os.chdir(cwd)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            r = CliRunner().invoke(main, args, env=env, catch_exceptions=True)
    finally:
        os.chdir(here)
    stderr, code = r.stderr, r.exit_code
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        stderr += "Traceback (most recent call last):\n" + "".join(traceback.format_exception(r.exception))
        code = 1
    out.append([code, r.stdout, stderr])
json.dump(out, open(sys.argv[2], "w"))
"""


def run_cli_batch(jobs, timeout: float = 900) -> list[CliResult]:
    """Each ``(args, cwd, env)`` of JOBS through ``ahcgen``'s command line, one after the other
    in ONE fresh interpreter with this checkout on PYTHONPATH: a process apart from pytest (a
    crash or a hang ends the batch, loudly, and pytest's warning capture does not hide a
    warning from stderr), without the ~1 s interpreter start-up and imports of each job.
    ``env`` is laid over the child's environment for that job (None unsets)."""
    import json
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        spec, result = Path(tmp) / "jobs.json", Path(tmp) / "results.json"
        spec.write_text(json.dumps([[[str(a) for a in args], str(cwd), dict(env or {})] for args, cwd, env in jobs]))
        r = subprocess.run([sys.executable, "-c", _BATCH, str(spec), str(result)], env=cli_env(),
                           capture_output=True, text=True, timeout=timeout)
        assert r.returncode == 0 and result.is_file(), f"the CLI batch died ({r.returncode}): {r.stderr[-3000:]}"
        return [CliResult(code, out, err, out + err) for code, out, err in json.loads(result.read_text())]


def one_line_error(result: CliResult, *needles: str) -> str:
    """Assert exit code 2 and exactly one line on stderr containing every needle; the line."""
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, (result.returncode, result.stderr)
    for needle in needles:
        assert needle in lines[0], lines[0]
    return lines[0]


# ---- the golden files (generated/) -------------------------------------------------------------

def compare_or_update_goldens(name: str, update: bool = False) -> None:
    """Compare ``generated/<name>/`` with a fresh build of the example ``name`` (``ahcgen build
    --check``: a unified diff on failure), or, with ``update`` (``pytest --update-goldens``),
    write the fresh build into it instead (as SymForce's compare_or_update_directory)."""
    r = run_cli("build", ALL_EXAMPLES[name], "-o", GOLDENS, *(() if update else ("--check",)),
                in_process=False)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr


# ---- numbers ----------------------------------------------------------------------------------

def rel_err(a, b) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.abs(a - b).max(initial=0.0) / max(np.abs(b).max(initial=0.0), 1.0))


def valid_states(pkg, count=20, seed=1, spread=0.05):
    """Random (q2, dq2, v, u) near the desired trajectory, where Omega is defined."""
    model = pkg.model
    rng = np.random.default_rng(seed)
    states = []
    while len(states) < count:
        t = rng.uniform(0, model.DURATION)
        q2 = model.desired(t)[0] + rng.normal(scale=spread, size=model.N_INDEPENDENT)
        try:
            om = model.omega(q2)
        except ValueError:  # outside the domain of acos etc.
            continue
        if np.all(np.isfinite(om)):
            m = model.N_INDEPENDENT
            states.append((q2, rng.normal(size=m), rng.normal(size=m), rng.normal(size=m)))
    return states


def native_has_avx2_fma() -> bool:
    """Whether ``gcc -march=native`` targets AVX2 with FMA here: the generated C's SIMD paths
    (regressor products, sines and cosines, fused multiply-adds) are compiled only then."""
    r = subprocess.run(["gcc", "-march=native", "-dM", "-E", "-"], input="", capture_output=True, text=True)
    return r.returncode == 0 and "__AVX2__" in r.stdout and "__FMA__" in r.stdout
