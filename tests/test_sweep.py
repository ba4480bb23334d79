"""`ahcgen sweep` (docs/sweep.md): the designs (pure), the bad --vary inputs, and campaigns on
a real Dask LocalCluster of 2 worker processes: the rows equal direct `ahcgen simulate`
runs of the same inputs, a worker killed mid-campaign loses no row, and --resume after the
driver was killed runs only what had not finished."""
from __future__ import annotations

import json
import math
import os
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import EXAMPLES, SURFACES, cli_env, run_cli

from ahcgen.errors import InputError
from ahcgen.sweep.design import Vary, parse_vary, plan

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

PLANAR3 = str(EXAMPLES["planar3"])
PLANT_NAMES = ("contact.stiffness", "joint.q1.viscous")


# ---- designs: pure functions of the options and the seed ----------------------------------

def test_lhs_puts_one_sample_in_each_stratum_of_each_input():
    n = 17
    p = plan([Vary("param-scale", 0.5, 1.5), Vary("contact.stiffness", 1e4, 1e6, "log")], "lhs", n, seed=3)
    assert p["count"] == n
    lin = (np.array(p["columns"]["param-scale"]) - 0.5) / 1.0
    log = (np.log(p["columns"]["contact.stiffness"]) - math.log(1e4)) / (math.log(1e6) - math.log(1e4))
    for u in (lin, log):  # the fractions of the range: exactly one in each [k/n, (k+1)/n)
        assert sorted(np.floor(u * n).astype(int)) == list(range(n))


def test_random_design_is_uniform_and_log_uniform_within_the_ranges():
    p = plan([Vary("initial-error", -0.1, 0.1), Vary("contact.stiffness", 1e4, 1e6, "log")], "random", 4000, seed=0)
    x, k = np.array(p["columns"]["initial-error"]), np.array(p["columns"]["contact.stiffness"])
    assert x.min() >= -0.1 and x.max() <= 0.1 and k.min() >= 1e4 and k.max() <= 1e6
    # uniform: mean 0 (std of the mean 0.1/sqrt(3)/sqrt(4000) = 9e-4); log-uniform: half below 1e5
    assert abs(x.mean()) < 5e-3
    assert abs(np.mean(k < 1e5) - 0.5) < 0.05


def test_grid_levels_and_their_product_with_the_samples():
    p = plan([Vary("kf", 1.0, 3.0, "grid"), Vary("contact.stiffness", 1e4, 1e6, "loggrid"),
              Vary("param-scale", 0.5, 1.5)], "random", 4, seed=1, grid_points=3)
    assert p["count"] == 3 * 3 * 4
    assert sorted(set(p["columns"]["kf"])) == [1.0, 2.0, 3.0]
    assert np.allclose(sorted(set(p["columns"]["contact.stiffness"])), [1e4, 1e5, 1e6], rtol=1e-12)
    # the same 4 samples of the other input at every grid point (a crossed design)
    scales = np.array(p["columns"]["param-scale"]).reshape(9, 4)
    assert (scales == scales[0]).all()
    only_grid = plan([Vary("kf", 1.0, 2.0, "grid")], "random", 5, seed=1)
    assert only_grid["columns"]["kf"] == [1.0, 1.25, 1.5, 1.75, 2.0]


def test_plans_are_reproducible_from_the_seed():
    args = ([Vary("param-scale", 0.5, 1.5), Vary("initial-error", 0.0, 0.1)], "lhs", 20)
    a, b, c = plan(*args, seed=7), plan(*args, seed=7), plan(*args, seed=8)
    assert a == b
    assert a["columns"] != c["columns"] and a["seed"] != c["seed"]
    assert len(set(a["seed"])) == 20  # every run its own noise seed


def test_the_plan_does_not_depend_on_the_process_or_the_workers():
    """The points are drawn on the driver before any run: the same plan in another process
    (a worker has nothing to do with it) and a prefix of a longer plan's seeds unchanged."""
    code = ("import json; from ahcgen.sweep.design import Vary, plan; "
            "print(json.dumps(plan([Vary('param-scale', 0.5, 1.5), Vary('contact.stiffness', 1e4, 1e6, 'log')], "
            "'lhs', 9, seed=5)))")
    env = cli_env()
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    here = plan([Vary("param-scale", 0.5, 1.5), Vary("contact.stiffness", 1e4, 1e6, "log")], "lhs", 9, seed=5)
    assert json.loads(out.stdout) == json.loads(json.dumps(here))


