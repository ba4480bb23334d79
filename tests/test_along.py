"""ahcgen/gains/along.py's shared desired path: the desired configurations are computed
once per build and shared (docs/performance.md, "Build time and memory"): the joint-limit check, ``gains: auto``, the sampled-loop check,
the integral force law's design (docs/theory.md 9.4) and the table all read the one
``gains.along.desired_path``, and what they read is what each computed on its own before."""
from __future__ import annotations

import gc
from pathlib import Path

import numpy as np
import pytest

from helpers import SURFACES, write_variant

from ahcgen.description.load import load_robot


@pytest.fixture(scope="module")
def wall_yaml(tmp_path_factory) -> Path:
    """planar3_wall (a surface: Newton continuation per tick) with every consumer of the
    path switched on: joint limits, ``gains: auto`` and the integral force law; 2 s."""
    return write_variant(tmp_path_factory.mktemp("once"), SURFACES["planar3_wall"], {
        "trajectory.duration": 2.0, "gains": {"auto": {"bandwidth": 20}, "Kf": 2, "sigma": 1},
        "force_law": {"law": "integral"}, "joints": {"q1": {"lower": -3.0, "upper": 3.0, "velocity": 10.0}}},
        name="wall_once")


def test_the_path_is_continued_once_per_build(wall_yaml, tmp_path, monkeypatch):
    """Over a whole CLI-like build (limit check, derivation, table) the surface's Newton
    continuation runs over the trajectory's ticks once; only single-state solves (the
    start of the base-parameter samples, the example main.c) come on top."""
    from ahcgen.build import build_file
    from ahcgen.commands.limits import enforce_trajectory_limits
    from ahcgen.symbolic.constraint import SurfaceConstraint

    calls = []
    original = SurfaceConstraint.desired_configurations

    def counting(self, t, q2d):
        calls.append(len(t))
        return original(self, t, q2d)

    monkeypatch.setattr(SurfaceConstraint, "desired_configurations", counting)
    result, _ = build_file(wall_yaml, tmp_path, before_build=enforce_trajectory_limits)
    n_ticks = result.spec.trajectory.n_ticks
    assert result.spec.force_law.integral and result.spec.gains.auto is not None
    assert result.force.Ki and result.along is not None and result.along.W is not None
    long_runs = [c for c in calls if c > 1]
    assert long_runs == [n_ticks], calls  # before: limits, auto, the check, the force design, the table
    assert (tmp_path / "wall_once" / "table.bin").stat().st_size > 0


def test_shared_configurations_are_each_consumers_own(wall_yaml):
    """What the consumers read from the shared path is bit for bit the form's own
    continuation (a fresh form, the whole trajectory); the sampled quantities are the
    model at those configurations."""
    import casadi as ca

    from ahcgen.controllers import force_law
    from ahcgen.derivation import derive
    from ahcgen.gains.along import along_trajectory, sample_ticks
    from ahcgen.symbolic.constraint import constraint_form
    from ahcgen.symbolic.trajectory import trajectory_function

    spec = load_robot(wall_yaml)
    d = derive(spec)
    tr = spec.trajectory
    t = np.arange(tr.n_ticks) * float(tr.dt)
    q2d = np.asarray(trajectory_function(spec).map(tr.n_ticks)(t[None, :])[0].full()).T
    own = constraint_form(spec).desired_configurations(t, q2d)
    assert d.path.config.shape == own.shape
    assert np.array_equal(d.path.config, own)
    assert d.model.ck.conditioning() is not None
    # the sampled model: Mbar at the path's configurations of the sampled ticks
    ticks = sample_ticks(tr.n_ticks)
    assert np.array_equal(d.along.t, ticks * float(tr.dt))
    assert np.array_equal(d.along.config, own[ticks])
    f = ca.Function("Mbar", [d.model.config], [d.model.Mbar])
    for k in (0, len(ticks) // 2, len(ticks) - 1):
        np.testing.assert_array_equal(d.along.Mbar[k], np.asarray(f(own[ticks[k]]).full()))
    lam = np.asarray(trajectory_function(spec)(d.along.t[-1])[3].full()).ravel()
    np.testing.assert_array_equal(d.along.lam_d[-1], lam)
    # the force design reads the same samples with or without the shared path
    again = force_law.design(d.spec, d.model.ck, d.model.M, d.model.q)
    assert again == d.force
    # and an along computed on its own (no path given) is the derivation's
    alone = along_trajectory(d.spec, d.model, d.regressors, regressors=True)
    np.testing.assert_array_equal(alone.W, d.along.finite().W)


def test_a_path_leaves_with_its_robot(wall_yaml):
    """The shared path is kept per loaded robot, and dropped with it (a test session or a
    long-lived process building many robots does not accumulate trajectories)."""
    from ahcgen.gains import along
    from ahcgen.symbolic.constraint import constraint_form

    spec = load_robot(wall_yaml)
    first = along.desired_path(constraint_form(spec))
    assert along.desired_path(constraint_form(spec)) is first  # another form, same robot: shared
    other = load_robot(wall_yaml)  # an equal robot loaded again: its own path
    assert along.desired_path(constraint_form(other)) is not first
    assert not first.config.flags.writeable  # nobody changes what others read
    key = id(spec)
    del spec
    gc.collect()
    assert key not in along._PATHS
