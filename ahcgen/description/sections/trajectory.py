"""robot.yaml ``trajectory``: q2d(t) and lambda_d(t) with duration and dt, or a task-space
``task`` (description/task.py) with lambda_d per surface equation; then sampled
(sections/trajectory_samples.py)."""
from __future__ import annotations

import math
from collections.abc import Mapping

from ahcgen.description.bounds import MAX_DURATION, MAX_TICKS
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import T, Constraint, Trajectory
from ahcgen.description.sections.constraint import read_joint_mapping
from ahcgen.description.sections.trajectory_samples import check_trajectory
from ahcgen.description.task import check_lambda_list, read_task

KEY = "trajectory"


def _time_only(names: tuple[str, ...]) -> dict[str, str]:
    return {n: f"{n}: trajectories are functions of t only" for n in names}


def read_trajectory(r: Reader, value, names: tuple[str, ...], constraint: Constraint,
                    locked: Mapping[str, float]) -> tuple[Trajectory, bytes]:
    """The trajectory and the bytes of a task's CSV (b"" without one; for the input hash)."""
    if isinstance(value, dict) and "task" in value:
        return read_task_trajectory(r, value, names, constraint, locked)
    if constraint.auto_dependent:
        r.fail(join(KEY, "task"), "missing: dependent: auto needs a task trajectory (trajectory.task)")
    tr = r.mapping(value, KEY, required=("q2d", "lambda_d", "duration", "dt"))
    dep = [names[i] for i in constraint.dependent]
    ind = [names[i] for i in constraint.independent]
    time_only = _time_only(names)
    if isinstance(tr["lambda_d"], list) and constraint.surface is not None:
        tr = dict(tr, lambda_d=dict(zip(dep, check_lambda_list(r, tr["lambda_d"], join(KEY, "lambda_d"),
                                                               len(dep)))))
    q2d_raw = read_joint_mapping(r, tr["q2d"], join(KEY, "q2d"), ind, dep, locked, "independent",
                                 "q2d gives the independent joints only (the dependent "
                                 "ones follow from the constraint)")
    lam_raw = read_joint_mapping(r, tr["lambda_d"], join(KEY, "lambda_d"), dep, ind, locked,
                                 "dependent", "lambda_d gives one force per dependent joint")
    q2d = tuple(r.expression(q2d_raw[n], join(join(KEY, "q2d"), n), {"t": T}, time_only) for n in ind)
    lam = tuple(r.expression(lam_raw[n], join(join(KEY, "lambda_d"), n), {"t": T}, time_only) for n in dep)
    duration = r.number(tr["duration"], join(KEY, "duration"), positive=True, limit=MAX_DURATION, unit=" s")
    dt = r.number(tr["dt"], join(KEY, "dt"), positive=True)
    _check_ticks(r, duration, dt)
    trajectory = Trajectory(q2d=q2d, lambda_d=lam, duration=duration, dt=dt)
    check_trajectory(r, trajectory, constraint, names)
    return trajectory, b""


def _check_ticks(r: Reader, duration: float, dt: float) -> None:
    """dt within the duration, and at most MAX_TICKS ticks."""
    if dt > duration:
        r.fail(join(KEY, "dt"), f"dt = {dt:g} is longer than duration = {duration:g}")
    ticks = duration / dt + 1  # both bounded above: finite
    if ticks > MAX_TICKS:
        r.fail(join(KEY, "dt"), f"{ticks:.6g} ticks (duration/dt + 1) exceed the limit "
                                f"of {MAX_TICKS} ticks")


def read_task_trajectory(r: Reader, value, names: tuple[str, ...], constraint: Constraint,
                         locked: Mapping[str, float]) -> tuple[Trajectory, bytes]:
    """trajectory.task (description/task.py), lambda_d per surface equation, duration, dt."""
    if constraint.surface is None:
        r.fail(join(KEY, "task"), "a task trajectory needs a surface constraint (constraint.surface); "
                                  "with constraint.omega give trajectory.q2d")
    tr = r.mapping(value, KEY, required=("task", "lambda_d", "dt"), optional=("duration",))
    task, csv_bytes = read_task(r, tr["task"], join(KEY, "task"), names)
    lam = _task_lambda(r, tr["lambda_d"], names, constraint, locked)
    dt = r.number(tr["dt"], join(KEY, "dt"), positive=True)
    if "duration" in tr:
        duration = r.number(tr["duration"], join(KEY, "duration"), positive=True,
                            limit=MAX_DURATION, unit=" s")
    elif task.kind == "file":
        duration = task.samples[-1][0]
    elif task.kind == "waypoints":
        from ahcgen.motion.target import waypoint_duration

        duration = math.ceil(waypoint_duration(task) / dt - 1e-9) * dt
    else:
        r.fail(join(KEY, "duration"), "missing required key (only waypoints and file give their own)")
    _check_ticks(r, duration, dt)
    trajectory = Trajectory(q2d=(), lambda_d=lam, duration=duration, dt=dt, task=task)
    check_trajectory(r, trajectory, constraint, names)
    return trajectory, csv_bytes


def _task_lambda(r: Reader, value, names: tuple[str, ...], constraint: Constraint,
                 locked: Mapping[str, float]) -> tuple:
    """A task trajectory's lambda_d: a list in the order of phi (or, with named dependent
    joints, a mapping of them)."""
    key = join(KEY, "lambda_d")
    dep = [names[i] for i in constraint.dependent]
    time_only = _time_only(names)
    if isinstance(value, list):
        items = check_lambda_list(r, value, key, len(dep))
        return tuple(r.expression(e, join(key, i), {"t": T}, time_only) for i, e in enumerate(items))
    if constraint.auto_dependent:
        r.fail(key, "with dependent: auto give a list, one force per surface equation in the order of phi")
    raw = read_joint_mapping(r, value, key, dep, [n for n in names if n not in dep], locked,
                             "dependent", "lambda_d gives one force per dependent joint")
    return tuple(r.expression(raw[n], join(key, n), {"t": T}, time_only) for n in dep)


__all__ = ["read_trajectory", "read_task_trajectory"]