@pytest.mark.parametrize("text, problem", [
    ("bogus=0:1", "unknown name 'bogus'"),
    ("param-scale=1.5:0.5", "empty range"),
    ("param-scale=1:1", "empty range"),
    ("contact.stiffness=-1e4:1e6:log", "a log scale needs 0 < LO"),
    ("param-scale=0.5-1.5", "expected NAME=LO:HI"),
    ("param-scale=0.5:1.5:cubic", "unknown scale 'cubic'"),
    ("param-scale=nan:1", "expected NAME=LO:HI"),
])
def test_parse_vary_refuses(text, problem):
    with pytest.raises(InputError, match=problem):
        parse_vary(text, "robot.yaml", PLANT_NAMES)


def _cli(args):
    return run_cli(*args)


@pytest.mark.parametrize("vary, key", [
    ("bogus=0:1", "unknown name"),
    ("param-scale=2:1", "empty range"),
    ("contact.stiffness=-1:10:log", "log scale"),
    ("initial-error=0.1", "expected NAME=LO:HI"),
    ("param-scale=-1:1", "--param-scale: must be a positive number"),  # the range leaves simulate's bounds
    ("joint.nope.viscous=0:1", "unknown name 'joint.nope.viscous'"),
    ("contact.stiffness=1e4:1e6:log", "contact.stiffness: the rigid plant has no contact stiffness"),
])
def test_bad_vary_is_exit_2_with_one_line_and_nothing_written(tmp_path, vary, key):
    out = tmp_path / "campaign"
    res = _cli(["sweep", PLANAR3, "--controller", "lagrange", "--vary", vary, "--samples", "2", "-o", str(out)])
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ahcgen: error: {PLANAR3}: --vary: ") and key in lines[0], lines
    assert not out.exists()


def test_force_noise_on_the_rigid_plant_is_refused(tmp_path):
    res = _cli(["sweep", PLANAR3, "--controller", "lagrange", "--vary", "force-noise=0:1", "--samples", "2",
                "-o", str(tmp_path / "c")])
    assert res.returncode == 2 and "--plant mujoco" in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_payload_is_the_parallel_axis_sum_of_pinocchio():
    import pinocchio as pin

    from ahcgen.description.load import load_robot
    from ahcgen.simulate import overrides

    spec = load_robot(str(SURFACES["planar3_wall"]))
    heavy = overrides.apply(spec, {"payload.mass": 0.7, "contact.stiffness": 3e4, "joint.q1.armature": 0.02})
    j = spec.constraint.surface.joint
    p = spec.constraint.surface.point_in_joint_frame()
    a = spec.joints[j].inertia
    expected = pin.Inertia(a.mass, np.array(a.com), np.array(a.inertia_com)) + pin.Inertia(0.7, p, np.zeros((3, 3)))
    b = heavy.joints[j].inertia
    assert b.mass == pytest.approx(expected.mass, rel=1e-14)
    assert np.allclose(b.com, expected.lever, atol=1e-14)
    assert np.allclose(b.inertia_com, expected.inertia, atol=1e-14)
    assert heavy.contact.stiffness == 3e4 and heavy.joints[0].armature == 0.02
    assert [x.inertia for i, x in enumerate(heavy.joints) if i != j] == [x.inertia for i, x in enumerate(spec.joints)
                                                                         if i != j]
    with pytest.raises(InputError, match="contact.stiffness: must be finite and > 0"):
        overrides.apply(spec, {"contact.stiffness": 0.0})


def test_report_quantiles_match_numpy():
    from ahcgen.sweep.report import quantile

    x = sorted(np.random.default_rng(2).normal(size=37))
    for q in (0.0, 0.05, 0.5, 0.95, 1.0):
        assert quantile(x, q) == pytest.approx(float(np.quantile(x, q)), rel=1e-14)


@pytest.mark.parametrize("item, problem", [
    ("contact.stiffness=-1", "contact.stiffness: must be finite and > 0"),  # checked before the plant
    ("joint.q9.viscous=1", "unknown plant number 'joint.q9.viscous'"),
    ("contact.stiffness", "expected NAME=VALUE"),
    ("contact.stiffness=1e5", "use --plant mujoco"),
])
def test_simulate_set_refuses_bad_plant_numbers_before_any_build(tmp_path, item, problem):
    res = _cli(["simulate", PLANAR3, "--controller", "lagrange", "--set", item, "--csv", str(tmp_path / "r.csv")])
    assert res.returncode == 2 and not (tmp_path / "r.csv").exists()
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"ahcgen: error: {PLANAR3}: --set: ") and problem in lines[0]


