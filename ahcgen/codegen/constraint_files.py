"""C sources of the constraint's own functions: ``c/<name>_constraint.[ch]``.

Rendered from the same kernels as the Python model (the form's functions, E and F), so the
two cannot drift apart; a surface adds the Newton projection loop around ``newton_step``."""
from __future__ import annotations

from ..description.schema import RobotSpec
from ..kernel import Kernel
from ..symbolic.constraint import NEWTON_MAX_ITER, NEWTON_MAX_STEP, NEWTON_TOL, ConstraintForm
from .printers import c_statements, literal, ops_comment
from .render import Artefact, produce

SUMMARY = {"omega": "q1 = Omega(q2) (2.1) and its derivatives E, F (2.2), functions of q2.",
           "surface": "phi(p(q)) = 0 for a point on the robot; functions of the full q on the surface."}


def constraint_kernel_names(ck: ConstraintForm) -> list[str]:
    return [f.name for f in ck.functions] + ["E", "F"]


def _function(k: Kernel) -> dict:
    inputs = [p.name for p in k.inputs]
    outputs = [p.name for p in k.outputs]
    return {"name": k.name, "doc": k.doc, "ops": ops_comment(k),
            "inputs": [{"name": p.name, "size": p.size} for p in k.inputs],
            "outputs": [{"name": p.name, "size": p.size} for p in k.outputs],
            "lines": c_statements(k, inputs, outputs)}


def constraint_artefacts(spec: RobotSpec, ck: ConstraintForm, kernels: dict[str, Kernel]) -> list[Artefact]:
    """c/<name>_constraint.h and .c of the C backend's manifest."""
    name = spec.name
    ctx = {"name": name, "NAME": name.upper(), "constraint": ck.kind, "summary": SUMMARY[ck.kind],
           "functions": [_function(kernels[k]) for k in constraint_kernel_names(ck)],
           "project": "newton_step" in kernels and ck.kind == "surface",
           "dependent": list(spec.constraint.dependent),
           "newton_tol": literal(NEWTON_TOL), "newton_max_iter": NEWTON_MAX_ITER,
           "newton_max_step": literal(NEWTON_MAX_STEP)}
    return [Artefact(f"c/{name}_constraint.h", "c/constraint.h.jinja", ctx),
            Artefact(f"c/{name}_constraint.c", "c/constraint.c.jinja", ctx)]


def constraint_files(spec: RobotSpec, ck: ConstraintForm, kernels: dict[str, Kernel]) -> dict[str, bytes]:
    return produce(constraint_artefacts(spec, ck, kernels))
