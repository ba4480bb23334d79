"""``ahcgen build``: robot.yaml -> RobotSpec -> ConstrainedModel -> kernels -> files.

Everything is rendered in memory first, but for table.bin, which is streamed block by block
to a temporary file (its size grows with the trajectory, the build's memory does not);
files are written in one atomic swap, so a failed build leaves the previous output
untouched."""
from __future__ import annotations

import hashlib
import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from . import __version__
from .codegen.backends import BACKENDS, package_files
from .codegen.model_context import (constraint_context, friction_context, limits_context,  # noqa: F401
                                    model_context, with_force_law_gains)
from .codegen.outdir import Staging, crash_point, write_tree  # noqa: F401
from .codegen.render import diff_against_disk, write_atomically  # noqa: F401
from .controllers import CONTROLLERS
from .controllers.model import Regressors
from .derivation import Derivation, derive, quiet
from .description.load import load_robot
from .description.schema import RobotSpec
from .kernel import Kernel
from .tables import TableFile, stream_table

Progress = Callable[[str], None]

TABLE = "table.bin"


class BuildFiles(Mapping):
    """The files of a build, relative path -> bytes.  All are in memory but table.bin,
    which lives in a (temporary) file and is read only when asked for by name (e.g. by
    write_atomically of a caller that wants the plain file set)."""

    def __init__(self, files: dict[str, bytes], table: TableFile | None = None):
        self._files = dict(files)
        self.table = table

    def __getitem__(self, rel: str) -> bytes:
        if rel == TABLE and self.table is not None:
            return self.table.read_bytes()
        return self._files[rel]

    def __iter__(self) -> Iterator[str]:
        keys = list(self._files) + ([TABLE] if self.table is not None else [])
        return iter(keys)

    def __len__(self) -> int:
        return len(self._files) + (self.table is not None)

    def in_memory(self) -> dict[str, bytes]:
        """Every file but the streamed table.bin."""
        return dict(self._files)

    def sha256(self) -> dict[str, str]:
        out = {rel: hashlib.sha256(data).hexdigest() for rel, data in self._files.items()}
        if self.table is not None:
            out[TABLE] = self.table.sha256
        return out


@dataclass(frozen=True)
class Build(Derivation):
    """A derivation and the files rendered from it (relative path -> bytes)."""

    files: Mapping[str, bytes] = field(default_factory=dict)

    @property
    def table(self) -> TableFile | None:
        return getattr(self.files, "table", None)


_quiet = quiet


def check_gains(d: Derivation, progress: Progress = _quiet) -> None:
    """The sampled-loop condition along the trajectory for the gains generated
    (docs/gains.md); InputError naming the joint, the time and a gain that passes."""
    from .gains import along_trajectory, check_sampled_loops, origin

    along = d.along.finite(regressors=False) if d.along is not None else along_trajectory(d.spec, d.model)
    for note in check_sampled_loops(d.spec, along, CONTROLLERS, origin):
        progress(f"{d.spec.name}: {note}")


def manifest(spec: RobotSpec, reg: Regressors, kernels: dict[str, Kernel], files: Mapping[str, bytes]) -> bytes:
    import casadi
    import sympy

    doc = {
        "ahcgen": __version__,
        "robot": spec.name,
        "source": Path(spec.source).name,
        "input_sha256": spec.input_hash,
        "dimensions": {"n": spec.n, "m": spec.m, "p1": len(reg.base1.columns), "p2": len(reg.base2.columns)},
        # only the tools whose version can change the generated text
        "versions": {"sympy": sympy.__version__, "casadi": casadi.__version__},
        "operations": {name: k.op_counts() for name, k in sorted(kernels.items())},
        "files": dict(sorted(_hashes(files).items())),
    }
    return (json.dumps(doc, indent=2, sort_keys=True) + "\n").encode()


def _hashes(files: Mapping[str, bytes]) -> dict[str, str]:
    if isinstance(files, BuildFiles):
        return files.sha256()
    return {rel: hashlib.sha256(data).hexdigest() for rel, data in files.items()}


