"""The input checks that need the derived model, run by ``derive`` (ahcgen/derivation.py)
once the model exists and before anything is rendered (docs/architecture.md, "Where input
is checked").  Each refuses with an InputError naming the robot.yaml key at fault."""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable

import numpy as np

from .description.schema import RobotSpec
from .gains.along import DesiredPath
from .gains.resolve import gamma_diagonal

if TYPE_CHECKING:
    from .derivation import Derivation

Progress = Callable[[str], None]


def quiet(_: str) -> None:
    pass


def check_conditioning(spec: RobotSpec, form, path: DesiredPath, progress: Progress = quiet) -> None:
    """The dependent joints' hold on the constraint along the desired motion, for every form:
    InputError below constraint.min_conditioning (ahcgen/motion/conditioning.py)."""
    from .gains.along import sample_ticks
    from .motion import conditioning

    ticks = sample_ticks(len(path.config))
    J = conditioning.jacobians(form, np.asarray(path.config[ticks]))
    if not np.isfinite(J).all():
        return  # the trajectory leaves the constraint's domain: the table names the first tick
    cond = conditioning.along(J, spec.constraint.dependent, ticks * float(spec.trajectory.dt))
    names = ", ".join(spec.joint_names[j] for j in spec.constraint.dependent)
    progress(f"{spec.name}: conditioning of the dependent joints ({names}) along the trajectory: "
             f"sigma_min(J1)/sigma_max(J) >= {cond.relative:.3g} (at t = {cond.relative_t:.6g} s; "
             f"constraint.min_conditioning = {spec.constraint.min_conditioning:g})")
    conditioning.check(spec, cond, names)
    if spec.constraint.surface is not None and spec.trajectory.task is None:
        # phi > 0 is free space (a task trajectory is refused otherwise, motion/resolve.py)
        from .motion.resolve import free_side

        side = free_side(spec, None, np.asarray(path.config[0]))
        if side is not None:
            i, value = side
            progress(f"{spec.name}: warning: constraint.surface.phi[{i}]: the robot's side at t = 0 has phi = "
                     f"{value:.3g} < 0, but phi > 0 is free space (f > 0 pushes the tool into the surface); "
                     f"if the robot approaches from there, write it as -({spec.constraint.surface.phi[i]})")


def check_derivation(d: Derivation) -> None:
    """Input checks that need the derivation's sizes, before anything is rendered."""
    for c in d.controllers.values():
        gamma_diagonal(d.spec, c)  # the Gamma list's length against the controller's parameters


__all__ = ["check_conditioning", "check_derivation"]
