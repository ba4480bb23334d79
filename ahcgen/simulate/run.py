"""The closed loop: a generated controller on the true constrained plant.

Fixed step h = the control period (the table's dt for the table controller, the
trajectory's dt otherwise).  At every tick k (t_k = k h) the controller is evaluated once
on the sampled state (``tick``, with the force loop of docs/theory.md section 6); its outputs are
held over the tick (zero-order hold, ``integrator``): the torque tau_k drives a classical
RK4 step of the plant (q2, dq2), and the estimate is integrated over the tick with the held
rate, theta_{k+1} = theta_k + h dtheta_k.  ``setup`` prepares the options and the
generated package, ``recorder`` keeps the time series (and the CSV), ``failures`` says why
a run stopped, ``summary`` reduces the series.

Data flow per tick: state -> control_tick -> measure -> Recorder.record -> check_limits ->
hold_step -> next state.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from .adapter import ControllerAdapter
from .failures import (LIMITS, Diagnosis, SimulationFailure, check_limits, diagnose_constraint,
                       divergence_note, explain)
from .identifiable import identifiable_basis
from .integrator import hold_step
from .plant import Plant
from .recorder import Recorder, Result, measure, series_names
from .setup import CONTROLLERS, FEEDBACK, Options, prepare, tick_count
from .summary import V_TOL_FACTOR, V_TOL_REL, format_summary, summarize
from .tick import control_tick
from .verdict import verdict


def simulate(spec, pkg, opts: Options, csv_path=None, progress: bool | None = None,
             identifiable: bool = True) -> Result:
    """Run the closed loop; returns the Result, or raises SimulationFailure (with the partial
    Result) when the run leaves the constraint's region, meets a singular Mbar, a NaN or
    diverges.  ``csv_path``: the time series is written row by row as it is computed.
    ``opts.plant == "mujoco"``: the soft-contact MuJoCo plant (mujoco_plant.py) instead.
    The summary's ``strict`` block (verdict.py) says whether ``simulate --strict`` passes."""
    opts.validate(spec.source)
    try:
        if opts.plant == "mujoco":
            from .mujoco_run import simulate_mujoco

            result = simulate_mujoco(spec, pkg, opts, csv_path, progress, identifiable)
        else:
            result = _simulate_rigid(spec, pkg, opts, csv_path, progress, identifiable)
    except SimulationFailure as exc:
        if exc.result is not None:
            exc.result.summary["strict"] = verdict(exc.result, opts.settle, failure=exc)
        raise
    result.summary["strict"] = verdict(result, opts.settle)  # what --strict fails on
    return result


def _simulate_rigid(spec, pkg, opts: Options, csv_path, progress, identifiable) -> Result:
    setup0 = time.perf_counter()
    ctrl = ControllerAdapter(pkg, opts)  # the C backend compiles here on its first use
    setup = time.perf_counter() - setup0
    wall0 = time.perf_counter()
    plant = Plant(spec, pkg.model)
    K = tick_count(spec, opts, ctrl.dt, ctrl.table)
    names = series_names(pkg.model, opts.controller, ctrl.true)
    basis = identifiable_basis(pkg, spec, opts.controller) if identifiable else None
    diag = Diagnosis(spec, names["independent"], ctrl.dt)
    rec = Recorder(names, basis, ctrl.Gamma, ctrl.true, ctrl.dt, csv_path)

    def result(complete: bool) -> Result:
        arrays = rec.arrays()
        return Result(summarize(arrays, opts, spec, ctrl.Kf, ctrl.dt, basis, time.perf_counter() - wall0, complete,
                                setup=setup), arrays, names)

    bar = _progress_bar(K, f"{spec.name} {opts.controller}", progress)
    err_state = np.seterr(invalid="ignore", divide="ignore", over="ignore")  # NaNs are checked explicitly
    try:
        _closed_loop(K, ctrl, plant, opts, rec, diag, basis, names, bar)
    except SimulationFailure as exc:
        exc.result = result(complete=False)
        explain(exc, divergence_note(exc.result.series, pkg.model, ctrl.ctrl, names["independent"]))
        raise
    finally:
        np.seterr(**err_state)
        if bar is not None:
            bar.close()
        rec.close()
    return result(complete=True)


def _closed_loop(K, ctrl, plant, opts, rec, diag, basis, names, bar) -> None:
    """Ticks 0..K from the desired state at t = 0 plus the initial error."""
    dt = ctrl.dt
    des = ctrl.desired(0)
    lam_scale = 1.0 + float(np.abs(des[3]).max(initial=0.0))
    true_scale = 1.0 + float(np.abs(ctrl.true).max(initial=0.0))
    Kf_inv = np.linalg.inv(ctrl.Kf)
    algebraic = opts.force_feedback == "algebraic"
    q2 = np.array(des[0], dtype=float) + opts.initial_error
    dq2 = np.array(des[1], dtype=float)
    est = ctrl.initial.copy()
    z = ctrl.initial_force_state()
    lam_prev = np.array(des[3], dtype=float)
    for k in range(K + 1):
        des = ctrl.desired(k)
        tick = control_tick(k, q2, dq2, des, est, z, lam_prev, ctrl, plant, algebraic, Kf_inv, diag)
        row = measure(k, dt, q2, dq2, des, est, tick, ctrl, plant, basis)
        rec.record(row)
        check_limits(k, diag, q2, row.q2t, dq2, row.lam - row.lam_d, row.tau, row.perr_vec, row.V, names,
                     lam_scale, true_scale)
        lam_prev = tick.lam
        if k == K:
            break
        q2, dq2, est, z = hold_step(k, plant, tick, q2, dq2, est, z, dt, diag)
        if bar is not None:
            bar.update(1)


def _progress_bar(total: int, desc: str, progress: bool | None):
    """A tqdm bar on stderr: shown with progress=True, none with False, and with None
    shown only on a terminal."""
    if progress is False:
        return None
    from tqdm import tqdm

    return tqdm(total=total, file=sys.stderr, unit="tick", delay=1.5, mininterval=0.25, leave=False,
                desc=desc, disable=False if progress else None)


__all__ = ["Options", "Result", "SimulationFailure", "simulate", "prepare", "format_summary",
           "identifiable_basis", "diagnose_constraint", "CONTROLLERS", "FEEDBACK", "LIMITS", "V_TOL_REL", "V_TOL_FACTOR"]
