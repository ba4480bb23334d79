"""Setting up a run: the options, the generated package (reused or built into a cache) and
the number of ticks."""
from __future__ import annotations

from ahcgen.controllers import CONTROLLERS as REGISTRY

import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from ahcgen import cache
from ahcgen.description.schema import FORCE_LAWS
from ahcgen.errors import InputError

CONTROLLERS = tuple(c.cli_name for c in REGISTRY)
FEEDBACK = ("algebraic", "delayed")
PLANTS = ("rigid", "mujoco")


@dataclass
class Options:
    controller: str = "lagrange"
    backend: str = "python"
    duration: float | None = None  # default: the trajectory's duration
    initial_error: float = 0.05  # added to every independent joint at t = 0 (rad or m)
    param_scale: float = 0.8  # initial estimate = parameters of param_scale * pi_nominal
    kf: float | None = None  # overrides the Kf of robot.yaml (scalar)
    force_feedback: str = "algebraic"
    gains: dict = field(default_factory=dict)  # further constructor overrides
    plant: str = "rigid"  # rigid: plant.py; mujoco: mujoco_plant.py (soft contact)
    force_noise: float = 0.0  # mujoco: std of Gaussian noise on the measured force [N]
    seed: int = 0  # of that noise
    substeps: int = 10  # mujoco: physics steps per control tick
    #: the force law (docs/theory.md section 9): None = robot.yaml's (default paper), else
    #: "paper" or "integral" (the package is then built for that law)
    force_law: str | None = None
    #: seconds after t = 0 in which a lost contact does not fail the run's ``strict`` verdict
    settle: float = 0.2

    def validate(self, source: str = "simulate") -> None:
        if self.controller not in CONTROLLERS:
            raise InputError(source, "--controller", f"must be one of {', '.join(CONTROLLERS)}, got {self.controller!r}")
        if self.backend not in ("python", "c"):
            raise InputError(source, "--backend", f"must be python or c, got {self.backend!r}")
        if self.force_feedback not in FEEDBACK:
            raise InputError(source, "--force-feedback", f"must be algebraic or delayed, got {self.force_feedback!r}")
        if self.duration is not None and not (math.isfinite(self.duration) and self.duration > 0):
            raise InputError(source, "--duration", f"must be a positive number of seconds, got {self.duration!r}")
        if not math.isfinite(self.initial_error):
            raise InputError(source, "--initial-error", f"must be finite, got {self.initial_error!r}")
        if not (math.isfinite(self.param_scale) and self.param_scale > 0):
            raise InputError(source, "--param-scale", f"must be a positive number, got {self.param_scale!r}")
        if self.kf is not None and not (math.isfinite(self.kf) and self.kf > 0):
            raise InputError(source, "--kf", f"must be a positive number, got {self.kf!r}")
        if self.force_law is not None and self.force_law not in FORCE_LAWS:
            raise InputError(source, "--force-law", f"must be one of {', '.join(FORCE_LAWS)}, got {self.force_law!r}")
        if isinstance(self.settle, bool) or not isinstance(self.settle, (int, float)) \
                or not (math.isfinite(self.settle) and self.settle >= 0):
            raise InputError(source, "--settle", f"must be a number of seconds >= 0, got {self.settle!r}")
        if self.plant not in PLANTS:
            raise InputError(source, "--plant", f"must be rigid or mujoco, got {self.plant!r}")
        if not (math.isfinite(self.force_noise) and 0 <= self.force_noise <= 1e6):
            raise InputError(source, "--force-noise", f"must be a standard deviation in N (>= 0), got {self.force_noise!r}")
        if self.force_noise > 0 and self.plant != "mujoco":
            raise InputError(source, "--force-noise", "a measured force exists only with --plant mujoco "
                                                      "(the rigid plant's force loop is algebraic or delayed)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(source, "--seed", f"must be a non-negative integer, got {self.seed!r}")
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int) or not 1 <= self.substeps <= 1000:
            raise InputError(source, "--substeps", f"must be an integer in 1..1000, got {self.substeps!r}")


