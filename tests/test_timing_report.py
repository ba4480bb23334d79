"""simulate's summary keeps the controller's construction (the C backend's first compile)
apart from the closed loop's time (docs/simulate.md)."""
from __future__ import annotations

import time

import pytest

from ahcgen.simulate import run as run_module
from ahcgen.simulate.run import Options, format_summary, simulate


def test_the_construction_is_timed_apart_from_the_loop(built, monkeypatch):
    """A controller whose construction takes 1.5 s (a stand-in for the compile) shows up in
    compile_seconds, not in wall_seconds (20 ticks of planar3: milliseconds)."""
    b, pkg = built("planar3")
    real = run_module.ControllerAdapter

    class Slow(real):
        def __init__(self, *a, **kw):
            time.sleep(1.5)
            super().__init__(*a, **kw)

    monkeypatch.setattr(run_module, "ControllerAdapter", Slow)
    s = simulate(b.spec, pkg, Options(controller="lagrange", duration=0.02), progress=False,
                 identifiable=False).summary
    assert s["compile_seconds"] >= 1.5 and 0 < s["wall_seconds"] < 1.5
    monkeypatch.setattr(run_module, "ControllerAdapter", real)
    fast = simulate(b.spec, pkg, Options(controller="lagrange", duration=0.02), progress=False,
                    identifiable=False).summary
    assert fast["compile_seconds"] < 1.5


@pytest.mark.parametrize("backend, compile_s, shown", [("c", 12.5, True), ("c", 0.01, False), ("python", 3.0, False)])
def test_the_summary_line_names_the_compile(backend, compile_s, shown):
    s = {"robot": "r", "controller": "lagrange", "backend": backend, "force_feedback": "algebraic", "Kf": 2.0,
         "ticks": 11, "dt": 0.001, "duration": 0.01, "wall_seconds": 0.25, "compile_seconds": compile_s,
         "initial_error": 0.05, "param_scale": 0.8}
    text = format_summary(s)
    assert "simulated in 0.25 s" in text
    assert ("+ 12.50 s compiling or loading the C backend" in text) == shown, text