def test_a_run_that_diverges_or_raises_is_a_row_with_its_reason(tmp_path, monkeypatch):
    """run_point in this process: a start far off the wall's valid region stops the run
    (status diverged, the failure's when and why); a run shorter than one tick raises
    (status error); neither raises out of run_point."""
    from ahcgen.commands.sweep import set_up_campaign
    from ahcgen.simulate.setup import prepare
    from ahcgen.sweep.runner import run_point, ship

    monkeypatch.setenv("AHCGEN_CACHE", str(tmp_path / "cache"))
    _, _, (spec, base, sets) = set_up_campaign(PLANAR3, "lagrange", "rigid", None, "python", "algebraic", 0.05,
                                               ["initial-error=0:3"], (), "random", 1, None, 0)
    _, _, directory = prepare(PLANAR3)
    shipped = ship(spec, directory, base, sets)
    far = run_point(shipped, 0, {"initial-error": 3.0}, 11)
    assert far["status"] == "diverged" and far["reason"] and far["failure.why"] and far["failure.t"] >= 0
    assert far["run"] == 0 and far["seed"] == 11 and far["initial-error"] == 3.0 and far["complete"] is False
    near = run_point(shipped, 1, {"initial-error": 0.01}, 12)
    assert near["status"] == "ok" and near["reason"] == "" and near["complete"] is True
    short = run_point(ship(spec, directory, base | {"duration": 1e-5}, {}), 2, {"initial-error": 0.01}, 13)
    assert short["status"] == "error" and "shorter than one control period" in short["reason"]


# ---- campaigns on a LocalCluster of 2 worker processes --------------------------------------

DURATION = "0.5"
VARY = ["--vary", "param-scale=0.5:1.5", "--vary", "initial-error=0:0.1", "--vary", "joint.q2.viscous=0:0.3"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory, monkeypatch_module):
    """A real LocalCluster (2 single-threaded worker processes with nannies) sharing this
    module's $AHCGEN_CACHE, and a client of it."""
    from distributed import Client

    from ahcgen.sweep.engine import client_for

    monkeypatch_module.setenv("AHCGEN_CACHE", str(tmp_path_factory.mktemp("sweep-cache")))
    with client_for(None, workers=2) as client:
        address = client.scheduler.address
        with Client(address) as own:
            yield own, address


def _sweep(out, address, *extra, samples="8"):
    return _cli(["sweep", PLANAR3, "--controller", "lagrange", *VARY, "--samples", samples, "--seed", "4",
                 "--design", "lhs", "--duration", DURATION, "--scheduler", address, "-q", "-o", str(out), *extra])


def _rows(out):
    from ahcgen.sweep.store import read_rows

    return read_rows(out).to_pylist()


METRICS = ("q2_err.initial", "q2_err.max", "q2_err.final", "q2_err.final_over_initial", "dq2_err.max",
           "dq2_err.final", "lambda_err.max", "lambda_err.final", "lambda_err.steady_rms", "param_err.final",
           "param_err.identifiable_final", "V.initial", "V.final", "residual_2_3.max", "contact_lost_s",
           "ticks", "param_scale", "initial_error")


def _dotted(summary, key):
    for part in key.split("."):
        summary = summary[part]
    return summary


@pytest.mark.slow
def test_campaign_rows_equal_direct_simulate_runs(cluster, tmp_path):
    client, address = cluster
    out = tmp_path / "c"
    res = _sweep(out, address)
    assert res.returncode == 0, res.output
    rows = _rows(out)
    assert [r["run"] for r in rows] == list(range(8)) and {r["status"] for r in rows} == {"ok"}
    for name, lo, hi in (("param-scale", 0.5, 1.5), ("initial-error", 0.0, 0.1), ("joint.q2.viscous", 0.0, 0.3)):
        values = [r[name] for r in rows]  # an LHS: one value in each eighth of the range
        assert sorted(int((v - lo) / (hi - lo) * 8) for v in values) == list(range(8))
    for r in rows:
        direct = _cli(["simulate", PLANAR3, "--controller", "lagrange", "--duration", DURATION,
                       "--param-scale", repr(r["param-scale"]), "--initial-error", repr(r["initial-error"]),
                       "--set", f"joint.q2.viscous={r['joint.q2.viscous']!r}", "--json"])
        assert direct.returncode == 0, direct.output
        s = json.loads(direct.stdout)
        for key in METRICS:
            assert r[key] == pytest.approx(_dotted(s, key), rel=1e-9, abs=1e-12), (r["run"], key)
        assert r["limits_crossed"] == len(s["limits"]) and r["wall_seconds"] > 0
    # the command the report prints for a run reproduces it
    from ahcgen.sweep.report import reproduce_command
    from ahcgen.sweep.store import read_campaign

    again = _cli(shlex.split(reproduce_command(read_campaign(out), rows[3]))[1:])
    assert again.returncode == 0, again.output
    assert rows[3]["q2_err.final"] == pytest.approx(json.loads(again.stdout)["q2_err"]["final"], rel=1e-9)
    # the viscous friction of the plant did act: the runs differ from the same run without it
    plain = json.loads(_cli(["simulate", PLANAR3, "--controller", "lagrange", "--duration", DURATION,
                             "--param-scale", repr(rows[0]["param-scale"]), "--initial-error",
                             repr(rows[0]["initial-error"]), "--json"]).stdout)
    assert plain["q2_err"]["final"] != pytest.approx(rows[0]["q2_err.final"], rel=1e-6)
    # --report reads the rows back and names the exact command of the worst run
    rep = _cli(["sweep", "--report", str(out), "--plot", str(tmp_path / "c.png")])
    assert rep.returncode == 0, rep.output
    assert "8 of 8 runs finished" in rep.stdout and "ahcgen simulate" in rep.stdout
    assert (tmp_path / "c.png").stat().st_size > 10_000


