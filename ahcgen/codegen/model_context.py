"""The context of a package's ``model.py`` (templates/model.py.jinja): dimensions, base
parameters, gains, limits, friction and the constraint form's own part, as Python literals."""
from __future__ import annotations

import numpy as np

from ..controllers.force_law import ForceGains
from ..controllers.model import Regressors
from ..description.schema import RobotSpec
from ..gains.resolve import controller_defaults, shared_defaults
from ..kernel import Kernel
from ..symbolic.constraint import NEWTON_MAX_ITER, NEWTON_MAX_STEP, NEWTON_TOL
from .python import function_context, math_imports


def _pylist(a) -> str:
    return repr([float(x) for x in np.asarray(a, dtype=float).ravel()])


def model_context(spec: RobotSpec, reg: Regressors, kernels: list[Kernel], force: ForceGains) -> dict:
    c = spec.constraint
    g = spec.gains
    return {
        "name": spec.name,
        "math_names": math_imports(),
        "joint_names": repr(spec.joint_names),
        "dependent": repr(tuple(c.dependent)),
        "independent": repr(tuple(c.independent)),
        "n": spec.n,
        "m": spec.m,
        "gravity": _pylist(spec.gravity),
        "pi_nominal": _pylist(spec.pi_nominal()),
        "p1": len(reg.base1.columns),
        "p2": len(reg.base2.columns),
        "base_columns1": repr(reg.base1.columns),
        "base_columns2": repr(reg.base2.columns),
        "T1": _pylist(reg.base1.T),
        "T2": _pylist(reg.base2.T),
        **friction_context(spec),
        "gains": repr(with_force_law_gains(shared_defaults(g), force)),
        "controller_gains": repr({c: with_force_law_gains(v, force) for c, v in controller_defaults(g).items()}),
        "force_law": repr(spec.force_law.law),
        "dt": repr(float(spec.trajectory.dt)),
        "duration": repr(float(spec.trajectory.duration)),
        "functions": [function_context(k) for k in kernels],
        "constraint": c.kind,
        "task": spec.trajectory.task is not None,
        "n_ticks": spec.trajectory.n_ticks,
        "motion_sha256": "",
        **constraint_context(spec),
        **limits_context(spec),
    }


def with_force_law_gains(gains: dict, force: ForceGains) -> dict:
    """Default gains with the force law's: under the integral law its Kf replaces gains.Kf
    and Ki, f_max (and lift_off) join (docs/theory.md section 9.4)."""
    return dict(gains) | force.owned()


def limits_context(spec: RobotSpec) -> dict:
    """The joint limits and the locked joints for the model module (docs/limits.md)."""
    from ..description.limits import JointLimits

    def num(x):
        return None if x is None else float(x)

    lims = spec.limits or (JointLimits(),) * spec.n
    return {"position_limits": repr(tuple((num(lim.lower), num(lim.upper)) for lim in lims)),
            "velocity_limits": repr(tuple(num(lim.velocity) for lim in lims)),
            "effort_limits": repr(tuple(num(lim.effort) for lim in lims)),
            "locked": "{" + ", ".join(f"{name!r}: {float(v)!r}" for name, v in spec.locked) + "}"}


def friction_context(spec: RobotSpec) -> dict:
    """The friction/armature part of the model module (docs/theory.md section 10); n_friction 0: none."""
    return {"n_friction": len(spec.friction_columns()), "friction_nominal": _pylist(spec.friction_nominal()),
            "friction_columns": repr(spec.friction_columns()),
            "coulomb_smoothing": repr(float(spec.friction.coulomb_smoothing))}


def constraint_context(spec: RobotSpec) -> dict:
    """The constraint form's own part of the model module (none for an explicit Omega)."""
    s = spec.constraint.surface
    if s is None:
        return {"constraint_template": None}
    return {"constraint_template": "_surface.py.jinja", "newton_tol": repr(NEWTON_TOL),
            "newton_max_iter": NEWTON_MAX_ITER, "newton_max_step": repr(NEWTON_MAX_STEP), "contact_frame": s.frame, "contact_point": _pylist(s.point), "guess": _pylist(s.guess)}
