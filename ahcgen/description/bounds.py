"""The input limits of robot.yaml (README, "Input limits"): every message that enforces
one names it.  The section readers (description/sections/) import them from here;
``ahcgen.description.load`` re-exports them."""
from __future__ import annotations

from ahcgen.description.limits import LIMIT_KEYS
from ahcgen.description.schema import FRICTION_KINDS, GAIN_NAMES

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
