"""``derive(spec)``: everything ahcgen derives from one robot, once, for every consumer
(``ahcgen build`` renders it, ``ahcgen flops`` counts it, ``ahcgen simulate`` builds on it).

robot.yaml -> RobotSpec (description/) -> ConstrainedModel (symbolic/) -> base-parameter
regressors -> the model kernels and the controllers (controllers/), then one validation of
what only the derivation can tell (e.g. the length of a Gamma list) before any rendering."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


from .controllers import CONTROLLERS
from .controllers import force_law
from .controllers.base import Controller
from .controllers.force_law import ForceGains
from .controllers.model import Regressors, base_regressors, model_kernels
from .description.schema import PAPER, RobotSpec
from .gains.along import AlongTrajectory, DesiredPath, along_trajectory, desired_path
from .gains.resolve import check_sections, gamma_diagonal, resolve_gains
from .kernel import Kernel
from .symbolic.reduced import ConstrainedModel, derive as derive_model

Progress = Callable[[str], None]


def quiet(_: str) -> None:
    pass


@dataclass(frozen=True)
class Derivation:
    spec: RobotSpec
    model: ConstrainedModel
    regressors: Regressors
    #: the generated model module's functions, in their order
    model_kernels: tuple[Kernel, ...]
    #: every controller of the registry, by name
    controllers: dict[str, Controller]
    #: the force law's default gains (docs/theory.md section 9.4; empty for the paper law)
    force: ForceGains = ForceGains(PAPER)
    #: the desired configuration at every tick (the table's, the limit check's), computed once
    path: DesiredPath | None = None
    #: the model at sampled ticks of the desired trajectory (docs/gains.md), computed once for
    #: ``gains: auto`` and the sampled-loop check; W and W_std only under ``gains: auto``
    along: AlongTrajectory | None = None

    @property
    def kernels(self) -> dict[str, Kernel]:
        """Every kernel by name (model functions, and ``controller_<name>``)."""
        return ({k.name: k for k in self.model_kernels}
                | {f"controller_{c.name}": c.kernel for c in self.controllers.values()})


def derive(spec: RobotSpec, progress: Progress = quiet) -> Derivation:
    check_sections(spec)  # gains.<controller> names, before the long part
    progress(f"{spec.name}: deriving the constrained model (n={spec.n}, m={spec.m}, "
             f"{spec.constraint.kind} constraint)")
    model = derive_model(spec)
    progress(f"{spec.name}: reducing the regressors to base parameters")
    reg = base_regressors(model)
    progress(f"{spec.name}: generating kernels")
    kernels = tuple(model_kernels(model, reg))
    progress(f"{spec.name}: generating the controllers ({', '.join(c.cli_name for c in CONTROLLERS)})")
    controllers = {c.name: c.make(model, reg) for c in CONTROLLERS}
    # the desired configurations of every tick and the model at sampled ticks: once, for the
    # gains, their check, the force design and the table (docs/performance.md, "Build time")
    path = desired_path(model.ck)
    check_conditioning(spec, model.ck, path, progress)
    along = along_trajectory(spec, model, reg, regressors=spec.gains.auto is not None,
                             path=path, finite=False)
    # per-controller and automatic gains (docs/gains.md)
    spec = resolve_gains(spec, model, reg, progress, along=along)
    force = force_law.design(spec, model.ck, model.M, model.q, path=path)
    if force.design:
        progress(f"{spec.name}: {force.design}")
    d = Derivation(spec, model, reg, kernels, controllers, force, path, along)
    validate(d)
    return d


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


def validate(d: Derivation) -> None:
    """Input checks that need the derivation's sizes, before anything is rendered."""
    for c in d.controllers.values():
        gamma_diagonal(d.spec, c)  # the Gamma list's length against the controller's parameters
