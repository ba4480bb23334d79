"""The validated, immutable robot description (RobotSpec) that everything downstream reads.

Produced once by :func:`ahcgen.description.load.load_robot`; nothing downstream re-reads
the YAML or the URDF.  Vectors and matrices are stored as tuples so the objects are
hashable and cannot be mutated; ``as_array`` helpers give numpy views.

Frames (Pinocchio's convention, used for DH and URDF alike): every joint i has a joint
frame; ``placement`` is the constant pose of joint frame i in the frame of joint i-1
(the base frame for the first joint), and the joint's motion (rotation about / translation
along ``axis``) acts after that placement:  ^{i-1}T_i(q_i) = placement_i * motion(q_i).
The inertia of the body moved by joint i is expressed in joint frame i.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy

from ahcgen.fixed_order import dot, matmul as mm  # printed constants: the same bits on every CPU

Vec3 = tuple[float, float, float]
Mat3 = tuple[Vec3, Vec3, Vec3]

REVOLUTE = "revolute"
PRISMATIC = "prismatic"
JOINT_KINDS = (REVOLUTE, PRISMATIC)

#: the time symbol of trajectory expressions
T = sympy.Symbol("t", real=True)


@dataclass(frozen=True)
class Inertia:
    """Rigid-body inertia: mass, centre of mass and rotational inertia about the COM,
    both in the body's joint frame."""

    mass: float
    com: Vec3
    inertia_com: Mat3  # symmetric, about the COM, joint-frame axes

    def parameters(self) -> np.ndarray:
        """The 10 standard inertial parameters in Pinocchio's order
        [m, mcx, mcy, mcz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz], inertia about the frame origin
        (parallel-axis theorem), as ``pinocchio.Inertia.toDynamicParameters()``."""
        m = self.mass
        c = np.asarray(self.com, dtype=float)
        i_o = np.asarray(self.inertia_com, dtype=float) + m * (dot(c, c) * np.eye(3) - np.outer(c, c))
        return np.array([m, m * c[0], m * c[1], m * c[2],
                         i_o[0, 0], i_o[0, 1], i_o[1, 1], i_o[0, 2], i_o[1, 2], i_o[2, 2]])


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str  # REVOLUTE or PRISMATIC (URDF continuous joints are revolute)
    axis: Vec3  # unit vector in the joint frame
    rotation: Mat3  # placement of this joint frame in the previous joint's frame
    translation: Vec3
    inertia: Inertia  # of the body this joint moves, in this joint frame
    # joint friction and rotor inertia (docs/theory.md section 10):
    # tau_f = armature ddq + viscous dq + coulomb sgn(dq); 0 = none
    viscous: float = 0.0  # N m s/rad (N s/m prismatic)
    coulomb: float = 0.0  # N m (N)
    armature: float = 0.0  # kg m^2 (kg)

    def friction(self) -> tuple[float, float, float]:
        """[viscous, coulomb, armature], the order of FRICTION_KINDS."""
        return (self.viscous, self.coulomb, self.armature)

    def placement(self) -> np.ndarray:
        """4x4 homogeneous placement of this joint frame in its parent's frame."""
        h = np.eye(4)
        h[:3, :3] = np.asarray(self.rotation, dtype=float)
        h[:3, 3] = np.asarray(self.translation, dtype=float)
        return h


#: the symbols of a surface equation phi(x, y, z): the contact point in base coordinates
X, Y, Z = (sympy.Symbol(c, real=True) for c in "xyz")
OMEGA = "omega"
SURFACE = "surface"


@dataclass(frozen=True)
class Surface:
    """phi(p(q)) = 0 (docs/theory.md, surfaces): the point ``point`` fixed in frame ``frame``
    (which rides on joint ``joint``'s frame with the constant pose rotation, translation),
    and one equation per dependent joint in the symbols X, Y, Z of its base coordinates."""

    frame: str
    joint: int  # robot-order index of the joint frame carrying the contact frame
    rotation: Mat3  # contact frame in that joint frame
    translation: Vec3
    point: Vec3  # the contact point in the contact frame, metres
    phi: tuple[sympy.Expr, ...]  # order of Constraint.dependent
    guess: tuple[float, ...]  # Newton seed of q1 at t = 0, order of Constraint.dependent

    def point_in_joint_frame(self) -> np.ndarray:
        return mm(self.rotation, self.point) + np.asarray(self.translation, dtype=float)