def tick_count(spec, opts: Options, dt: float, table=None) -> int:
    """K: the run covers ticks 0..K of the control period dt (and, for the table
    controller, must stay inside the table)."""
    duration = float(spec.trajectory.duration if opts.duration is None else opts.duration)
    K = int(round(duration / dt))
    if K < 1:
        raise InputError(spec.source, "--duration", f"{duration} s is shorter than one control period ({dt} s)")
    if table is not None and K > table.n_ticks - 1:
        raise InputError(spec.source, "--duration",
                         f"{duration} s runs past the table ({table.duration:g} s, {table.n_ticks} ticks); "
                         f"the table controller needs a desired trajectory that long")
    return K


# ---- the generated package: reuse generated/<name> or build into a cache -----------------

def generator_fingerprint() -> str:
    """Hash of the code generator's sources and templates: a cache entry built by another
    version of the generator is never reused."""
    from ahcgen.codegen.render import TEMPLATE_DIR

    pkg = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    files = [p for p in sorted(pkg.rglob("*.py")) if not {"simulate", "commands", "sweep"} & set(p.parts)]
    files += sorted(Path(TEMPLATE_DIR).rglob("*.jinja"))
    for p in files:
        rel = p.relative_to(pkg) if p.is_relative_to(pkg) else Path("templates") / p.relative_to(TEMPLATE_DIR)
        h.update(str(rel).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def cache_root() -> Path:
    return cache.simulate_root()


def _usable(directory: Path, spec, backend: str) -> bool:
    """A generated package for exactly this input, complete (every file of its manifest
    present and unchanged) and with the C binding when backend c is asked for."""
    from ahcgen import __version__

    try:
        man = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError):
        return False
    if man.get("input_sha256") != spec.input_hash or man.get("ahcgen") != __version__:
        return False
    for rel, digest in man.get("files", {}).items():
        p = directory / rel
        if not p.is_file() or hashlib.sha256(p.read_bytes()).hexdigest() != digest:
            return False
    return backend != "c" or (directory / "_cbackend.py").is_file()


def prepare(robot_yaml, backend: str = "python", progress=None, force_law: str | None = None):
    """(spec, generated package, its directory) for ROBOT.yaml: ``generated/<name>`` (in the
    working directory or next to the yaml's project) when its manifest's input hash matches,
    else a build cached under $AHCGEN_CACHE (default ~/.cache/ahcgen/sim)/<key>/<name>.
    ``force_law``: build for that force law instead of robot.yaml's (--force-law)."""
    from ahcgen import load
    from ahcgen.description.load import load_robot, with_force_law

    spec = load_robot(robot_yaml)
    if force_law is not None:
        spec = with_force_law(spec, force_law)
    yaml_dir = Path(robot_yaml).resolve().parent
    candidates = [Path.cwd() / "generated" / spec.name]
    candidates += [d / "generated" / spec.name for d in list(yaml_dir.parents)[:3] + [yaml_dir]]
    for cand in candidates:
        if _usable(cand, spec, backend):
            return spec, load(cand), cand
    key = f"{spec.input_hash[:16]}-{generator_fingerprint()[:12]}"
    target = cache_root() / key / spec.name
    if _usable(target, spec, backend):
        cache.touch(target.parent)  # its last use, for the least-recently-used eviction
    else:
        from ahcgen.build import build
        from ahcgen.codegen.render import write_atomically

        if progress:
            progress(f"building {spec.name} into {target}")
        t0 = time.perf_counter()
        b = build(spec, progress or (lambda _m: None))
        write_atomically(b.files, target)
        if progress:
            progress(f"built {spec.name} in {time.perf_counter() - t0:.1f} s (cached for the next run)")
        cache.prune(keep=target.parent)  # within $AHCGEN_CACHE_LIMIT, least recently used first
    return spec, load(target), target


__all__ = ["Options", "CONTROLLERS", "FEEDBACK", "PLANTS", "tick_count", "prepare", "generator_fingerprint", "cache_root"]
