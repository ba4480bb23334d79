"""robot.yaml ``trajectory.task``: the contact point's path in the base frame (docs/surfaces.md,
"Task-space motion").  Read and validated here into a :class:`Task`; solved for the joints
off line by ahcgen/motion.

Three ways to give the position (exactly one):

- ``position: {x: .., y: .., z: ..}``: expressions in t (metres);
- ``waypoints: [[x, y, z], ...]`` with ``speed`` (m/s) and ``accel`` (m/s^2): straight
  segments, each with a jerk-limited time law from rest to rest (ahcgen/motion/target.py);
- ``file: path.csv``: sampled poses ``t, x, y, z[, qx, qy, qz, qw]`` (relative to the yaml).

``orientation``: ``{rpy: [r, p, y]}`` (numbers or expressions in t; R = Rz(y) Ry(p) Rx(r))
of the contact frame in the base, or ``free`` (the default); a file with a quaternion gives
its own orientation.  ``posture``: joint -> value, where redundant freedom is pulled and the
first solve starts.
"""
from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import sympy

EXPRESSIONS, WAYPOINTS, FILE = "position", "waypoints", "file"
TASK_KEYS = ("position", "waypoints", "speed", "accel", "file", "orientation", "posture")
#: the CSV of sampled poses: at most this many rows and this many bytes
MAX_CSV_ROWS = 200_000
MAX_CSV_BYTES = 20_000_000
MAX_WAYPOINTS = 10_000
#: |x|, |y|, |z| of a requested position, metres
MAX_POSITION = 100.0
#: speed (m/s) and acceleration (m/s^2) bounds of a waypoint time law
MAX_SPEED, MAX_ACCEL = 100.0, 1e4


@dataclass(frozen=True)
class Task:
    """The validated ``trajectory.task``.  Positions in metres, base frame."""

    kind: str  # EXPRESSIONS, WAYPOINTS or FILE
    #: EXPRESSIONS: x, y, z in the time symbol T
    position: tuple[sympy.Expr, ...] = ()
    #: WAYPOINTS: the points and the time law's limits
    waypoints: tuple[tuple[float, float, float], ...] = ()
    speed: float = 0.0
    accel: float = 0.0
    #: FILE: the rows (t, x, y, z[, qx, qy, qz, qw]) and the file's name as written
    samples: tuple[tuple[float, ...], ...] = ()
    file: str = ""
    #: roll, pitch, yaw of the contact frame (expressions in T); None: orientation free (or,
    #: for a file with quaternions, the file's orientation)
    rpy: tuple[sympy.Expr, ...] | None = None
    #: (joint index, value) of the posture, robot order
    posture: tuple[tuple[int, float], ...] = ()

    @property
    def has_orientation(self) -> bool:
        return self.rpy is not None or (self.kind == FILE and len(self.samples[0]) == 8)


def read_task(r, value, key: str, names: tuple[str, ...]) -> tuple[Task, bytes]:
    """``trajectory.task`` through the primitive readers of ``r`` (description/reader.py):
    the task, and the bytes of its CSV (b"" without one; for the input hash)."""
    task = r.mapping(value, key, optional=TASK_KEYS)
    given = [k for k in (EXPRESSIONS, WAYPOINTS, FILE) if k in task]
    if len(given) != 1:
        r.fail(key, "give exactly one of position (expressions in t), waypoints (with speed "
                    "and accel) or file (a CSV of t, x, y, z[, qx, qy, qz, qw])")
    kind = given[0]
    for k in ("speed", "accel"):
        if k in task and kind != WAYPOINTS:
            r.fail(f"{key}.{k}", "only with waypoints")
    time_only = {n: f"{n}: the task is a function of t only" for n in names}
    fields: dict = {"kind": kind}
    raw = b""
    if kind == EXPRESSIONS:
        fields["position"] = _read_position(r, task["position"], key, time_only)
    elif kind == WAYPOINTS:
        fields |= _read_waypoints(r, task, key)
    else:
        name = r.string(task["file"], f"{key}.file")
        samples, raw = _read_csv(r, name, f"{key}.file")
        fields |= {"file": name, "samples": samples}
    orientation = task.get("orientation", "free")
    if orientation != "free":
        fields["rpy"] = _read_rpy(r, orientation, key, kind == FILE and len(fields["samples"][0]) == 8, time_only)
    fields["posture"] = _read_posture(r, task.get("posture", {}), key, names)
    return Task(**fields), raw


def _read_position(r, value, key: str, time_only: dict) -> tuple:
    """``position: {x, y, z}``: expressions in t."""
    from ahcgen.description.schema import T

    pos = r.mapping(value, f"{key}.position", required=("x", "y", "z"))
    return tuple(r.expression(pos[c], f"{key}.position.{c}", {"t": T}, time_only) for c in "xyz")