@dataclass(frozen=True)
class Constraint:
    """The constraint between q1 and q2: explicit, q1 = Omega(q2) (2.1), or a surface
    phi(p(q)) = 0 in the workspace.  ``dependent`` and ``independent`` are joint indices in
    the robot's joint order, each sorted ascending (the public order of q1 and q2)."""

    dependent: tuple[int, ...]
    independent: tuple[int, ...]
    #: explicit form: one sympy expression per dependent joint (same order as
    #: ``dependent``), in the symbols ``joint_symbols[j]`` of the independent joints only;
    #: empty for a surface
    omega: tuple[sympy.Expr, ...]
    #: sympy Symbol per joint (robot order); only the independent ones appear in omega
    joint_symbols: tuple[sympy.Symbol, ...]
    surface: Surface | None = None
    #: ``dependent: auto``: the build chose ``dependent`` (ahcgen/motion/resolve.py)
    auto_dependent: bool = False
    #: the build refuses a choice of dependent joints whose relative conditioning
    #: sigma_min(J1) / sigma_max(J) falls below this along the trajectory (robot.yaml
    #: ``constraint.min_conditioning``; 0 turns the check off); docs/surfaces.md
    min_conditioning: float = 0.05

    @property
    def kind(self) -> str:
        return OMEGA if self.surface is None else SURFACE


@dataclass(frozen=True)
class Trajectory:
    """Desired independent motion q2d(t) and contact force lambda_d(t), expressions in T."""

    q2d: tuple[sympy.Expr, ...]  # order of Constraint.independent
    lambda_d: tuple[sympy.Expr, ...]  # order of Constraint.dependent
    duration: float
    dt: float
    #: robot.yaml ``trajectory.task`` (description/task.py Task): the contact point's path,
    #: solved for q off line (ahcgen/motion); q2d is then empty
    task: object = None

    @property
    def n_ticks(self) -> int:
        """Ticks k = 0..N-1 at t_k = k dt covering [0, duration]."""
        return int(round(self.duration / self.dt)) + 1


#: a gain as written: a scalar (times identity), a diagonal, or a full matrix
GainValue = float | tuple[float, ...] | tuple[tuple[float, ...], ...]


@dataclass(frozen=True)
class Gains:
    """Default gains from robot.yaml (controllers take them at run time too).
    Matrix gains keep the form they were written in; :func:`gain_matrix` expands them."""

    kr: float = 5.0
    Kv: GainValue = 20.0
    Kp: GainValue = 100.0
    Kf: GainValue = 1.0
    Gamma: GainValue = 10.0
    sigma: float = 1.0
    rho: float = 5.0
    #: the keys written at the top level of robot.yaml's gains (the others are defaults,
    #: or computed by ``auto``); docs/gains.md.  Bookkeeping: not compared (the same values
    #: are the same gains however they were written)
    given: tuple[str, ...] = field(default=(), compare=False)
    #: ``gains: auto`` / ``gains: {auto: {bandwidth: ..}}``: computed at build (ahcgen/gains)
    auto: "AutoGains | None" = None
    #: per-controller sections as written: ((controller name, ((gain, value), ...)), ...)
    per_controller: tuple[tuple[str, tuple[tuple[str, GainValue], ...]], ...] = ()
    #: "diagonal": Kv, Kp, Kf are diagonal, fixed at build time (the kernels take only the
    #: diagonals); "full": full matrices at run time (docs/performance.md, "Gain structure")
    structure: str = "diagonal"
    #: filled by the build (ahcgen/gains/resolve.py): every controller's own gains
    resolved: tuple[tuple[str, "Gains"], ...] = ()

    def for_controller(self, name: str) -> "Gains":
        """The gains the controller ``name`` is generated with (itself when nothing is
        per-controller or automatic)."""
        return dict(self.resolved).get(name, self)


#: the gains robot.yaml can give, in the order of :class:`Gains`' value fields (docs/gains.md):
#: the one list the loader, the resolver and the controllers' signatures read
GAIN_NAMES = ("kr", "Kv", "Kp", "Kf", "Gamma", "sigma", "rho")
#: the integral force law's gains (:class:`ForceLaw`), which ``simulate --gain`` and a sweep's
#: ``gain.<K>`` also take
FORCE_LAW_GAIN_NAMES = ("Ki", "f_max", "lift_off")


@dataclass(frozen=True)
class AutoGains:
    """robot.yaml ``gains.auto``: the closed-loop bandwidth in rad/s (None: the default of
    ahcgen/gains/auto.py); docs/gains.md."""

    bandwidth: float | None = None


def gain_matrix(value: GainValue, size: int) -> np.ndarray:
    """Expand a scalar / diagonal / full gain to a size x size matrix (no validation of
    definiteness here; the loader and the controllers validate)."""
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        return float(a) * np.eye(size)
    if a.ndim == 1:
        if a.shape != (size,):
            raise ValueError(f"expected {size} diagonal entries, got {a.shape[0]}")
        return np.diag(a)
    if a.shape != (size, size):
        raise ValueError(f"expected a {size}x{size} matrix, got {a.shape[0]}x{a.shape[1]}")
    return a


@dataclass(frozen=True)
class Contact:
    """robot.yaml ``contact``: the real contact's softness, read only by the MuJoCo plant
    (``ahcgen simulate --plant mujoco``); the controllers and the rigid plant ignore it.
    Defaults: a metal tool on a table, frictionless."""

    stiffness: float = 1.0e5  # N/m, along the surface normal
    damping_ratio: float = 1.0  # of the contact's normal mode (effective mass on the spring)
    friction: float = 0.0  # Coulomb coefficient mu; 0 = frictionless


