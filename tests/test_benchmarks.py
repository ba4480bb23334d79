"""The benchmark programs (and the studies of docs/studies/) still build against today's
generated C (they are not run for their numbers here: timings go to benchmarks/, never into
assertions).

benchmarks/bench_ticks.py's C harness is rendered, compiled and run for a few ticks;
benchmarks/bench_vs_rnea.py's per-example cases and its driver are rendered and compiled
(linking them needs Pinocchio's C++ object, about 90 s to compile, so that step stays in
the benchmark).  Both broke once silently when a step argument was added; this catches it.
benchmarks/mca_floor.py's cut of a kernel's assembly is checked where llvm-mca is installed.
"""
from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
sys.path.insert(0, str(ROOT / "docs" / "studies"))

import bench_ticks  # noqa: E402
import bench_vs_rnea  # noqa: E402
import harness  # noqa: E402


@pytest.fixture(scope="module")
def package(built, tmp_path_factory):
    b, _ = built("planar3")
    out = tmp_path_factory.mktemp("bench")
    return b, bench_ticks.write_package(b, out), out


def test_tick_harness_compiles_and_runs_every_controller(package):
    b, root, work = package
    times = bench_ticks.time_c(b, root, work, ticks=200, runs=1)
    assert sorted(times) == sorted(b.controllers)
    assert all(math.isfinite(t) and t > 0 for t in times.values()), times


def test_one_binary_cases_and_driver_compile(package):
    b, root, work = package
    cases = work / "cases_planar3.c"
    cases.write_text(bench_vs_rnea.cases_source(b))
    driver = work / "driver.c"
    driver.write_text(harness.render(bench_vs_rnea.HERE / "driver.c.jinja", examples=[{"name": "planar3"}]))
    cc = os.environ.get("CC", "gcc")
    for src in (cases, driver):
        r = subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Werror", f"-I{root / 'c'}", "-c", str(src),
                            "-o", str(src.with_suffix(".o"))], capture_output=True, text=True)
        assert r.returncode == 0, f"{src.name}:\n{r.stderr}"
    text = cases.read_text()
    for c in b.controllers.values():  # every controller's step is called
        assert f"_step(&gains_{c.name}," in text, c.name


def test_tick_parts_compile(package):
    """benchmarks/bench_parts.py's parts of the Newton-Euler and Lagrange ticks, printed for
    planar3 with the controller's own helpers, and its driver compile warning-free; each
    part costs more than the one it extends."""
    import bench_parts

    b, root, work = package
    src, views, ops = bench_parts.kernels_source(b, (root / "c" / "planar3_newton_euler.c").read_text(),
                                                 bench_parts.all_parts(b))
    assert [v["name"] for v in views] == ["plain_rnea", "recursion", "recursion_w", "lagrange_regressor",
                                          "lagrange_torque", "lagrange_torque_y"]
    assert ops["plain_rnea"] < ops["recursion"] < ops["recursion_w"]
    assert ops["lagrange_torque"] < ops["lagrange_torque_y"] <= b.controllers["lagrange"].kernel.op_counts()["total"]
    driver = harness.render(bench_parts.DRIVER, name="planar3", parts=views, steps=[
        {"name": "newton_euler_step", "index": 2}, {"name": "lagrange_step", "index": 0}])
    cc = os.environ.get("CC", "gcc")
    for name, text in (("parts_planar3.c", src), ("driver_parts.c", driver)):
        path = work / name
        path.write_text(text)
        r = subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-Werror", "-c", str(path), "-o",
                            str(path.with_suffix(".o"))], capture_output=True, text=True)
        assert r.returncode == 0, f"{name}:\n{r.stderr}"


def test_grouped_newton_euler_count_is_exact(built):
    """docs/studies/count_ne_grouped.py: the Newton-Euler tick with only the base parameters
    of C2)'s regressor adapted reproduces the standard tick's torque and power identity
    (w = T' w_B) at sampled states, and costs fewer operations."""
    import count_ne_grouped

    b, _ = built("planar3")
    r = count_ne_grouped.measure(b.spec)
    assert r["d_tau"] < 1e-10 and r["d_w"] < 1e-10, r
    assert 0 < r["base"] < r["standard"] == 30
    assert r["ops_grouped"] < r["ops_standard"]


@pytest.mark.skipif(not (harness._has("llvm-mca") and harness._has("gcc")), reason="needs gcc and llvm-mca")
def test_mca_floor_reads_a_kernel(tmp_path):
    """benchmarks/mca_floor.py cuts one kernel's assembly out of the golden planar3 C and
    reads llvm-mca's figures: the cut is the whole kernel (its return and its stores to the
    outputs are in it, the prologue's stack alignment first) and the throughput floor is
    below the simulated call."""
    import mca_floor

    src = ROOT / "generated" / "planar3" / "c" / "planar3_newton_euler.c"
    body = mca_floor.kernel_assembly(src, "planar3_newton_euler_kernel", tmp_path)
    ops = [line.split()[0] for line in body]
    assert "ret" in ops and ops[0] in ("leaq", "pushq", "subq", "andq", "movq"), body[:3]
    stores = [line for line in body if re.search(r"vmovsd\s+%xmm\d+, -?\d*\(%r(?!sp|bp)", line)]
    assert len(stores) >= 3, "the kernel's stores to tau and y"
    r = mca_floor.mca(body, "znver3", tmp_path)
    assert r["Instructions"] == len(body)
    assert 0 < r["Block RThroughput"] < r["Total Cycles"]
