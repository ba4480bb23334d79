"""``derive(spec)``: everything ahcgen derives from one robot, once, for every consumer
(``ahcgen build`` renders it, ``ahcgen flops`` counts it, ``ahcgen simulate`` builds on it).

robot.yaml -> RobotSpec (description/) -> ConstrainedModel (symbolic/) -> base-parameter
regressors -> the model kernels and the controllers (controllers/), then the checks that
only the derivation can make (ahcgen/model_checks.py) before any rendering."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .controllers import CONTROLLERS
from .controllers import force_law
from .controllers.base import Controller
from .controllers.force_law import ForceGains
from .controllers.model import Regressors, base_regressors, model_kernels
from .description.schema import PAPER, RobotSpec
from .gains.along import AlongTrajectory, DesiredPath, along_trajectory, desired_path
from .gains.resolve import check_sections, resolve_gains
from .kernel import Kernel
from .model_checks import check_conditioning, check_derivation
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


def friction_line(spec: RobotSpec) -> str | None:
    """What the build says about the joint friction in the model (None without any): the
    nonzero viscous and Coulomb coefficients per joint, which a URDF's <dynamics damping
    friction> gives unless friction.from_urdf is false (docs/theory.md section 10)."""
    f = spec.friction_nominal()
    joints = [f"{name} {fv:g}/{fc:g}" for name, (fv, fc, _) in zip(spec.joint_names, f) if fv or fc]
    if not joints:
        return None
    return ("joint friction in the model (viscous N m s/rad / Coulomb N m): " + ", ".join(joints)
            + " (a URDF's <dynamics damping friction> is read unless friction: {from_urdf: false}; "
              "robot.yaml's joints override it)")


def derive(spec: RobotSpec, progress: Progress = quiet) -> Derivation:
    check_sections(spec)  # gains.<controller> names, before the long part
    progress(f"{spec.name}: deriving the constrained model (n={spec.n}, m={spec.m}, "
             f"{spec.constraint.kind} constraint)")
    if (line := friction_line(spec)) is not None:
        progress(f"{spec.name}: {line}")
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
    check_derivation(d)  # ahcgen/model_checks.py
    return d