PAPER, INTEGRAL = "paper", "integral"
FORCE_LAWS = (PAPER, INTEGRAL)


@dataclass(frozen=True)
class ForceLaw:
    """robot.yaml ``force_law``: the bracket of K = J1'[...] (docs/theory.md section 9).

    ``paper``: Kf (f - f_d) - f, the law of (3.5).  ``integral``: Kf (f - f_d) - f +
    sat(Ki z) with the integral state z' = f - f_d carried by the caller (section 9.3),
    frozen while saturated outward or at lift-off (f <= lift_off) (section 9.5).  None
    means "designed at build" (section 9.4): Kf = 1, Ki from the contact and the period,
    f_max from the desired force."""

    law: str = PAPER
    Kf: GainValue | None = None  # integral: replaces gains.Kf (default 1, section 9.4)
    Ki: tuple[float, ...] | None = None  # 1/s, one per dependent joint (diagonal)
    f_max: tuple[float, ...] | None = None  # bound of |Ki z| (units of lambda)
    #: freeze the integrator while f <= lift_off (a unilateral contact; the loader's
    #: default is 0 N on a surface); None: a bilateral constraint, never frozen
    lift_off: float | None = None

    @property
    def integral(self) -> bool:
        return self.law == INTEGRAL


#: the per-joint friction parameters, in the order of model.FRICTION_NOMINAL's columns
FRICTION_KINDS = ("viscous", "coulomb", "armature")


@dataclass(frozen=True)
class Friction:
    """robot.yaml ``friction``: how the per-joint friction and rotor inertia enter the model.
    ``coulomb_smoothing`` eps > 0 replaces sgn(dq) by tanh(dq / eps) (0: the exact sign);
    ``columns``: "nonzero" gives a regressor column to each nonzero nominal value only,
    "all" to every joint and kind (to adapt from a zero estimate)."""

    coulomb_smoothing: float = 0.0
    columns: str = "nonzero"


@dataclass(frozen=True)
class RobotSpec:
    name: str  # [a-z][a-z0-9_]*
    source: str  # path of the robot.yaml, for messages and the manifest
    input_hash: str  # sha256 over the yaml bytes and any file it references (URDF)
    gravity: Vec3  # base frame
    joints: tuple[Joint, ...]  # robot joint order, a serial chain from the base
    constraint: Constraint
    trajectory: Trajectory
    gains: Gains = field(default_factory=Gains)
    contact: Contact = field(default_factory=Contact)
    force_law: ForceLaw = field(default_factory=ForceLaw)
    #: per joint (robot order) its description.limits.JointLimits; () = none given
    limits: tuple = ()
    #: joints held fixed by robot.yaml ``lock`` (name, value), folded into the model
    locked: tuple[tuple[str, float], ...] = ()
    friction: Friction = field(default_factory=Friction)
    #: a task trajectory's off-line solution (motion/task_solve.py TaskSolution), solved once
    #: when the robot is loaded; the producer of the build's desired motion (gains/along.py)
    motion: object = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        return len(self.joints)

    @property
    def m(self) -> int:
        return len(self.constraint.independent)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    def pi_nominal(self) -> np.ndarray:
        """(10n,) standard inertial parameters, Pinocchio order, link by link."""
        return np.concatenate([j.inertia.parameters() for j in self.joints])

    def friction_nominal(self) -> np.ndarray:
        """(n, 3) per joint [viscous, coulomb, armature] (FRICTION_KINDS), robot order."""
        return np.array([j.friction() for j in self.joints], dtype=float).reshape(self.n, 3)

    def friction_columns(self) -> tuple[tuple[int, int], ...]:
        """(joint, kind) of every friction/armature parameter the model adapts, joint by
        joint in robot order, kinds in FRICTION_KINDS order; empty: the rigid model only."""
        every = self.friction.columns == "all"
        return tuple((j, k) for j, joint in enumerate(self.joints)
                     for k, x in enumerate(joint.friction()) if every or x != 0.0)


def freeze_vec(v) -> tuple[float, ...]:
    return tuple(float(x) for x in np.asarray(v, dtype=float).ravel())


def freeze_mat(a) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(a, dtype=float))


__all__ = ["GAIN_NAMES", "FORCE_LAW_GAIN_NAMES", "Inertia", "Joint", "Constraint", "Surface", "OMEGA", "SURFACE", "X", "Y", "Z", "Trajectory", "Gains", "AutoGains", "Contact", "ForceLaw", "FORCE_LAWS", "PAPER", "INTEGRAL", "Friction", "FRICTION_KINDS", "RobotSpec", "GainValue",
           "gain_matrix", "freeze_vec", "freeze_mat", "REVOLUTE", "PRISMATIC", "JOINT_KINDS", "T"]