def _read_waypoints(r, task: dict, key: str) -> dict:
    """``waypoints: [[x, y, z], ...]`` with ``speed`` and ``accel``: the Task's fields."""
    items = r.sequence(task["waypoints"], f"{key}.waypoints")
    if len(items) < 2:
        r.fail(f"{key}.waypoints", "give at least two points")
    if len(items) > MAX_WAYPOINTS:
        r.fail(f"{key}.waypoints", f"{len(items)} points exceed the limit of {MAX_WAYPOINTS}")
    pts = tuple(r.vector(p, f"{key}.waypoints[{i}]", 3, limit=MAX_POSITION, unit=" m")
                for i, p in enumerate(items))
    for i in range(1, len(pts)):
        if pts[i] == pts[i - 1]:
            r.fail(f"{key}.waypoints[{i}]", "repeats the point before it")
    for k in ("speed", "accel"):
        if k not in task:
            r.fail(f"{key}.{k}", "missing: waypoints need speed (m/s) and accel (m/s^2)")
    return {"waypoints": pts,
            "speed": r.number(task["speed"], f"{key}.speed", positive=True, limit=MAX_SPEED, unit=" m/s"),
            "accel": r.number(task["accel"], f"{key}.accel", positive=True, limit=MAX_ACCEL, unit=" m/s^2")}


def _read_rpy(r, value, key: str, file_has_quaternion: bool, time_only: dict) -> tuple:
    """``orientation: {rpy: [r, p, y]}``: expressions in t (not with a file's quaternion)."""
    from ahcgen.description.schema import T

    o = r.mapping(value, f"{key}.orientation", required=("rpy",))
    items = r.sequence(o["rpy"], f"{key}.orientation.rpy")
    if len(items) != 3:
        r.fail(f"{key}.orientation.rpy", f"expected 3 entries (roll, pitch, yaw), got {len(items)}")
    if file_has_quaternion:
        r.fail(f"{key}.orientation", "the file gives the orientation (its quaternion columns); "
                                     "leave orientation out")
    return tuple(r.expression(e, f"{key}.orientation.rpy[{i}]", {"t": T}, time_only)
                 for i, e in enumerate(items))


def _read_posture(r, value, key: str, names: tuple[str, ...]) -> tuple[tuple[int, float], ...]:
    """``posture: {joint: value}``: (joint index, value), robot order."""
    if not isinstance(value, dict):
        r.fail(f"{key}.posture", "expected a mapping of joint -> value (rad or m)")
    out = []
    for j, v in value.items():
        if j not in names:
            r.fail(f"{key}.posture.{j}", f"unknown joint (joints: {', '.join(names)})")
        out.append((names.index(j), r.number(v, f"{key}.posture.{j}", limit=1e3)))
    return tuple(sorted(out))


def _read_csv(r, name: str, key: str) -> tuple[tuple[tuple[float, ...], ...], bytes]:
    """The rows of a CSV of sampled poses, and the file's bytes: a header line is allowed
    (non-numeric first row); 4 columns (t, x, y, z) or 8 (and qx, qy, qz, qw); t strictly
    increasing from 0."""
    path = r.path.parent / name
    if not path.is_file():
        r.fail(key, f"file not found: {name}")
    try:
        if path.stat().st_size > MAX_CSV_BYTES:
            r.fail(key, f"{name} is larger than the limit of {MAX_CSV_BYTES} bytes")
        raw = path.read_bytes()
        text = raw.decode("utf-8")
    except OSError as exc:
        r.fail(key, f"cannot read {name}: {exc.strerror}")
    except UnicodeDecodeError:
        r.fail(key, f"{name} is not UTF-8 text")
    rows: list[tuple[float, ...]] = []
    width = None
    for i, row in enumerate(csv.reader(io.StringIO(text))):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        try:
            values = tuple(float(c) for c in row)
        except ValueError:
            if not rows and i == 0:
                continue  # the header
            r.fail(key, f"{name} line {i + 1}: not a number in {','.join(row)[:80]!r}")
        if width is None:
            width = len(values)
            if width not in (4, 8):
                r.fail(key, f"{name} line {i + 1}: {width} columns; expected t, x, y, z "
                                 "[, qx, qy, qz, qw] (4 or 8)")
        if len(values) != width:
            r.fail(key, f"{name} line {i + 1}: {len(values)} columns, the first row has {width}")
        if not all(math.isfinite(v) and abs(v) <= 1e6 for v in values):
            r.fail(key, f"{name} line {i + 1}: a value is not finite or out of range")
        if width == 8:
            norm = math.sqrt(sum(v * v for v in values[4:]))
            if abs(norm - 1.0) > 1e-3:
                r.fail(key, f"{name} line {i + 1}: the quaternion has norm {norm:.6g}, not 1")
        if rows and not values[0] > rows[-1][0]:
            r.fail(key, f"{name} line {i + 1}: t = {values[0]:g} does not increase")
        rows.append(values)
        if len(rows) > MAX_CSV_ROWS:
            r.fail(key, f"{name} has more than {MAX_CSV_ROWS} rows")
    if len(rows) < 4:
        r.fail(key, f"{name}: at least 4 sampled poses needed, got {len(rows)}")
    if rows[0][0] != 0.0:
        r.fail(key, f"{name}: the first sample must be at t = 0, it is at t = {rows[0][0]:g}")
    return tuple(rows), raw


def check_lambda_list(r, value, key: str, n_phi: int) -> list:
    """``lambda_d`` as a list in the order of phi: its items."""
    items = r.sequence(value, key)
    if len(items) != n_phi:
        r.fail(key, f"{len(items)} forces for {n_phi} surface equations: give one per phi, in its order")
    return items


__all__ = ["Task", "read_task", "check_lambda_list", "EXPRESSIONS", "WAYPOINTS", "FILE"]
