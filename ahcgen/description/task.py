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


def read_task(loader, value, key: str, names: tuple[str, ...]) -> Task:
    """``trajectory.task`` through the loader's primitive readers (``loader`` is the
    description.load._Loader of this robot.yaml)."""
    from ahcgen.description.schema import T

    task = loader.mapping(value, key, optional=TASK_KEYS)
    given = [k for k in (EXPRESSIONS, WAYPOINTS, FILE) if k in task]
    if len(given) != 1:
        loader.fail(key, "give exactly one of position (expressions in t), waypoints (with speed "
                         "and accel) or file (a CSV of t, x, y, z[, qx, qy, qz, qw])")
    kind = given[0]
    for k in ("speed", "accel"):
        if k in task and kind != WAYPOINTS:
            loader.fail(f"{key}.{k}", "only with waypoints")
    time_only = {n: f"{n}: the task is a function of t only" for n in names}
    fields: dict = {"kind": kind}
    if kind == EXPRESSIONS:
        pos = loader.mapping(task["position"], f"{key}.position", required=("x", "y", "z"))
        fields["position"] = tuple(loader.expression(pos[c], f"{key}.position.{c}", {"t": T}, time_only)
                                   for c in "xyz")
    elif kind == WAYPOINTS:
        items = loader.sequence(task["waypoints"], f"{key}.waypoints")
        if len(items) < 2:
            loader.fail(f"{key}.waypoints", "give at least two points")
        if len(items) > MAX_WAYPOINTS:
            loader.fail(f"{key}.waypoints", f"{len(items)} points exceed the limit of {MAX_WAYPOINTS}")
        pts = tuple(loader.vector(p, f"{key}.waypoints[{i}]", 3, limit=MAX_POSITION, unit=" m")
                    for i, p in enumerate(items))
        for i in range(1, len(pts)):
            if pts[i] == pts[i - 1]:
                loader.fail(f"{key}.waypoints[{i}]", "repeats the point before it")
        for k in ("speed", "accel"):
            if k not in task:
                loader.fail(f"{key}.{k}", "missing: waypoints need speed (m/s) and accel (m/s^2)")
        fields |= {"waypoints": pts,
                   "speed": loader.number(task["speed"], f"{key}.speed", positive=True, limit=MAX_SPEED, unit=" m/s"),
                   "accel": loader.number(task["accel"], f"{key}.accel", positive=True, limit=MAX_ACCEL,
                                          unit=" m/s^2")}
    else:
        name = loader.string(task["file"], f"{key}.file")
        fields |= {"file": name, "samples": _read_csv(loader, name, f"{key}.file")}
    orientation = task.get("orientation", "free")
    if orientation != "free":
        o = loader.mapping(orientation, f"{key}.orientation", required=("rpy",))
        items = loader.sequence(o["rpy"], f"{key}.orientation.rpy")
        if len(items) != 3:
            loader.fail(f"{key}.orientation.rpy", f"expected 3 entries (roll, pitch, yaw), got {len(items)}")
        if kind == FILE and len(fields["samples"][0]) == 8:
            loader.fail(f"{key}.orientation", "the file gives the orientation (its quaternion columns); "
                                              "leave orientation out")
        fields["rpy"] = tuple(loader.expression(e, f"{key}.orientation.rpy[{i}]", {"t": T}, time_only)
                              for i, e in enumerate(items))
    posture = task.get("posture", {})
    if not isinstance(posture, dict):
        loader.fail(f"{key}.posture", "expected a mapping of joint -> value (rad or m)")
    out = []
    for j, v in posture.items():
        if j not in names:
            loader.fail(f"{key}.posture.{j}", f"unknown joint (joints: {', '.join(names)})")
        out.append((names.index(j), loader.number(v, f"{key}.posture.{j}", limit=1e3)))
    fields["posture"] = tuple(sorted(out))
    return Task(**fields)


def _read_csv(loader, name: str, key: str) -> tuple[tuple[float, ...], ...]:
    """The rows of a CSV of sampled poses: a header line is allowed (non-numeric first
    row); 4 columns (t, x, y, z) or 8 (and qx, qy, qz, qw); t strictly increasing from 0."""
    path = loader.path.parent / name
    if not path.is_file():
        loader.fail(key, f"file not found: {name}")
    try:
        if path.stat().st_size > MAX_CSV_BYTES:
            loader.fail(key, f"{name} is larger than the limit of {MAX_CSV_BYTES} bytes")
        raw = path.read_bytes()
        text = raw.decode("utf-8")
    except OSError as exc:
        loader.fail(key, f"cannot read {name}: {exc.strerror}")
    except UnicodeDecodeError:
        loader.fail(key, f"{name} is not UTF-8 text")
    loader.extra_bytes = getattr(loader, "extra_bytes", b"") + raw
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
            loader.fail(key, f"{name} line {i + 1}: not a number in {','.join(row)[:80]!r}")
        if width is None:
            width = len(values)
            if width not in (4, 8):
                loader.fail(key, f"{name} line {i + 1}: {width} columns; expected t, x, y, z "
                                 "[, qx, qy, qz, qw] (4 or 8)")
        if len(values) != width:
            loader.fail(key, f"{name} line {i + 1}: {len(values)} columns, the first row has {width}")
        if not all(math.isfinite(v) and abs(v) <= 1e6 for v in values):
            loader.fail(key, f"{name} line {i + 1}: a value is not finite or out of range")
        if width == 8:
            norm = math.sqrt(sum(v * v for v in values[4:]))
            if abs(norm - 1.0) > 1e-3:
                loader.fail(key, f"{name} line {i + 1}: the quaternion has norm {norm:.6g}, not 1")
        if rows and not values[0] > rows[-1][0]:
            loader.fail(key, f"{name} line {i + 1}: t = {values[0]:g} does not increase")
        rows.append(values)
        if len(rows) > MAX_CSV_ROWS:
            loader.fail(key, f"{name} has more than {MAX_CSV_ROWS} rows")
    if len(rows) < 4:
        loader.fail(key, f"{name}: at least 4 sampled poses needed, got {len(rows)}")
    if rows[0][0] != 0.0:
        loader.fail(key, f"{name}: the first sample must be at t = 0, it is at t = {rows[0][0]:g}")
    return tuple(rows)


def check_lambda_list(loader, value, key: str, n_phi: int) -> list:
    """``lambda_d`` as a list in the order of phi: its items."""
    items = loader.sequence(value, key)
    if len(items) != n_phi:
        loader.fail(key, f"{len(items)} forces for {n_phi} surface equations: give one per phi, in its order")
    return items


__all__ = ["Task", "read_task", "check_lambda_list", "EXPRESSIONS", "WAYPOINTS", "FILE"]