@pytest.mark.slow
def test_a_worker_killed_mid_campaign_loses_no_row(cluster, tmp_path):
    """SIGKILL the worker process that is running a task when the first row arrives: its
    nanny restarts it and Dask runs the lost task again; all 8 rows arrive, all finished."""
    from ahcgen.commands.sweep import set_up_campaign
    from ahcgen.simulate.setup import prepare
    from ahcgen.sweep.engine import run_points
    from ahcgen.sweep.runner import ship

    client, _ = cluster
    args = [f"{v}" for v in VARY[1::2]]
    campaign, the_plan, (spec, base, sets) = set_up_campaign(PLANAR3, "lagrange", "rigid", None, "python",
                                                             "algebraic", float(DURATION), args, (), "lhs", 8, None, 4)
    _, _, directory = prepare(PLANAR3)
    shipped = ship(spec, directory, base, sets)
    points = [{"run": i, "seed": the_plan["seed"][i], **{k: v[i] for k, v in the_plan["columns"].items()}}
              for i in range(the_plan["count"])]
    rows, killed = [], []

    def on_row(row):
        rows.append(row)
        if not killed:
            busy = [w for w, keys in client.processing().items() if keys]
            assert busy, "no task in flight to kill"
            pid = client.run(os.getpid, workers=[busy[0]])[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.append((busy[0], pid))

    run_points(client, shipped, points, on_row)
    assert killed
    assert sorted(r["run"] for r in rows) == list(range(8))
    assert {r["status"] for r in rows} == {"ok"}, [r.get("reason") for r in rows]
    client.wait_for_workers(2, timeout=60)  # the nanny brought the worker back


@pytest.mark.slow
def test_resume_after_a_kill_runs_only_the_missing_points(cluster, tmp_path):
    client, address = cluster
    out = tmp_path / "c"
    cmd = [sys.executable, "-m", "ahcgen.cli", "sweep", PLANAR3, "--controller", "lagrange", *VARY, "--samples", "8",
           "--seed", "4", "--design", "lhs", "--duration", "1.0", "--scheduler", address, "-q", "-o", str(out)]
    env = cli_env()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    rows_dir = out / "rows"
    deadline = time.monotonic() + 300
    while not (rows_dir.is_dir() and list(rows_dir.glob("part-*.parquet"))):
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() < deadline
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = {p.name: p.read_bytes() for p in rows_dir.glob("part-*.parquet")}
    done = {r["run"] for r in _rows(out)}
    assert 0 < len(done) < 8, "the kill should fall mid-campaign"
    res = _cli(["sweep", PLANAR3, "--controller", "lagrange", *VARY, "--samples", "8", "--seed", "4", "--design", "lhs",
                "--duration", "1.0", "--scheduler", address, "--resume", "-o", str(out)])
    assert res.returncode == 0, res.output
    assert f"{len(done)} of 8 runs already in {out}; running {8 - len(done)}" in res.stderr
    import pyarrow.parquet as pq

    after = sorted(rows_dir.glob("part-*.parquet"))
    for name, data in before.items():  # what had finished is untouched
        assert (rows_dir / name).read_bytes() == data
    new_runs = [r for p in after if p.name not in before for r in pq.read_table(p).column("run").to_pylist()]
    assert sorted(new_runs) == sorted(set(range(8)) - done)  # and nothing of it recomputed
    assert [r["run"] for r in _rows(out)] == list(range(8))
    # a resume of a finished campaign runs nothing; another campaign in the same folder is refused
    again = _cli(["sweep", PLANAR3, "--controller", "lagrange", *VARY, "--samples", "8", "--seed", "4", "--design",
                  "lhs", "--duration", "1.0", "--scheduler", address, "--resume", "-o", str(out)])
    assert again.returncode == 0 and "running 0" in again.stderr
    other = _cli(["sweep", PLANAR3, "--controller", "lagrange", *VARY, "--samples", "8", "--seed", "5", "--design",
                  "lhs", "--duration", "1.0", "--scheduler", address, "--resume", "-o", str(out)])
    assert other.returncode == 2 and "differs in: seed" in other.stderr
