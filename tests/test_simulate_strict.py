"""``ahcgen simulate --strict``: exit 0 by default whatever the run did; with --strict, exit 1 and
one line on stderr naming the reason when the contact is lost after the settling window, a
joint limit is crossed or the run stops; the JSON summary's ``strict`` block says the same.

Short runs of the planar3 wall (a surface robot) and variants of it: a desired force that
turns into a pull at t = 0.2 s (the rigid plant then pulls, f < 0; MuJoCo's tool leaves the
wall), a velocity limit the recovery from the initial error crosses, and the delayed force
feedback with Kf = 4 (diverges, docs/theory.md section 6).  The expected times are read from
the recorded series (the CSV), not from the verdict's code.
"""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml

from helpers import SURFACES, run_cli, write_variant

from ahcgen.simulate.setup import prepare

#: the desired force 5 N until t = 0.2 s, a pull from t = 0.25 s on
PULL = "5 - 25*t"


@pytest.fixture(scope="module")
def robots(tmp_path_factory, monkeypatch_module):
    """name -> robot.yaml path, every package built once into this module's cache (so the
    command line prints no build progress on stderr)."""
    root = tmp_path_factory.mktemp("strict")
    monkeypatch_module.setenv("AHCGEN_CACHE", str(root / "cache"))
    base = yaml.safe_load(SURFACES["planar3_wall"].read_text())
    base["trajectory"]["duration"] = 1.0
    docs = {"wall": base,
            "pull": {**base, "name": "wall_pull",
                     "trajectory": {**base["trajectory"], "lambda_d": {"q3": PULL}}},
            # |dq1d| <= 0.165 rad/s: the desired motion stays below, the recovery does not
            "slow": {**base, "name": "wall_slow", "joints": {"q1": {"velocity": 0.18}}}}
    paths = {}
    for name, doc in docs.items():
        paths[name] = write_variant(root, doc, filename=f"{name}.yaml")
        prepare(paths[name])
    return paths


def cli(path, *args):
    return run_cli("simulate", path, "--controller", "lagrange", *args)


def one_line(res) -> str:
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    return lines[0]


def test_a_clean_run_passes(robots):
    res = cli(robots["wall"], "--duration", 0.3, "--strict", "--json")
    assert res.returncode == 0, res.output
    v = json.loads(res.stdout)["strict"]
    assert v == {"passed": True, "reason": None, "settle_s": 0.2, "contact_lost_after_settle_s": 0.0,
                 "contact_lost_after_settle_first_t": None, "limits_crossed": 0, "stopped": False}
    assert res.stderr == ""


def test_contact_lost_after_the_settling_window(robots, tmp_path):
    out = tmp_path / "run.csv"
    plain = cli(robots["pull"], "--duration", 0.4, "--json", "--csv", out)
    assert plain.returncode == 0, plain.output  # the default stays 0
    rows = list(csv.DictReader(out.open()))
    t = np.array([float(r["t"]) for r in rows])
    f = np.array([float(r["lambda_q3"]) for r in rows])
    pulling = (f < 0) & (t > 0.2)
    assert pulling.any() and not ((f < 0) & (t <= 0.2)).any()
    v = json.loads(plain.stdout)["strict"]
    assert not v["passed"] and not v["stopped"] and v["limits_crossed"] == 0
    assert v["contact_lost_after_settle_first_t"] == pytest.approx(t[pulling][0])
    assert v["contact_lost_after_settle_s"] == pytest.approx(pulling.sum() * 0.001)

    res = cli(robots["pull"], "--duration", 0.4, "--strict")
    assert res.returncode == 1
    line = one_line(res)
    assert line.startswith(f"ahcgen: {robots['pull']}: --strict: ") and "f < 0" in line
    assert "settling window of 0.2 s" in line and f"first at t = {t[pulling][0]:.6g} s" in line
    # a settling window past the pull forgives it
    late = cli(robots["pull"], "--duration", 0.4, "--strict", "--settle", 0.4, "--json")
    assert late.returncode == 0 and json.loads(late.stdout)["strict"]["passed"]


def test_contact_lost_on_mujoco(robots):
    pytest.importorskip("mujoco")
    res = cli(robots["pull"], "--duration", 0.35, "--plant", "mujoco", "--strict", "--json")
    assert res.returncode == 1, res.output
    s = json.loads(res.stdout)
    assert "the contact was lost" in one_line(res)
    v = s["strict"]
    assert v["contact_lost_after_settle_s"] > 0 and v["contact_lost_after_settle_first_t"] > 0.2
    assert s["mujoco"]["liftoff_last_t"] == pytest.approx(0.35)  # the tool stays off the wall


def test_a_crossed_limit(robots, tmp_path):
    out = tmp_path / "run.csv"
    res = cli(robots["slow"], "--duration", 0.3, "--strict", "--json", "--csv", out)
    assert res.returncode == 1, res.output
    line = one_line(res)
    assert "joint q1 crossed its velocity limit 0.18 rad/s at t = " in line
    s = json.loads(res.stdout)
    assert s["strict"]["limits_crossed"] == 1 and not s["strict"]["passed"]
    assert s["strict"]["contact_lost_after_settle_s"] == 0.0
    assert cli(robots["slow"], "--duration", 0.3).returncode == 0  # without --strict: 0


def test_a_run_that_stops(robots):
    for strict in ((), ("--strict",)):
        res = cli(robots["wall"], "--duration", 0.3, "--force-feedback", "delayed", "--kf", 4, "--json", *strict)
        assert res.returncode == 1, res.output  # a stopped run exits 1 with or without --strict
        line = one_line(res)
        assert "simulation stopped" in line and "diverged" in line
        v = json.loads(res.stdout)["strict"]
        assert v["stopped"] and not v["passed"] and v["reason"].startswith("the run stopped: simulation stopped at")
        assert "\n" not in v["reason"]


@pytest.mark.parametrize("value", ["-1", "nan", "inf"])
def test_a_bad_settling_window_is_refused(robots, value):
    res = cli(robots["wall"], "--duration", 0.01, "--settle", value)
    assert res.returncode == 2 and "--settle" in one_line(res)
