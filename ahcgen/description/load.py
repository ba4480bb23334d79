"""robot.yaml -> RobotSpec: the only reader of robot.yaml, and the place it is validated.

Every problem is an :class:`ahcgen.errors.InputError` ``(file, key, problem)`` with ``key``
a dotted path into the document (``kinematics.dh.joints[2].type``, ``gains.Kv``), so the
CLI can print one line and exit 2.  Unknown keys are errors everywhere (typos would
otherwise silently fall back to defaults).

Numbers may be written as YAML numbers or as constant expressions (``alpha: pi/2``,
``dt: 1e-3`` which YAML 1.1 reads as a string); they go through the same whitelist
parser as Omega and the trajectories, never through eval.
"""
from __future__ import annotations

import dataclasses
import hashlib
import keyword
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import sympy
import yaml

from ahcgen.description import dh as dh_module
from ahcgen.description import limits as limits_module
from ahcgen.description import locking
from ahcgen.description.limits import LIMIT_KEYS
from ahcgen.description.task import check_lambda_list, read_task
from ahcgen.description.expressions import (MAX_MAGNITUDE, RESERVED_NAMES, evaluate_constant,
                                            parse_expression)
from ahcgen.description.schema import (FRICTION_KINDS, FORCE_LAWS, JOINT_KINDS, PAPER, PRISMATIC, REVOLUTE, SURFACE, T,
                                       X, Y, Z, Constraint, Contact, ForceLaw, Friction, Gains, AutoGains,
                                       Inertia, Joint,
                                       RobotSpec, Surface, Trajectory, freeze_mat)
from ahcgen.errors import ExpressionError, InputError
from ahcgen.fixed_order import matmul as mm

ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*\Z")
JOINT_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
#: input limits (README, "Input limits"); every message that enforces one names it
MAX_YAML_BYTES = 100_000
#: characters of robot.yaml's name (the output folder, the generated C prefix)
MAX_NAME_LENGTH = 64
#: nesting depth of YAML collections (a robot.yaml needs about 6)
MAX_YAML_DEPTH = 20
#: table rows (duration/dt + 1); a tick of ur6 is about 1.7 kB of table
MAX_TICKS = 500_000
#: joints of the chain (DH rows; a URDF's moving joints between root and tip): the
#: symbolic derivation's time and memory grow steeply with n (12 joints: ~20 s, 150 MB)
MAX_JOINTS = 12
MAX_DURATION = 1e5  # s
MAX_MASS = 1e5  # kg, per link
MIN_MASS = 1e-9  # kg (a DH link must have mass)
MAX_LENGTH = 1e3  # m: DH a, d, prismatic offsets, centres of mass
MAX_ANGLE = 1e3  # rad: DH alpha, revolute offsets
MAX_INERTIA = 1e6  # kg m^2, every entry of an inertia matrix
MAX_GRAVITY = 1e3  # m/s^2, every component
MAX_GAIN = 1e9  # every gain entry (kr, Kv, Kp, Kf, Gamma, sigma, rho)
#: smallest positive gain entry: the generated code divides by Gamma (its inverse stays finite)
MIN_GAIN = 1e-9
GAIN_NAMES = ("kr", "Kv", "Kp", "Kf", "Gamma", "sigma", "rho")
MAX_BANDWIDTH = 1e6  # rad/s, gains.auto.bandwidth
MIN_BANDWIDTH = 1e-3  # rad/s: the gains scale with its square
#: samples of the trajectory checked at load time (the build checks every tick)
TRAJECTORY_SAMPLES = 101
#: of those, where Omega must be defined (the build needs states to sample)
MIN_VALID_SAMPLES = 10
#: |contact point| in its frame, metres (a point on a robot, not a typo of millimetres)
MAX_SURFACE_POINT = 100.0
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
#: relative tolerance of the symmetry and triangle-inequality checks
TOLERANCE = 1e-9

TOP_KEYS = ("name", "gravity", "kinematics", "links", "constraint", "trajectory", "gains", "contact",
            "joints", "lock", "force_law", "friction")