def build(spec: RobotSpec, progress: Progress = _quiet, table_dir: str | Path | None = None) -> Build:
    """Derive and render everything; table.bin is streamed to a temporary file in
    ``table_dir`` (default: the system's temporary directory), removed with the Build
    unless write_build moves it into place."""
    d = derive(spec, progress)
    spec = d.spec  # with every controller's own gains (ahcgen/gains/resolve.py)
    check_gains(d, progress)
    progress(f"{spec.name}: rendering")
    files = package_files(d)  # every backend's manifest (ahcgen/codegen/backends.py)
    progress(f"{spec.name}: evaluating the desired-trajectory regressor tables "
             f"({spec.trajectory.n_ticks} ticks)")
    table = stream_table(d, table_dir)
    smallest = d.model.ck.conditioning()
    if smallest is not None:
        progress(f"{spec.name}: J1 = dphi/dq1 along the trajectory: smallest singular value "
                 f"{smallest[0]:.4g} at t = {smallest[1]:.6g} s")
    if spec.motion is not None:
        from .motion.report import task_report

        for line in task_report(spec, d.path):
            progress(f"{spec.name}: {line}")
    out = BuildFiles(files, table)
    files["manifest.json"] = manifest(spec, d.regressors, d.kernels, out)
    return Build(d.spec, d.model, d.regressors, d.model_kernels, d.controllers, d.force, d.path, d.along,
                 BuildFiles(files, table))


class _TableOnDisk:
    """table.bin as diff_against_disk sees it: equal to the bytes on disk when their sha256
    is the streamed table's (the rebuilt table is never read back into memory)."""

    def __init__(self, table: TableFile):
        self.table = table

    def __eq__(self, other) -> bool:
        if isinstance(other, (bytes, bytearray, memoryview)):
            return hashlib.sha256(other).hexdigest() == self.table.sha256
        return NotImplemented

    def __len__(self) -> int:
        return self.table.size

    def __contains__(self, _) -> bool:  # binary: never diffed as text
        return True

    __hash__ = None


def diff_build(result: Build, target: Path) -> list[str]:
    """diff_against_disk of the build's files, table.bin compared by sha256."""
    files: dict = result.files.in_memory() if isinstance(result.files, BuildFiles) else dict(result.files)
    if result.table is not None:
        files[TABLE] = _TableOnDisk(result.table)
    return diff_against_disk(files, target)


def write_build(result: Build, target: Path, stage: Staging | None = None) -> None:
    """write_atomically of the build's files, table.bin moved into place from its stream
    (never held in memory): the files written into the staging folder ``stage`` (a new one
    when None), then the atomic swap (ahcgen/codegen/outdir.py)."""
    if stage is None:
        with Staging(target) as own:
            return write_build(result, target, own)
    files = result.files.in_memory() if isinstance(result.files, BuildFiles) else dict(result.files)
    tree = stage.tree()
    write_tree(files, tree)
    if result.table is not None:
        result.table.move_to(tree / TABLE)
    crash_point("files")
    stage.commit()
    if result.table is not None:
        result.table.path = Path(target) / TABLE


def build_file(path: str | Path, outdir: str | Path = "generated", check: bool = False,
               progress: Progress = _quiet,
               before_build: Callable[[RobotSpec], object] | None = None) -> tuple[Build, list[str]]:
    """Load, build and write (or, with ``check``, diff against disk).  Returns the build
    and the diff lines (empty when written, or when the check found no difference).
    ``before_build(spec)``: input checks run after loading, before any derivation (the
    CLI's joint-limit check, docs/limits.md); they raise InputError to stop.  A build
    into an existing folder works in a staging folder next to the output from the start
    (the table is streamed there, so that writing it is a rename), which a killed build
    leaves for the next one to clean (ahcgen/codegen/outdir.py); a build into a folder
    that does not exist yet streams the table to the system's temporary directory and
    creates the folder only when it writes (a refused build writes nothing)."""
    spec = load_robot(path)
    if before_build is not None:
        before_build(spec)
    target = Path(outdir) / spec.name
    if check:
        result = build(spec, progress)
        return result, diff_build(result, target)
    if not target.parent.is_dir():
        result = build(spec, progress)
        write_build(result, target)
        return result, []
    with Staging(target) as stage:
        result = build(spec, progress, table_dir=stage.path)
        write_build(result, target, stage)
    return result, []


def progress_to_stderr(message: str) -> None:
    print(f"ahcgen: {message}", file=sys.stderr, flush=True)
