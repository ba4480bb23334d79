"""Shared fixtures: every shipped example built once per test session into a temp dir, and
the option ``--update-goldens``.  What the test modules import (the examples, robot.yaml
variants, the CLI runner, the golden comparison, rel_err ...) is in helpers.py.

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
  built once per session; helpers.package_builder(out, examples) for a module's own variants.
- Long checks (> ~20 s: MuJoCo runs of seconds, sanitizer builds, the full make, long
  closed loops) carry ``@pytest.mark.slow``; the default run deselects them
  (pyproject.toml's addopts), ``pytest -m slow`` runs them (README, .ci/run).
"""
from __future__ import annotations

import os

import pytest

from helpers import ALL_EXAMPLES, FULL_GAINS, full_gains_yaml


def pytest_addoption(parser):
    parser.addoption("--update-goldens", action="store_true", default=False,
                     help="rewrite generated/<example>/ from a fresh build instead of failing on a "
                          "difference (tests/test_build.py; docs/testing.md)")


@pytest.fixture
def update_goldens(request) -> bool:
    """Whether the run was started with ``--update-goldens``."""
    return request.config.getoption("--update-goldens")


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