#: robot.yaml ``joints.<NAME>`` keys, each optional (docs/limits.md); other per-joint keys
#: (friction, ...) join this tuple
JOINT_KEYS = LIMIT_KEYS + FRICTION_KINDS
#: |velocity| and |effort| limits accepted from robot.yaml (rad/s or m/s; N m or N)
MAX_RATE_LIMIT = 1e6
#: joints.<name>.<kind>: largest viscous (N m s/rad), Coulomb (N m) and armature (kg m^2)
MAX_FRICTION = {"viscous": 1e6, "coulomb": 1e6, "armature": MAX_INERTIA}
#: friction.coulomb_smoothing eps of tanh(dq / eps), rad/s (or m/s)
SMOOTHING_BOUNDS = (1e-9, 1e3)
FRICTION_COLUMNS = ("nonzero", "all")
#: contact.<key>: (smallest, largest) accepted value; friction 0 = frictionless
FORCE_LAW_KEYS = ("law", "Kf", "Ki", "f_max", "lift_off")
CONTACT_BOUNDS = {"stiffness": (1.0, 1e9), "damping_ratio": (1e-3, 100.0), "friction": (0.0, 10.0)}


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys (the last would silently win)."""


def _construct_unique_mapping(loader, node, deep=False):
    if not isinstance(node, yaml.MappingNode):  # ``!!map [1]``, ``!!map foo``
        raise yaml.constructor.ConstructorError(
            None, None, f"a {node.id} tagged !!map is not a mapping", node.start_mark)
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if not isinstance(key, (str, int, float, bool)):
            continue  # unhashable or odd keys are refused later by the validator
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return loader.construct_mapping(node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG,
                                 _construct_unique_mapping)


class _TooDeep(Exception):
    def __init__(self, line: int):
        self.line = line


def _compose_bounded(self, parent, index):
    """Composer.compose_node with a depth bound (900 nested lists would otherwise end in
    a RecursionError deep inside PyYAML)."""
    self._ahcgen_depth = getattr(self, "_ahcgen_depth", 0) + 1
    try:
        if self._ahcgen_depth > MAX_YAML_DEPTH:
            raise _TooDeep(self.peek_event().start_mark.line + 1)
        return yaml.composer.Composer.compose_node(self, parent, index)
    finally:
        self._ahcgen_depth -= 1


_UniqueKeyLoader.compose_node = _compose_bounded


def default_lift_off(constraint: Constraint) -> float | None:
    """The integral force law's lift-off force when robot.yaml gives none: 0 N on a surface
    (a unilateral contact), none for an explicit Omega (bilateral; docs/theory.md 9.6)."""
    return 0.0 if constraint.kind == SURFACE else None


def with_force_law(spec: RobotSpec, law: str) -> RobotSpec:
    """``spec`` with the force law ``law`` (``ahcgen simulate --force-law``): robot.yaml's own
    force_law when it is that law, else that law with its defaults (docs/theory.md 9.4).  The
    input hash changes with the law, so a generated package is never reused for the other."""
    if law not in FORCE_LAWS:
        raise InputError(spec.source, "--force-law", f"must be one of {', '.join(FORCE_LAWS)}, got {law!r}")
    if spec.force_law.law == law:
        return spec
    lift_off = default_lift_off(spec.constraint)
    digest = hashlib.sha256(f"{spec.input_hash}\0force_law={law}".encode()).hexdigest()
    return dataclasses.replace(spec, force_law=ForceLaw(law=law, lift_off=lift_off), input_hash=digest)


#: exceptions of the libraries that read the input (numpy, sympy, casadi, Pinocchio) that
#: :func:`load_robot` reports as one line on the section being read: every input problem
#: should have its own message, so the line asks for a report; AHCGEN_DEBUG=1 re-raises
UNEXPECTED_IN_LOADING = (ArithmeticError, ValueError, TypeError, RuntimeError, LookupError, AttributeError,
                         RecursionError, MemoryError, np.linalg.LinAlgError)


def load_robot(path) -> RobotSpec:
    """Read, validate and freeze one robot.yaml.  A task trajectory is solved here, once
    (ahcgen/motion/resolve.py: the joints' path, the choice of ``dependent: auto``)."""
    loader = _Loader(path)
    try:
        # every value is checked explicitly (finite, bounded): numpy's overflow and invalid
        # warnings would only add lines to the one-line refusal
        with np.errstate(all="ignore"):
            spec = loader.load()
            if spec.trajectory.task is not None:
                from ahcgen.motion.resolve import resolve_task  # the solver sits above description/

                loader.section = "trajectory.task"
                spec = resolve_task(spec)
    except UNEXPECTED_IN_LOADING as exc:
        import os

        if os.environ.get("AHCGEN_DEBUG"):
            raise
        detail = " ".join(str(exc).split())[:160]
        raise InputError(loader.file, loader.section, f"cannot be read ({type(exc).__name__}: {detail}); "
                                                      "an input case without its own message: please report it"
                         ) from None
    return spec


def _join(key: str, sub: str | int) -> str:
    """Dotted key paths: ``a`` + ``b`` -> ``a.b``, ``a`` + 2 -> ``a[2]``."""
    if isinstance(sub, int):
        return f"{key}[{sub}]"
    return f"{key}.{sub}" if key else sub


class _Loader:
    """One load: holds the file name for the messages and the document's parts."""

    def __init__(self, path):
        self.path = Path(path)
        self.file = str(path)
        #: the top-level key being read (named by load_robot's last-resort message)
        self.section = "<file>"

    # ---- errors and primitive readers -------------------------------------------------
    def fail(self, key: str, problem: str):
        raise InputError(self.file, key, problem)

    def mapping(self, value, key: str, required: Sequence[str] = (),
                optional: Sequence[str] = ()) -> dict:
        """A mapping with string keys, exactly the allowed ones."""
        if not isinstance(value, dict):
            self.fail(key or "<document>", f"expected a mapping, got {_kind(value)}")
        allowed = tuple(dict.fromkeys((*required, *optional)))
        for k in value:
            if not isinstance(k, str):
                self.fail(key or "<document>", f"keys must be strings, got {k!r}")
            if k not in allowed:
                self.fail(_join(key, k), f"unknown key (allowed: {', '.join(allowed)})")
        for k in required:
            if k not in value:
                self.fail(_join(key, k), "missing required key")
        return value

    def sequence(self, value, key: str, nonempty: bool = True) -> list:
        if not isinstance(value, list):
            self.fail(key, f"expected a list, got {_kind(value)}")
        if nonempty and not value:
            self.fail(key, "must not be empty")
        return value

    def string(self, value, key: str) -> str:
        if not isinstance(value, str):
            self.fail(key, f"expected a string, got {_kind(value)}")
        return value

    def number(self, value, key: str, positive: bool = False, limit: float | None = None,
               minimum: float | None = None, unit: str = "") -> float:
        """A finite real number: a YAML number or a constant expression ("pi/2"),
        evaluated in doubles (see :func:`evaluate_constant`); ``limit`` bounds |x|."""
        if isinstance(value, bool) or not isinstance(value, (int, float, str)):
            self.fail(key, f"expected a number, got {_kind(value)}")
        try:
            x = evaluate_constant(value)
        except ExpressionError as exc:
            self.fail(key, str(exc))
        if positive and not x > 0:
            self.fail(key, f"must be > 0, got {x:g}")
        if limit is not None and abs(x) > limit:
            self.fail(key, f"{x:g} is out of range (|x| <= {limit:g}{unit})")
        if minimum is not None and x < minimum:
            self.fail(key, f"{x:g} is below the minimum {minimum:g}{unit}")
        return x

    def vector(self, value, key: str, size: int, limit: float | None = None,
               unit: str = "") -> tuple[float, ...]:
        items = self.sequence(value, key)
        if len(items) != size:
            self.fail(key, f"expected {size} numbers, got {len(items)}")
        return tuple(self.number(x, _join(key, i), limit=limit, unit=unit)
                     for i, x in enumerate(items))

    def expression(self, value, key: str, symbols: Mapping[str, sympy.Symbol],
                   forbidden: Mapping[str, str] | None = None) -> sympy.Expr:
        try:
            return parse_expression(value, symbols, forbidden)
        except ExpressionError as exc:
            self.fail(key, str(exc))

    # ---- the document -------------------------------------------------------------------
    def load(self) -> RobotSpec:
        raw = self._read_bytes()
        self.section = "<yaml>"
        doc = self.mapping(self._parse_yaml(raw), "", required=("name", "kinematics",
                           "constraint", "trajectory"), optional=TOP_KEYS)
        self.section = "name"
        name = self.robot_name(doc["name"])
        self.section = "gravity"
        gravity = (self.vector(doc["gravity"], "gravity", 3, limit=MAX_GRAVITY, unit=" m/s^2")
                   if "gravity" in doc else DEFAULT_GRAVITY)
        self.section = "kinematics"
        joints, extra_bytes = self.kinematics(doc)
        self.section = "friction"
        friction = self.friction(doc["friction"]) if "friction" in doc else (Friction(), True)
        self.section = "joints"
        joints = self.joint_friction(doc.get("joints"), joints, from_urdf=friction[1])
        if "urdf" in doc["kinematics"]:  # DH links are checked one by one (positive masses, inertias)
            self.check_urdf_inertia(joints)
        names = tuple(j.name for j in joints)
        self.check_locked_not_dependent(doc.get("constraint"))
        joint_limits = self.joint_limits(doc.get("joints", {}), joints)
        symbols = tuple(sympy.Symbol(n, real=True) for n in names)
        self.joint_names = names
        self.section = "constraint"
        constraint = self.constraint(doc["constraint"], names, symbols)
        self.section = "trajectory"
        trajectory = self.trajectory(doc["trajectory"], names, constraint)
        n_dep = len(constraint.dependent)
        self.section = "gains"
        gains = self.gains(doc.get("gains", {}), len(names) - n_dep, n_dep)
        self.section = "contact"
        contact = self.contact(doc["contact"]) if "contact" in doc else Contact()
        self.section = "force_law"
        force_law = self.force_law(doc.get("force_law", PAPER), n_dep, constraint)
        digest = hashlib.sha256(raw)
        digest.update(extra_bytes)
        digest.update(getattr(self, "extra_bytes", b""))  # a task's CSV (description/task.py)
        return RobotSpec(name=name, source=self.file, input_hash=digest.hexdigest(),
                         gravity=gravity, joints=joints, constraint=constraint,
                         trajectory=trajectory, gains=gains, contact=contact, limits=joint_limits,
                         locked=tuple(self.locked.items()), force_law=force_law,
                         friction=friction[0])

    def _read_bytes(self) -> bytes:
        try:
            if not self.path.is_file():
                self.fail("<file>", "file not found" if not self.path.exists() else "not a regular file")
            size = self.path.stat().st_size
            if size > MAX_YAML_BYTES:
                self.fail("<file>", f"file of {size} bytes is larger than the limit of {MAX_YAML_BYTES} bytes")
            with self.path.open("rb") as f:
                raw = f.read(MAX_YAML_BYTES + 1)
        except OSError as exc:
            self.fail("<file>", f"cannot read: {exc.strerror or exc}")
        if len(raw) > MAX_YAML_BYTES:
            self.fail("<file>", f"file larger than the limit of {MAX_YAML_BYTES} bytes")
        return raw

    def _parse_yaml(self, raw: bytes):
        try:
            return yaml.load(raw.decode("utf-8"), Loader=_UniqueKeyLoader)
        except UnicodeDecodeError:
            self.fail("<yaml>", "not UTF-8 text")
        except _TooDeep as exc:
            self.fail(f"line {exc.line}", f"YAML nested more than {MAX_YAML_DEPTH} levels deep")
        except yaml.YAMLError as exc:
            mark = getattr(exc, "problem_mark", None)
            where = f"line {mark.line + 1}" if mark is not None else "<yaml>"
            problem = getattr(exc, "problem", None) or str(exc)
            self.fail(where, f"YAML syntax error: {' '.join(str(problem).split())}")
        except (ValueError, OverflowError, RecursionError, MemoryError) as exc:
            # e.g. an integer with more digits than Python converts
            self.fail("<yaml>", f"cannot read a value: {' '.join(str(exc).split())[:120]}")
        except (TypeError, AttributeError, KeyError, IndexError) as exc:
            # PyYAML's constructors on a tag applied to the wrong kind of node (!!omap 3,
            # !!set [1]): nothing but the document's text is involved here
            self.fail("<yaml>", f"cannot read a value: a YAML tag (!!...) that does not fit its value "
                                f"({type(exc).__name__}: {' '.join(str(exc).split())[:80]})")

    def robot_name(self, value) -> str:
        name = self.string(value, "name")
        if len(name) > MAX_NAME_LENGTH:  # a folder name and the C identifiers' prefix
            self.fail("name", f"{len(name)} characters exceed the limit of {MAX_NAME_LENGTH}")
        if not ROBOT_NAME.match(name) or keyword.iskeyword(name):
            self.fail("name", f"{name!r} must match [a-z][a-z0-9_]* and not be a Python keyword")
        return name

    # ---- kinematics and inertias ------------------------------------------------------
    def kinematics(self, doc: dict) -> tuple[tuple[Joint, ...], bytes]:
        """The joints and the bytes of any referenced file (for the input hash)."""
        kin = self.mapping(doc["kinematics"], "kinematics", optional=("dh", "urdf"))
        if len(kin) != 1:
            self.fail("kinematics", "give exactly one of dh / urdf")
        self.locked = self.lock_values(doc.get("lock", {}))
        self.urdf_limits: dict[str, dict[str, float]] = {}
        if "dh" in kin:
            joints = self.dh(kin["dh"], doc.get("links"), "links" in doc)
            return joints, b""
        if "links" in doc:
            self.fail("links", "not allowed with a URDF (the URDF carries the inertias)")
        return self.urdf(kin["urdf"])

    def dh(self, value, links, has_links: bool) -> tuple[Joint, ...]:
        key = "kinematics.dh"
        dh = self.mapping(value, key, required=("convention", "joints"))
        convention = self.string(dh["convention"], _join(key, "convention"))
        if convention not in dh_module.CONVENTIONS:
            self.fail(_join(key, "convention"),
                      f"must be one of {', '.join(dh_module.CONVENTIONS)}, got {convention!r}")
        rows_raw = self.sequence(dh["joints"], _join(key, "joints"))
        if len(rows_raw) > MAX_JOINTS:
            self.fail(_join(key, "joints"), f"{len(rows_raw)} joints exceed the limit of {MAX_JOINTS} joints")
        rows = [self.dh_row(r, _join(_join(key, "joints"), i)) for i, r in enumerate(rows_raw)]
        self.check_joint_names([r.name for r in rows],
                               [_join(_join(key, "joints"), i) + ".name" for i in range(len(rows))])
        if not has_links:
            self.fail("links", "missing required key (one entry per DH joint)")
        inertias = self.links(links, len(rows))
        # a DH robot's frames are its links' DH frames (where com and inertia are given):
        # the joint frame itself (modified), or the joint frame times TransX(a) RotX(alpha)
        # at the far end of the link (standard)
        self.frames = {r.name: (i, link[:3, :3], link[:3, 3]) for i, (r, (_, link)) in
                       enumerate(zip(rows, dh_module.dh_placements(convention, rows)))}
        joints = dh_module.dh_joints(convention, rows, inertias)
        return self.lock_dh(joints) if self.locked else joints

    # ---- locking (docs/limits.md) ---------------------------------------------------------
    def lock_values(self, value) -> dict[str, float]:
        """lock: {joint: value}: numbers, checked against the joints once they are known."""
        if not isinstance(value, dict):
            self.fail("lock", f"expected a mapping of joint name -> value (rad or m), got {_kind(value)}")
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                self.fail("lock", f"keys must be joint names, got {k!r}")
            out[k] = self.number(v, _join("lock", k), limit=MAX_ANGLE, unit=" rad or m")
        return out

    def lock_dh(self, joints: tuple[Joint, ...]) -> tuple[Joint, ...]:
        """Fold the locked DH joints into constants (locking.fold_locked); the frames riding
        on them move to the nearest moving joint before them (or are fixed, then dropped)."""
        names = [j.name for j in joints]
        for name, value in self.locked.items():
            if name not in names:
                self.fail(_join("lock", name), f"unknown joint {name!r} (joints: {', '.join(names)})")
            if joints[names.index(name)].kind == PRISMATIC and abs(value) > MAX_LENGTH:
                self.fail(_join("lock", name), f"{value:g} is out of range (|x| <= {MAX_LENGTH:g} m)")
        if len(self.locked) == len(joints):
            self.fail("lock", "every joint is locked; at least one must move")
        kept, carriers = locking.fold_locked(joints, {names.index(n): v for n, v in self.locked.items()})
        frames = {}
        for name, (i, rotation, translation) in self.frames.items():
            carrier, pose = carriers[i]
            if carrier < 0:
                continue  # rides on the base: fixed
            frame = np.eye(4)
            frame[:3, :3], frame[:3, 3] = rotation, translation
            h = mm(pose, frame)  # fixed order: printed constants
            frames[name] = (carrier, h[:3, :3], h[:3, 3])
        self.frames = frames
        return kept

    def check_locked_not_dependent(self, constraint) -> None:
        """A locked joint cannot be a dependent joint of the constraint (nor appear anywhere
        else: it is no longer a joint of the model)."""
        dependent = constraint.get("dependent") if isinstance(constraint, dict) else None
        for name in self.locked:
            if isinstance(dependent, list) and name in dependent:
                self.fail(_join("lock", name), f"{name} is a dependent joint (constraint.dependent); "
                                               "a locked joint is fixed and cannot satisfy the constraint")

    # ---- joints: per-joint options (limits here; docs/limits.md) --------------------------
    def joint_options(self, value, joints) -> dict[str, dict]:
        """joints: {NAME: {key: ...}}: NAME a joint of the model, keys from JOINT_KEYS, each
        optional."""
        names = [j.name for j in joints]
        if not isinstance(value, dict):
            self.fail("joints", f"expected a mapping of joint name -> options, got {_kind(value)}")
        out = {}
        for name, entry in value.items():
            key = _join("joints", str(name))
            if name in self.locked:
                self.fail(key, f"{name} is locked (lock.{name}); it is no longer a joint of the model")
            if name not in names:
                self.fail(key, f"unknown joint {name!r} (joints: {', '.join(names)})")
            out[name] = self.mapping(entry, key, optional=JOINT_KEYS)
        return out

    def joint_limits(self, value, joints) -> tuple:
        """Per joint (robot order): the URDF's limits overridden by robot.yaml's."""
        options = self.joint_options(value, joints)
        out = []
        for joint in joints:
            given = options.get(joint.name, {})
            key = _join("joints", joint.name)
            unit = limits_module.units(joint.kind)
            bound = MAX_LENGTH if joint.kind == PRISMATIC else MAX_ANGLE
            yaml_values = {}
            for k in LIMIT_KEYS:
                if k not in given:
                    continue
                if k in ("lower", "upper"):
                    yaml_values[k] = self.number(given[k], _join(key, k), limit=bound, unit=" " + unit["position"])
                else:
                    yaml_values[k] = self.number(given[k], _join(key, k), positive=True, limit=MAX_RATE_LIMIT,
                                                 unit=" " + unit[k])
            lim = limits_module.merge(self.urdf_limits.get(joint.name), yaml_values)
            if lim.lower is not None and lim.upper is not None and not lim.lower < lim.upper:
                where = "upper" if "upper" in yaml_values else "lower"
                self.fail(_join(key, where), f"lower limit {lim.lower:g} ({lim.source('lower')}) is not below "
                                             f"the upper limit {lim.upper:g} ({lim.source('upper')})")
            out.append(lim)
        return tuple(out) if any(lim.any() for lim in out) else ()  # (): none given

    def dh_row(self, value, key: str) -> dh_module.DHRow:
        row = self.mapping(value, key, required=("name", "type"),
                           optional=("a", "alpha", "d", "offset", "theta"))
        name = self.string(row["name"], _join(key, "name"))
        kind = self.string(row["type"], _join(key, "type"))
        if kind not in JOINT_KINDS:
            self.fail(_join(key, "type"), f"must be revolute or prismatic, got {kind!r}")
        if kind == REVOLUTE and "theta" in row:
            self.fail(_join(key, "theta"),
                      "theta is the joint variable of a revolute joint; give its constant part as offset")
        if kind == PRISMATIC and "d" in row:
            self.fail(_join(key, "d"),
                      "d is the joint variable of a prismatic joint; give its constant part as offset")
        lengths = {"a", "d"} | ({"offset"} if kind == PRISMATIC else set())
        params = {k: self.number(row[k], _join(key, k),
                                 limit=MAX_LENGTH if k in lengths else MAX_ANGLE,
                                 unit=" m" if k in lengths else " rad")
                  for k in ("a", "alpha", "d", "offset", "theta") if k in row}
        return dh_module.DHRow(name=name, kind=kind, **params)

    def check_joint_names(self, names: list[str], keys: list[str]) -> None:
        seen = set()
        for name, key in zip(names, keys):
            if not JOINT_NAME.match(name) or keyword.iskeyword(name):
                self.fail(key, f"joint name {name!r} is not a valid identifier")
            if name in RESERVED_NAMES:
                self.fail(key, f"joint name {name!r} is reserved (t, pi and function names)")
            if name in seen:
                self.fail(key, f"duplicate joint name {name!r}")
            seen.add(name)

    def links(self, value, n: int) -> list[Inertia]:
        items = self.sequence(value, "links")
        if len(items) != n:
            self.fail("links", f"expected {n} entries (one per joint), got {len(items)}")
        return [self.link(item, _join("links", i)) for i, item in enumerate(items)]

    def link(self, value, key: str) -> Inertia:
        link = self.mapping(value, key, required=("mass", "com", "inertia"))
        mass = self.number(link["mass"], _join(key, "mass"), positive=True, limit=MAX_MASS,
                           minimum=MIN_MASS, unit=" kg")
        com = self.vector(link["com"], _join(key, "com"), 3, limit=MAX_LENGTH, unit=" m")
        inertia = self.inertia_matrix(link["inertia"], _join(key, "inertia"))
        return Inertia(mass=mass, com=com, inertia_com=freeze_mat(inertia))

    def inertia_matrix(self, value, key: str) -> np.ndarray:
        """Inertia about the COM; xy, xz, yz are the matrix entries (URDF's ixy...).
        Must be physical: positive definite and the principal moments satisfy the
        triangle inequalities."""
        entries = self.mapping(value, key, required=("xx", "yy", "zz"),
                               optional=("xy", "xz", "yz"))
        e = {k: self.number(entries.get(k, 0.0), _join(key, k), limit=MAX_INERTIA, unit=" kg m^2")
             for k in ("xx", "yy", "zz", "xy", "xz", "yz")}
        inertia = np.array([[e["xx"], e["xy"], e["xz"]],
                            [e["xy"], e["yy"], e["yz"]],
                            [e["xz"], e["yz"], e["zz"]]])
        moments = np.linalg.eigvalsh(inertia)
        if moments[0] <= 0:
            self.fail(key, "not positive definite (principal moments "
                           f"{', '.join(f'{x:.6g}' for x in moments)})")
        a, b, c = moments
        if a + b < c * (1 - TOLERANCE):
            self.fail(key, f"not physical: principal moments {a:.6g} + {b:.6g} < {c:.6g} "
                           "(triangle inequality)")
        return inertia

    def urdf(self, value) -> tuple[tuple[Joint, ...], bytes]:
        key = "kinematics.urdf"
        spec = self.mapping(value, key, required=("file", "root", "tip"))
        file = self.string(spec["file"], _join(key, "file"))
        root = self.string(spec["root"], _join(key, "root"))
        tip = self.string(spec["tip"], _join(key, "tip"))
        # imported here: pinocchio is only needed for URDF robots (and a bad DH input
        # should fail fast)
        from ahcgen.description.urdf import (UrdfError, chain_frames, check_numbers, read_urdf_text,
                                             urdf_chain_from_text, urdf_joint_types)
        try:
            text = read_urdf_text(self.path.parent / file)
            check_numbers(text)
            self.urdf_limits = limits_module.urdf_limits(text)
            self.check_urdf_locks(urdf_joint_types(text))
            joints = urdf_chain_from_text(text, root, tip, self.locked)
            self.frames = chain_frames(text, root, tip, self.locked)
        except UrdfError as exc:
            self.fail("lock" if exc.field == "lock" else _join(key, exc.field), exc.problem)
        except limits_module.LimitSyntaxError as exc:
            self.fail(_join(key, "file"), str(exc))
        if len(joints) > MAX_JOINTS:
            self.fail(_join(key, "tip"), f"{len(joints)} moving joints between {root!r} and {tip!r} exceed the "
                                         f"limit of {MAX_JOINTS} joints (lock some: robot.yaml lock)")
        names = [j.name for j in joints]
        self.check_joint_names(names, [_join(key, "file")] * len(names))
        return joints, text.encode("utf-8")

    def check_urdf_inertia(self, joints: tuple[Joint, ...]) -> None:
        """The chain's mass matrix (with robot.yaml's rotor inertias) is positive definite."""
        from ahcgen.description.urdf import UrdfError, check_mass_matrix

        try:
            check_mass_matrix(joints)
        except UrdfError as exc:
            self.fail(_join("kinematics.urdf", exc.field), exc.problem)

    def check_urdf_locks(self, types: dict[str, str]) -> None:
        """Each lock names a moving joint of the URDF, at a value inside its URDF limits."""
        moving = [n for n, t in types.items() if t in ("revolute", "continuous", "prismatic")]
        for name, value in self.locked.items():
            key = _join("lock", name)
            if name not in moving:
                what = f"a {types[name]} joint" if name in types else "unknown joint"
                self.fail(key, f"{what} {name!r} (moving joints of the URDF: {', '.join(moving)})")
            lim = self.urdf_limits.get(name, {})
            unit = "m" if types[name] == "prismatic" else "rad"
            if types[name] == "prismatic" and abs(value) > MAX_LENGTH:
                self.fail(key, f"{value:g} is out of range (|x| <= {MAX_LENGTH:g} m)")
            if "lower" in lim and value < lim["lower"]:
                self.fail(key, f"{value:g} {unit} is below the joint's lower limit {lim['lower']:g} {unit} (URDF)")
            if "upper" in lim and value > lim["upper"]:
                self.fail(key, f"{value:g} {unit} is above the joint's upper limit {lim['upper']:g} {unit} (URDF)")

    # ---- friction and rotor inertia (docs/theory.md section 10) ----------
    def friction(self, value) -> tuple[Friction, bool]:
        """friction: {coulomb_smoothing: eps, columns: nonzero|all, from_urdf: true|false}."""
        f = self.mapping(value, "friction", optional=("coulomb_smoothing", "columns", "from_urdf"))
        out = {}
        if "coulomb_smoothing" in f:
            key = "friction.coulomb_smoothing"
            eps = self.number(f["coulomb_smoothing"], key, minimum=0.0)
            low, high = SMOOTHING_BOUNDS
            if eps != 0.0 and not low <= eps <= high:
                self.fail(key, f"must be 0 (exact sign) or in [{low:g}, {high:g}], got {eps:g}")
            out["coulomb_smoothing"] = eps
        if "columns" in f:
            if f["columns"] not in FRICTION_COLUMNS:
                self.fail("friction.columns", f"must be one of {', '.join(FRICTION_COLUMNS)}, got {f['columns']!r}")
            out["columns"] = f["columns"]
        from_urdf = f.get("from_urdf", True)
        if not isinstance(from_urdf, bool):
            self.fail("friction.from_urdf", f"expected true or false, got {_kind(from_urdf)}")
        return Friction(**out), from_urdf

    def joint_friction(self, value, joints: tuple[Joint, ...], from_urdf: bool) -> tuple[Joint, ...]:
        """joints: {NAME: {viscous, coulomb, armature}}: each >= 0, overriding the URDF's
        <dynamics damping friction> (which ``friction.from_urdf: false`` ignores)."""
        import dataclasses

        names = [j.name for j in joints]
        if not from_urdf:
            joints = tuple(dataclasses.replace(j, viscous=0.0, coulomb=0.0) for j in joints)
        if value is None:
            return joints
        out = list(joints)
        for name, e in self.joint_options(value, joints).items():  # the limit keys: joint_limits
            key = _join("joints", name)
            values = {kind: self.number(e[kind], _join(key, kind), minimum=0.0, limit=MAX_FRICTION[kind])
                      for kind in FRICTION_KINDS if kind in e}
            i = names.index(name)
            out[i] = dataclasses.replace(out[i], **values)
        return tuple(out)

    # ---- constraint and trajectory ----------------------------------------------------
    def constraint(self, value, names: tuple[str, ...], symbols) -> Constraint:
        key = "constraint"
        c = self.mapping(value, key, required=("dependent",), optional=("omega", "surface", "min_conditioning"))
        if ("omega" in c) == ("surface" in c):
            self.fail(key, "give exactly one of omega (q1 = Omega(q2)) / surface (phi(p(q)) = 0)")
        threshold = (self.number(c["min_conditioning"], _join(key, "min_conditioning"), minimum=0.0, limit=1.0)
                     if "min_conditioning" in c else Constraint.min_conditioning)
        auto = c["dependent"] == "auto"
        if auto:
            # provisional (the last joints); the build chooses them (ahcgen/motion/resolve.py)
            if "surface" not in c:
                self.fail(_join(key, "dependent"), "auto needs a surface constraint (constraint.surface) "
                                                   "and a task trajectory (trajectory.task)")
            phi = c["surface"].get("phi") if isinstance(c["surface"], dict) else None
            count = len(phi) if isinstance(phi, list) and phi else 1
            if count >= len(names):
                self.fail(_join(key, "surface.phi"), f"{count} surface equations for {len(names)} joints: "
                                                     "at least one joint must be independent")
            dependent = tuple(range(len(names) - count, len(names)))
        else:
            dependent = self.dependent_joints(c["dependent"], names)
        independent = tuple(i for i in range(len(names)) if i not in dependent)
        dep_names = [names[i] for i in dependent]
        ind_names = [names[i] for i in independent]
        if "surface" in c:
            if auto and c["surface"].get("guess"):
                self.fail(_join(key, "surface.guess"), "not with dependent: auto (the task's posture "
                                                       "seeds the solve)")
            return Constraint(dependent=dependent, independent=independent, omega=(),
                              joint_symbols=symbols,
                              surface=self.surface(c["surface"], _join(key, "surface"), dep_names),
                              auto_dependent=auto, min_conditioning=threshold)
        omega_raw = self.joint_mapping(c["omega"], _join(key, "omega"), dep_names, ind_names,
                                       "dependent", "omega gives only the dependent joints")
        ind_symbols = {names[i]: symbols[i] for i in independent}
        forbidden = {n: f"{n} is a dependent joint; omega may use only the independent joints "
                        f"({', '.join(ind_names)})" for n in dep_names}
        forbidden["t"] = "omega cannot depend on time t (the constraint is q1 = Omega(q2))"
        forbidden |= {n: f"{n} is locked (lock.{n}); it is no longer a joint of the model"
                      for n in getattr(self, "locked", {})}
        omega = tuple(self.expression(omega_raw[n], _join(_join(key, "omega"), n),
                                      ind_symbols, forbidden) for n in dep_names)
        return Constraint(dependent=dependent, independent=independent, omega=omega,
                          joint_symbols=symbols, min_conditioning=threshold)

    def surface(self, value, key: str, dep_names: list[str]) -> Surface:
        """constraint.surface: frame, point, phi (one per dependent joint, in x, y, z), guess."""
        s = self.mapping(value, key, required=("frame", "phi"), optional=("point", "guess"))
        frame = self.string(s["frame"], _join(key, "frame"))
        frames = getattr(self, "frames", {})
        if frame not in frames:
            shown = ", ".join(sorted(frames)[:12]) + (", ..." if len(frames) > 12 else "")
            self.fail(_join(key, "frame"), f"unknown frame {frame!r} (frames moving with the chain: {shown})")
        joint, rotation, translation = frames[frame]
        point = self.vector(s["point"], _join(key, "point"), 3) if "point" in s else (0.0, 0.0, 0.0)
        for i, x in enumerate(point):
            if abs(x) > MAX_SURFACE_POINT:
                self.fail(_join(_join(key, "point"), i), f"|{x:g}| m exceeds the limit of {MAX_SURFACE_POINT:g} m")
        items = self.sequence(s["phi"], _join(key, "phi"))
        if len(items) != len(dep_names):
            self.fail(_join(key, "phi"), f"{len(items)} surface equations for {len(dep_names)} dependent "
                                         f"joints ({', '.join(dep_names)}): give one phi per dependent joint")
        xyz = {"x": X, "y": Y, "z": Z}
        only = "phi may use only x, y, z (the contact point in base coordinates)"
        forbidden = {n: f"{only}, not the joint {n}" for n in self.joint_names if n not in xyz}
        forbidden["t"] = "phi cannot depend on time t (the surface is fixed in the base frame)"
        phi = []
        for i, item in enumerate(items):
            k = _join(_join(key, "phi"), i)
            expr = self.expression(self.string(item, k), k, xyz, forbidden)
            if not expr.free_symbols & {X, Y, Z}:
                self.fail(k, "phi does not depend on x, y or z")
            phi.append(expr)
        guess_raw = s.get("guess", {})
        if not isinstance(guess_raw, dict):
            self.fail(_join(key, "guess"), f"expected a mapping of dependent joint -> number, got {_kind(guess_raw)}")
        for k in guess_raw:
            if k not in dep_names:
                self.fail(_join(_join(key, "guess"), str(k)), f"not a dependent joint (dependent: {', '.join(dep_names)})")
        guess = tuple(self.number(guess_raw[n], _join(_join(key, "guess"), n)) if n in guess_raw else 0.0
                      for n in dep_names)
        return Surface(frame=frame, joint=int(joint), rotation=freeze_mat(rotation),
                       translation=tuple(float(x) for x in translation), point=point, phi=tuple(phi),
                       guess=guess)

    def dependent_joints(self, value, names: tuple[str, ...]) -> tuple[int, ...]:
        key = "constraint.dependent"
        items = self.sequence(value, key)
        seen: list[str] = []
        for i, item in enumerate(items):
            name = self.string(item, _join(key, i))
            if name not in names:
                self.fail(_join(key, i), f"unknown joint {name!r} (joints: {', '.join(names)})")
            if name in seen:
                self.fail(_join(key, i), f"joint {name!r} listed twice")
            seen.append(name)
        if len(seen) >= len(names):
            self.fail(key, f"{len(seen)} dependent joints but only {len(names)} joints; "
                           "at least one joint must be independent")
        return tuple(sorted(names.index(n) for n in seen))

    def joint_mapping(self, value, key: str, wanted: list[str], others: list[str],
                      wanted_kind: str, why: str) -> dict:
        """A mapping whose keys are exactly the ``wanted`` joints."""
        if not isinstance(value, dict):
            self.fail(key, f"expected a mapping of joint name -> expression, got {_kind(value)}")
        for k in value:
            sub = _join(key, str(k))
            if k in getattr(self, "locked", {}):
                self.fail(sub, f"{k} is locked (lock.{k}); it is no longer a joint of the model")
            if k in others:
                other_kind = "independent" if wanted_kind == "dependent" else "dependent"
                self.fail(sub, f"{k} is {other_kind}; {why}")
            if k not in wanted:
                self.fail(sub, f"unknown joint {k!r} (expected {', '.join(wanted)})")
        for k in wanted:
            if k not in value:
                self.fail(_join(key, k), f"missing: {why}")
        return value

    def trajectory(self, value, names: tuple[str, ...], constraint: Constraint) -> Trajectory:
        key = "trajectory"
        if isinstance(value, dict) and "task" in value:
            return self.task_trajectory(value, names, constraint)
        if constraint.auto_dependent:
            self.fail(_join(key, "task"), "missing: dependent: auto needs a task trajectory (trajectory.task)")
        tr = self.mapping(value, key, required=("q2d", "lambda_d", "duration", "dt"))
        dep = [names[i] for i in constraint.dependent]
        ind = [names[i] for i in constraint.independent]
        time_only = {n: f"{n}: trajectories are functions of t only" for n in names}
        if isinstance(tr["lambda_d"], list) and constraint.surface is not None:
            tr = dict(tr, lambda_d=dict(zip(dep, check_lambda_list(self, tr["lambda_d"], _join(key, "lambda_d"),
                                                                  len(dep)))))
        q2d_raw = self.joint_mapping(tr["q2d"], _join(key, "q2d"), ind, dep, "independent",
                                     "q2d gives the independent joints only (the dependent "
                                     "ones follow from the constraint)")
        lam_raw = self.joint_mapping(tr["lambda_d"], _join(key, "lambda_d"), dep, ind,
                                     "dependent", "lambda_d gives one force per dependent joint")
        q2d = tuple(self.expression(q2d_raw[n], _join(_join(key, "q2d"), n), {"t": T}, time_only)
                    for n in ind)
        lam = tuple(self.expression(lam_raw[n], _join(_join(key, "lambda_d"), n), {"t": T},
                                    time_only) for n in dep)
        duration = self.number(tr["duration"], _join(key, "duration"), positive=True,
                               limit=MAX_DURATION, unit=" s")
        dt = self.number(tr["dt"], _join(key, "dt"), positive=True)
        if dt > duration:
            self.fail(_join(key, "dt"), f"dt = {dt:g} is longer than duration = {duration:g}")
        ticks = duration / dt + 1  # both bounded above: finite
        if ticks > MAX_TICKS:
            self.fail(_join(key, "dt"), f"{ticks:.6g} ticks (duration/dt + 1) exceed the limit "
                                        f"of {MAX_TICKS} ticks")
        trajectory = Trajectory(q2d=q2d, lambda_d=lam, duration=duration, dt=dt)
        self.check_trajectory(trajectory, constraint, names)
        return trajectory

    def task_trajectory(self, value, names: tuple[str, ...], constraint: Constraint) -> Trajectory:
        """trajectory.task (description/task.py), lambda_d per surface equation, duration, dt."""
        key = "trajectory"
        if constraint.surface is None:
            self.fail(_join(key, "task"), "a task trajectory needs a surface constraint (constraint.surface); "
                                          "with constraint.omega give trajectory.q2d")
        tr = self.mapping(value, key, required=("task", "lambda_d", "dt"), optional=("duration",))
        task = read_task(self, tr["task"], _join(key, "task"), names)
        dep = [names[i] for i in constraint.dependent]
        time_only = {n: f"{n}: trajectories are functions of t only" for n in names}
        if isinstance(tr["lambda_d"], list):
            items = check_lambda_list(self, tr["lambda_d"], _join(key, "lambda_d"), len(dep))
            lam = tuple(self.expression(e, _join(_join(key, "lambda_d"), i), {"t": T}, time_only)
                        for i, e in enumerate(items))
        elif constraint.auto_dependent:
            self.fail(_join(key, "lambda_d"), "with dependent: auto give a list, one force per surface "
                                              "equation in the order of phi")
        else:
            raw = self.joint_mapping(tr["lambda_d"], _join(key, "lambda_d"), dep,
                                     [n for n in names if n not in dep], "dependent",
                                     "lambda_d gives one force per dependent joint")
            lam = tuple(self.expression(raw[n], _join(_join(key, "lambda_d"), n), {"t": T}, time_only)
                        for n in dep)
        dt = self.number(tr["dt"], _join(key, "dt"), positive=True)
        if "duration" in tr:
            duration = self.number(tr["duration"], _join(key, "duration"), positive=True,
                                   limit=MAX_DURATION, unit=" s")
        elif task.kind == "file":
            duration = task.samples[-1][0]
        elif task.kind == "waypoints":
            from ahcgen.motion.target import waypoint_duration

            duration = math.ceil(waypoint_duration(task) / dt - 1e-9) * dt
        else:
            self.fail(_join(key, "duration"), "missing required key (only waypoints and file give their own)")
        if dt > duration:
            self.fail(_join(key, "dt"), f"dt = {dt:g} is longer than duration = {duration:g}")
        ticks = duration / dt + 1
        if ticks > MAX_TICKS:
            self.fail(_join(key, "dt"), f"{ticks:.6g} ticks (duration/dt + 1) exceed the limit "
                                        f"of {MAX_TICKS} ticks")
        trajectory = Trajectory(q2d=(), lambda_d=lam, duration=duration, dt=dt, task=task)
        self.check_trajectory(trajectory, constraint, names)
        return trajectory

    def check_trajectory(self, trajectory: Trajectory, constraint: Constraint,
                         names: tuple[str, ...]) -> None:
        """Translate the trajectory, its two derivatives and Omega to casadi and evaluate
        them at TRAJECTORY_SAMPLES times: every value must be a finite real number (the
        build checks every tick again; this catches a trajectory wholly outside Omega's
        domain, complex values such as (-1)**t, and untranslatable functions, early)."""
        import casadi as ca

        from ahcgen.functions import TranslationError, to_casadi

        key = "trajectory"
        dep = [names[i] for i in constraint.dependent]
        ind = [names[i] for i in constraint.independent]
        t = ca.SX.sym("t")
        q2 = ca.SX.sym("q2", len(ind))
        parts: list[tuple[str, ca.SX]] = []
        for label, exprs, joints in (("q2d", trajectory.q2d, ind), ("lambda_d", trajectory.lambda_d, dep)):
            for name, e in zip(joints, exprs):
                sub = _join(_join(key, label), name)
                derivatives = [e]
                if label == "q2d":
                    d1 = sympy.diff(e, T)
                    derivatives += [d1, sympy.diff(d1, T)]
                for order, d in enumerate(derivatives):
                    try:
                        parts.append((sub if order == 0 else f"{sub} (derivative {order})",
                                      to_casadi(d, {T: t})))
                    except TranslationError as exc:
                        self.fail(sub, f"cannot be built{' (derivative %d)' % order if order else ''}: {exc}")
        symbols = {constraint.joint_symbols[j]: q2[k] for k, j in enumerate(constraint.independent)}
        omega = []
        for name, e in zip(dep, constraint.omega):
            try:
                omega.append(to_casadi(e, symbols))
            except TranslationError as exc:
                self.fail(_join("constraint.omega", name), f"cannot be built: {exc}")
        omega_sx = ca.vertcat(*omega)
        E = ca.jacobian(omega_sx, q2)
        times = np.linspace(0.0, trajectory.duration, TRAJECTORY_SAMPLES)
        values = ca.Function("traj", [t], [p for _, p in parts]).map(TRAJECTORY_SAMPLES)(times[None, :])
        values = values if isinstance(values, (list, tuple)) else [values]
        for (label, _), v in zip(parts, values):
            v = np.asarray(v.full()).ravel()
            if not np.isfinite(v).all():
                k = int(np.argmax(~np.isfinite(v)))
                self.fail(label.split(" (")[0], f"not a finite real number at t = {times[k]:.6g} s"
                                                + (" in its " + label.split(" (")[1].rstrip(")")
                                                   if " (" in label else ""))
            if np.abs(v).max(initial=0.0) > MAX_MAGNITUDE:
                k = int(np.argmax(np.abs(v) > MAX_MAGNITUDE))
                self.fail(label.split(" (")[0], f"{v[k]:.6g} at t = {times[k]:.6g} s is out of range "
                                                f"(|x| <= {MAX_MAGNITUDE:g})"
                                                + (" in its " + label.split(" (")[1].rstrip(")")
                                                   if " (" in label else ""))
        if constraint.surface is not None:
            return  # no Omega: the surface is checked along the trajectory by the build
        q2_samples = np.vstack([np.asarray(v.full()).ravel() for v in values[:3 * len(ind):3]]) \
            if ind else np.zeros((0, TRAJECTORY_SAMPLES))
        om, jac = ca.Function("omega", [q2], [omega_sx, ca.vec(E)]).map(TRAJECTORY_SAMPLES)(q2_samples)
        ok = np.isfinite(np.asarray(om.full())).all(axis=0) & np.isfinite(np.asarray(jac.full())).all(axis=0)
        # a trajectory mostly outside Omega's domain is refused here; one that leaves it
        # for a while is refused by the build, which names the first tick
        if ok.sum() < MIN_VALID_SAMPLES:
            where = "anywhere" if not ok.any() else f"at only {int(ok.sum())} of"
            self.fail(_join("constraint.omega", dep[0]),
                      f"not defined {where} along the desired trajectory (trajectory.q2d): Omega "
                      f"or its Jacobian is not finite at {'all ' if not ok.any() else ''}"
                      f"{TRAJECTORY_SAMPLES} sampled times, t = 0 .. {trajectory.duration:g} s")

    # ---- gains ----------------------------------------------------------------------------
    def gains(self, value, m: int, n_dep: int) -> Gains:
        """gains: the shared keys, ``auto`` (or the string ``auto``) and per-controller
        sections ``<controller>: {...}`` (docs/gains.md); controller names are checked
        against the registry by the build (ahcgen/gains/resolve.py)."""
        if value == "auto":
            return Gains(auto=AutoGains())
        if isinstance(value, dict):
            sections = {k: v for k, v in value.items() if isinstance(k, str) and k not in GAIN_NAMES
                        and k != "auto" and isinstance(v, dict)}
            shared = {k: v for k, v in value.items() if k not in sections}
        else:
            sections, shared = {}, value
        g = self.mapping(shared, "gains", optional=(*GAIN_NAMES, "auto", "structure"))
        out = self.gain_values(g, "gains", m, n_dep)
        auto = self.auto_gains(g["auto"]) if "auto" in g else None
        per = tuple((name, tuple(self.gain_values(self.mapping(sec, _join("gains", name), optional=GAIN_NAMES),
                                                  _join("gains", name), m, n_dep).items()))
                    for name, sec in sorted(sections.items()))
        structure = self.gain_structure(g, out)  # docs/performance.md, "Gain structure"
        return Gains(**out, given=tuple(k for k in GAIN_NAMES if k in out), auto=auto, per_controller=per,
                     structure=structure)

    def gain_values(self, g: dict, key: str, m: int, n_dep: int) -> dict:
        out = {}
        for k in ("kr", "sigma", "rho"):
            if k in g:
                out[k] = self.number(g[k], _join(key, k), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
        for k, size in (("Kv", m), ("Kp", m), ("Kf", n_dep)):
            if k in g:
                out[k] = self.gain_matrix(g[k], _join(key, k), size)
        if "Gamma" in g:
            out["Gamma"] = self.gamma(g["Gamma"], _join(key, "Gamma"))
        return out

    def auto_gains(self, value) -> AutoGains:
        """gains.auto: ``{bandwidth: rad/s}`` (or ``{}`` / ``true`` for the default)."""
        key = "gains.auto"
        if value is True:
            return AutoGains()
        a = self.mapping(value if value is not None else {}, key, optional=("bandwidth",))
        if "bandwidth" not in a:
            return AutoGains()
        return AutoGains(bandwidth=self.number(a["bandwidth"], _join(key, "bandwidth"), positive=True,
                                               limit=MAX_BANDWIDTH, minimum=MIN_BANDWIDTH, unit=" rad/s"))

    def gain_structure(self, g, out) -> str:
        """gains.structure: "diagonal" (Kv, Kp, Kf fixed diagonal at build time) or "full";
        when absent, "full" if robot.yaml writes one of them as a matrix (docs/performance.md)."""
        written_full = [k for k in ("Kv", "Kp", "Kf") if isinstance(out.get(k), tuple) and out[k]
                        and isinstance(out[k][0], tuple)]
        if "structure" not in g:
            return "full" if written_full else "diagonal"
        value = g["structure"]
        if value not in ("diagonal", "full"):
            self.fail("gains.structure", f"expected 'diagonal' or 'full', got {value!r}")
        if value == "diagonal" and written_full:
            self.fail("gains.structure", f"'diagonal', but gains.{written_full[0]} is a full matrix")
        return value

    def contact(self, value) -> Contact:
        """contact: {stiffness: N/m, damping_ratio, friction: mu}, each optional, bounded."""
        c = self.mapping(value, "contact", optional=tuple(CONTACT_BOUNDS))
        out = {}
        for k, (low, high) in CONTACT_BOUNDS.items():
            if k in c:
                x = self.number(c[k], _join("contact", k), positive=low > 0)
                if not low <= x <= high:
                    self.fail(_join("contact", k), f"must be in [{low:g}, {high:g}], got {x:g}")
                out[k] = x
        return Contact(**out)

    def force_law(self, value, n_dep: int, constraint: Constraint) -> ForceLaw:
        """force_law: paper | integral | {law, Kf, Ki, f_max, lift_off} (docs/theory.md
        section 9).  Ki and f_max: a positive scalar or one per dependent joint; lift_off: a
        force (null: a bilateral constraint, never frozen; default 0 on a surface)."""
        if isinstance(value, str):
            value = {"law": value}
        f = self.mapping(value, "force_law", required=("law",), optional=FORCE_LAW_KEYS)
        law = self.string(f["law"], "force_law.law")
        if law not in FORCE_LAWS:
            self.fail("force_law.law", f"must be one of {', '.join(FORCE_LAWS)}, got {law!r}")
        if law == PAPER and set(f) - {"law"}:
            extra = sorted(set(f) - {"law"})[0]
            self.fail(_join("force_law", extra), "only the integral law has gains (the paper law's Kf is gains.Kf)")
        out = {"law": law}
        if "Kf" in f:
            out["Kf"] = self.gain_matrix(f["Kf"], "force_law.Kf", n_dep)
        for k in ("Ki", "f_max"):
            if k in f and f[k] != "auto":
                out[k] = self.positive_diagonal(f[k], _join("force_law", k), n_dep)
        if "lift_off" in f:
            out["lift_off"] = (None if f["lift_off"] is None else
                               self.number(f["lift_off"], "force_law.lift_off", limit=MAX_GAIN))
        else:
            out["lift_off"] = default_lift_off(constraint)
        return ForceLaw(**out)

    def positive_diagonal(self, value, key: str, size: int) -> tuple[float, ...]:
        """A positive scalar (that for every entry) or a list of ``size`` positive numbers."""
        if not isinstance(value, list):
            return (self.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN),) * size
        items = self.sequence(value, key)
        if len(items) != size:
            self.fail(key, f"expected {size} entries (one per dependent joint), got {len(items)}")
        return tuple(self.number(x, _join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                     for i, x in enumerate(items))

    def gain_matrix(self, value, key: str, size: int):
        """Scalar > 0, a positive diagonal of length ``size``, or a symmetric positive
        definite size x size matrix; kept in the form written."""
        if not isinstance(value, list):
            return self.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
        if not value or not isinstance(value[0], list):
            items = self.sequence(value, key)
            if len(items) != size:
                self.fail(key, f"expected {size} diagonal entries, got {len(items)}")
            return tuple(self.number(x, _join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                         for i, x in enumerate(items))
        return self.spd_matrix(value, key, size)

    def spd_matrix(self, value: list, key: str, size: int) -> tuple[tuple[float, ...], ...]:
        if len(value) != size:
            self.fail(key, f"expected a {size}x{size} matrix, got {len(value)} rows")
        rows = []
        for i, row in enumerate(value):
            if not isinstance(row, list) or len(row) != size:
                self.fail(_join(key, i), f"expected a row of {size} numbers")
            rows.append([self.number(x, f"{_join(key, i)}[{j}]", limit=MAX_GAIN)
                         for j, x in enumerate(row)])
        a = np.array(rows)
        scale = max(1.0, float(np.abs(a).max()))
        if not np.allclose(a, a.T, rtol=0.0, atol=TOLERANCE * scale):
            self.fail(key, "matrix is not symmetric")
        if np.linalg.eigvalsh(0.5 * (a + a.T))[0] <= 0:
            self.fail(key, "matrix is not positive definite")
        return freeze_mat(a)

    def gamma(self, value, key: str):
        """Adaptation gain: scalar > 0 or a list of positives (its length depends on the
        parameter count, which is known only at build time)."""
        if not isinstance(value, list):
            return self.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
        items = self.sequence(value, key)
        return tuple(self.number(x, _join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                     for i, x in enumerate(items))


def _kind(value) -> str:
    """A user-facing name of a YAML value's type."""
    if value is None:
        return "nothing (null)"
    return {bool: "a boolean", int: "a number", float: "a number", str: "a string",
            list: "a list", dict: "a mapping"}.get(type(value), type(value).__name__)


__all__ = ["load_robot", "MAX_TICKS", "MAX_JOINTS", "MAX_DURATION", "DEFAULT_GRAVITY"]
