"""One run of a campaign, on a worker: the shipped package (written once per worker into
its cache, imported once per process), the point's options and plant numbers, the closed
loop of ``ahcgen simulate`` in-process, and its summary flattened into one row."""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass

from .design import OPTION_FIELDS

#: status of a row: the run finished; it stopped (SimulationFailure: left the constraint's
#: region, singular Mbar, NaN, divergence); it raised (anything else, or its worker died)
OK, DIVERGED, ERROR = "ok", "diverged", "error"


@dataclass(frozen=True)
class Shipped:
    """What every run of a campaign shares, sent once to each worker: the robot (already
    with the campaign's force law), the generated package's files and the fixed options."""

    spec: object
    name: str
    files: dict  # relative path -> bytes
    digest: str  # sha256 over the files
    options: dict  # simulate Options fields, the campaign's constants applied
    plant: dict  # the campaign's constant plant numbers


def ship(spec, directory, base: dict, constants: dict) -> Shipped:
    """The Shipped of a campaign: the package in ``directory`` (table.bin only for a
    controller that reads it), the Options fields ``base`` and the ``--set`` constants,
    split into options and plant numbers."""
    from ahcgen.controllers import BY_CLI_NAME
    from ahcgen.simulate import overrides

    files = package_files(directory, with_table=BY_CLI_NAME[base["controller"]].uses_table)
    options, gains = dict(base), {}
    for name, value in constants.items():
        if name.startswith("gain."):
            gains[name[5:]] = value
        elif name in OPTION_FIELDS:
            options[OPTION_FIELDS[name]] = int(value) if name == "substeps" else value
    plant = {k: v for k, v in constants.items() if overrides.is_plant_name(k)}
    return Shipped(spec=spec, name=spec.name, files=files, digest=digest_of(files), options=options | {"gains": gains},
                   plant=plant)


def package_files(directory, with_table: bool) -> dict:
    """The generated package's files as bytes (table.bin only when the controller reads it)."""
    from pathlib import Path

    root = Path(directory)
    out = {}
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        if p.is_file() and "__pycache__" not in p.parts and (with_table or rel != "table.bin"):
            out[rel] = p.read_bytes()
    return out


def digest_of(files: dict) -> str:
    h = hashlib.sha256()
    for rel in sorted(files):
        h.update(rel.encode() + b"\0" + hashlib.sha256(files[rel]).digest())
    return h.hexdigest()


_LOADED: dict = {}  # digest -> the imported package, once per worker process


def load_shipped(shipped: Shipped):
    """The package of ``shipped``, written under $AHCGEN_CACHE/sweep/<digest>/<name> unless
    it is already there (the same content: the name is its hash), imported once."""
    pkg = _LOADED.get(shipped.digest)
    if pkg is not None:
        return pkg
    from ahcgen import load
    from ahcgen.simulate.setup import cache_root

    target = cache_root() / "sweep" / shipped.digest[:24] / shipped.name
    if not target.is_dir():
        _write_once(shipped.files, target)
    pkg = _LOADED[shipped.digest] = load(target)
    return pkg


def _write_once(files: dict, target) -> None:
    """Write ``files`` into a temporary sibling and rename it to ``target`` in one step; when
    another worker got there first (the rename finds a full directory) keep theirs: the
    content is the same, and a package being imported is never swapped."""
    import os
    import shutil
    import tempfile
    from pathlib import Path

    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp.", dir=target.parent))
    try:
        for rel, data in sorted(files.items()):
            p = tmp / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        os.rename(tmp, target)
    except OSError:
        if not target.is_dir():
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_point(shipped: Shipped, run: int, values: dict, seed: int) -> dict:
    """One row: ``run``, the varied inputs as given, ``seed``, the flattened summary,
    ``status``, ``reason``, ``wall_seconds`` and ``cpu_seconds`` (the worker process's CPU
    time over the run).  Never raises for a failing run."""
    from ahcgen.simulate import overrides
    from ahcgen.simulate.run import SimulationFailure, simulate

    row = {"run": run, **values, "seed": seed}
    t0, cpu0 = time.perf_counter(), time.process_time()
    try:
        pkg = load_shipped(shipped)
        opts, plant = options_for(shipped, values, seed)
        spec = overrides.apply(shipped.spec, plant) if plant else shipped.spec
        summary, status, reason = None, OK, ""
        try:
            summary = simulate(spec, pkg, opts, progress=False).summary
        except SimulationFailure as exc:
            summary, status, reason = exc.summary(), DIVERGED, str(exc)
    except Exception as exc:  # a run that raises is a row with its reason, not a crashed campaign
        summary, status, reason = None, ERROR, f"{type(exc).__name__}: {exc}"
    if summary is not None:
        row |= flatten(summary)
    row |= {"status": status, "reason": reason, "wall_seconds": time.perf_counter() - t0,
            "cpu_seconds": time.process_time() - cpu0}  # the worker process's, all its threads
    return row


def options_for(shipped: Shipped, values: dict, seed: int):
    """(Options, plant numbers) of one point: the campaign's constants, then its values."""
    from ahcgen.simulate import overrides
    from ahcgen.simulate.run import Options

    fields = dict(shipped.options)
    gains = dict(fields.pop("gains", {}))
    plant = dict(shipped.plant)
    for name, value in values.items():
        if name in OPTION_FIELDS:
            fields[OPTION_FIELDS[name]] = int(value) if name == "substeps" else float(value)
        elif name.startswith("gain."):
            gains[name[5:]] = float(value)
        elif overrides.is_plant_name(name):
            plant[name] = float(value)
    opts = Options(**fields, gains=gains, seed=int(seed))
    return opts, plant


def flatten(summary: dict, prefix: str = "") -> dict:
    """Nested dicts -> dotted keys; lists of numbers -> key.0, key.1, ...; the ``limits``
    list -> ``limits_crossed`` (its length) and the list as JSON text."""
    out = {}
    for key, value in summary.items():
        name = f"{prefix}{key}"
        if key == "limits" and isinstance(value, list):
            out["limits_crossed"] = len(value)
            out[name] = json.dumps(value, sort_keys=True)
        elif isinstance(value, dict):
            out |= flatten(value, f"{name}.")
        elif isinstance(value, (list, tuple)):
            if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in value):
                out |= {f"{name}.{i}": float(x) for i, x in enumerate(value)}
            else:
                out[name] = json.dumps(value, sort_keys=True)
        elif isinstance(value, float) and not math.isfinite(value):
            out[name] = value  # NaN/inf kept as floats (Parquet holds them)
        else:
            out[name] = value
    return out


__all__ = ["Shipped", "ship", "run_point", "options_for", "flatten", "package_files", "digest_of", "load_shipped",
           "OK", "DIVERGED", "ERROR"]
