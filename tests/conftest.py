"""Shared fixtures: every shipped example built once per test session into a temp dir.

The session build cache (use it; it is what keeps the suite in minutes, docs/testing.md):

- ``session_cache`` (autouse, session scope) points ``$AHCGEN_CACHE`` at one directory per
  test session (per pytest-xdist worker).  Both caches behind that variable are keyed by
  content: a generated package's ``_cbackend.py`` keys its compiled library by the sha256
  of its C sources, compiler and flags, and ``ahcgen.simulate.setup.prepare`` keys a
  package built for ``simulate`` by the input hash and the generator.  So gcc compiles
  each distinct generated package once per session, and ``prepare(yaml)`` builds each
  robot (with its table) once per session, however many modules or output folders use it.
  Do NOT set ``$AHCGEN_CACHE`` to a fresh directory in a module fixture; do it (with
  ``monkeypatch.setenv`` in one test) only where the test is about the compile or the
  cache itself.
- ``built(name)``: (Build, loaded package) of an example of ALL_EXAMPLES (or FULL_GAINS),
  built once per session; ``package_builder(out, examples)`` for a module's own variants.
- Long checks (> ~20 s: MuJoCo runs of seconds, sanitizer builds, the full make, long
  closed loops) carry ``@pytest.mark.slow``; the default run deselects them
  (pyproject.toml's addopts), ``pytest -m slow`` runs them (README, .ci/run).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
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


def full_gains_yaml(name: str, directory: Path) -> Path:
    """FULL_GAINS[name]'s robot.yaml with gains.structure: full and the name ``name``."""
    import yaml

    doc = yaml.safe_load(ALL_EXAMPLES[FULL_GAINS[name]].read_text())
    doc["name"] = name
    doc.setdefault("gains", {})["structure"] = "full"
    path = directory / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="session", autouse=True)
def session_cache(tmp_path_factory):
    """$AHCGEN_CACHE for the whole session: compiled libraries and simulate's packages, keyed
    by content, shared by every module (see the top of this file).  Its path."""
    root = tmp_path_factory.mktemp("ahcgen-cache")
    old = os.environ.get("AHCGEN_CACHE")
    os.environ["AHCGEN_CACHE"] = str(root)
    yield root
    if old is None:
        os.environ.pop("AHCGEN_CACHE", None)
    else:
        os.environ["AHCGEN_CACHE"] = old


@pytest.fixture(scope="module")
def monkeypatch_module():
    """A MonkeyPatch for module-scoped fixtures (e.g. a per-module $AHCGEN_CACHE)."""
    mp = pytest.MonkeyPatch()
    yield mp
    mp.undo()


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """name -> (Build, loaded package); built lazily, once per session."""
    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.codegen.render import write_atomically
    from ahcgen.description.load import load_robot

    out = tmp_path_factory.mktemp("generated")
    cache = {}

    def get(name):
        if name not in cache:
            path = full_gains_yaml(name, out) if name in FULL_GAINS else ALL_EXAMPLES[name]
            b = build(load_robot(path))
            write_atomically(b.files, out / b.spec.name)
            cache[name] = (b, load(out / b.spec.name))
        return cache[name]

    return get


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
    import subprocess

    r = subprocess.run(["gcc", "-march=native", "-dM", "-E", "-"], input="", capture_output=True, text=True)
    return r.returncode == 0 and "__AVX2__" in r.stdout and "__FMA__" in r.stdout
