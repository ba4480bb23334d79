"""Template contexts of the controllers, for the Python modules and the C sources.

Both are rendered from the same Controller (kernel + how its inputs split into gains and
signals + the block structure of Gamma), so the two backends cannot drift apart."""
from __future__ import annotations

import numpy as np

from ..controllers import BY_NAME
from ..controllers.base import Controller, ControllerDef
from ..controllers.force_law import ForceGains
from ..description.schema import RobotSpec, gain_matrix
from ..gains.resolve import gamma_diagonal
from ..tables import ROW_BLOCKS
from .printers import c_statements, literal, ops_comment
from .render import Artefact, produce
from .status import status_context
from .python import function_context, math_imports

GAIN_DOCS = {"kr": "k_r > 0 of (3.4)", "Kv": "Kv (m x m, SPD)", "Kp": "Kp (m x m, SPD)",
             "Kf": "Kf ((n-m) x (n-m), positive definite)", "sigma": "sigma > 0 of (3.12)",
             "rho": "rho > 0 of C2)",
             "Ki": "integral force gain Ki (n-m, diagonal, 1/s; docs/theory.md 9.4)",
             "f_max": "bound of |Ki z| per force (n-m; anti-windup, docs/theory.md 9.5)",
             "lift_off": "the integrator is frozen while the measured force is <= this (docs/theory.md 9.5)"}
#: every step argument's shape and meaning (with its unit), for both backends' docs: the
#: Python docstring prints "name (n,): doc", the C header "/* (n) doc */"
SIGNAL_DOCS = {
    "q": ("(n,)", "measured joint positions, JOINT_NAMES order (rad, or m for prismatic joints)"),
    "dq": ("(n,)", "measured joint rates (rad/s, m/s)"),
    "lam": ("(n-m,)", "measured contact multiplier lambda, DEPENDENT order (N m or N, joint space)"),
    "q2d": ("(m,)", "desired independent positions q2d(t), INDEPENDENT order"),
    "dq2d": ("(m,)", "desired independent rates"),
    "ddq2d": ("(m,)", "desired independent accelerations"),
    "lam_d": ("(n-m,)", "desired lambda_d(t), DEPENDENT order"),
    "theta": ("(p1+p2,)", "parameter estimate theta_hat = [theta1; theta2] (model.theta_from_pi)"),
    "m_hat": ("(n, 10)", "per-link parameter estimate, Pinocchio order [m, mc, I] per row"),
    "z": ("(n-m,)", "integral force state z, DEPENDENT order (lambda's unit times s; start at 0, "
                    "z <- z + h dz each tick: docs/theory.md section 9.3)"),
}
#: m_hat of a robot with joint friction (docs/theory.md section 10)
FRICTION_SIGNAL_DOCS = {
    "m_hat": ("(n, 13)", "per-link parameter estimate, Pinocchio order [m, mc, I] per row, then the "
                         "joint's [viscous, coulomb, armature]"),
}
SURFACE_SIGNAL_DOCS = {
    "lam": ("(n-m,)", "measured contact force f in newtons (one per surface equation; > 0 pushing)"),
    "lam_d": ("(n-m,)", "desired contact force f_d in newtons"),
}


def signal_docs(spec: RobotSpec) -> dict[str, tuple[str, str]]:
    """SIGNAL_DOCS for this robot: the contact force in newtons on a surface, m_hat's 13
    columns with joint friction.  The one source of both backends' argument docs."""
    docs = SIGNAL_DOCS | (SURFACE_SIGNAL_DOCS if spec.constraint.kind == "surface" else {})
    return docs | (FRICTION_SIGNAL_DOCS if spec.friction_columns() else {})


def _c_doc(docs: dict[str, tuple[str, str]], name: str) -> str:
    shape, doc = docs[name]
    return f"{shape.replace(',)', ')')} {doc}"


#: the kernels' batched sines and cosines: a static function of the static header
#: c/ahc_sincos.h (internal linkage: no symbol of its own, so no robot prefix)
SINCOS = "ahc_sincos"

SCALAR_GAINS = ("kr", "sigma", "rho", "lift_off")
VECTOR_GAINS = ("Ki", "f_max")  # one entry per dependent joint (diagonal)
UNCHECKED_GAINS = ("lift_off",)  # any sign (a force threshold); the others must be > 0
# everything else is a matrix, even when 1 x 1


def default_gamma_inverse(spec: RobotSpec, c: Controller) -> tuple[list[float], int]:
    """Gamma^-1 of robot.yaml's Gamma in the controller's block layout, and whether it is
    diagonal (the layout rule: controllers.base.gamma_diagonal)."""
    diag = gamma_diagonal(spec, c)
    blocks = []
    for b, size in enumerate(c.gamma_blocks):
        blocks.append(np.diag(1.0 / diag[b * size:(b + 1) * size]).ravel())
    return [literal(x) for x in np.concatenate(blocks)], 1


def gain_default(spec: RobotSpec, force: ForceGains, controller: str, g: str):
    """robot.yaml's value of gain g, or the force law's (which owns Kf under the integral
    law, and Ki, f_max, lift_off)."""
    owned = force.owned()
    return owned[g] if g in owned else getattr(spec.gains.for_controller(controller), g)


def diagonal_gain(spec: RobotSpec, g: str) -> bool:
    """A matrix gain fixed diagonal at build time (robot.yaml gains.structure, docs/performance.md):
    the kernel, the C gains struct and the Python kernel call take its diagonal only.  (The
    force law's Ki and f_max are vectors whatever the structure.)"""
    return g not in SCALAR_GAINS and g not in VECTOR_GAINS and spec.gains.structure == "diagonal"


def _gain_entries(spec: RobotSpec, c: Controller, force: ForceGains) -> list[dict]:
    ports = {p.name: p for p in c.kernel.inputs}
    out = []
    for g in c.gains:
        rows = ports[g].shape[0]  # the diagonal of a diagonal gain is a (rows, 1) input
        value = gain_default(spec, force, c.name, g)
        diagonal = diagonal_gain(spec, g)
        if g in SCALAR_GAINS or g in VECTOR_GAINS:
            default = np.asarray(value, dtype=float).ravel()
        else:
            full = gain_matrix(value, rows)
            default = np.diag(full) if diagonal else full.ravel()
        out.append({"name": g, "size": ports[g].size, "dim": rows, "doc": GAIN_DOCS[g],
                    "array": g not in SCALAR_GAINS, "vector": g in VECTOR_GAINS, "diagonal": diagonal,
                    "checked": g not in UNCHECKED_GAINS,
                    "default": [literal(x) for x in np.asarray(default, dtype=float).ravel()]})
    return out


def definition(c: Controller) -> ControllerDef:
    return BY_NAME[c.name]


def c_prefix(spec: RobotSpec, c: Controller) -> str:
    """C symbol prefix "<robot>_<suffix>" (the table controller's keeps clear of the table
    loader's <name>_table)."""
    return f"{spec.name}_{definition(c).c_suffix}"


def _c_step_args(spec: RobotSpec, c: Controller, d: ControllerDef, docs: dict) -> list[dict]:
    """<prefix>_step's arguments after the gains: [table, k,] the signals not from the table."""
    args = []
    if d.uses_table:
        args = [{"name": "table", "ctype": f"{spec.name}_table *", "doc": "the loaded table", "pointer": True},
                {"name": "k", "ctype": "long ", "doc": "control tick, t = k dt", "pointer": False}]
    return args + [{"name": s, "ctype": "double *", "doc": _c_doc(docs, s), "pointer": True}
                   for s in c.signals if s not in d.table_inputs]


def _c_kernel_call(spec: RobotSpec, c: Controller, d: ControllerDef, kernel_args: list[str]) -> list[str]:
    """The step's arguments of <prefix>_kernel: the gains from the struct, the table's
    signals from its row, the others as passed."""
    call = []
    for a in kernel_args:
        if a in c.gains:
            call.append(f"&gains->{a}" if a in SCALAR_GAINS else f"gains->{a}")
        elif a in d.table_inputs:
            call.append(f"row + {spec.name.upper()}_TABLE_{a.upper()}")
        else:
            call.append(a)
    return call


def _c_ops_comment(c: Controller, kernel) -> str:
    """The operation count of a step with product blocks: the kernel's and the loops'."""
    loops = product_loop_counts(c.products)
    tot = {k: kernel.op_counts()[k] + loops[k] for k in ("add", "mul", "div", "fun")}
    return (f"operations per call: {tot['add']} add, {tot['mul']} mul, {tot['div']} div, {tot['fun']} fun "
            f"({sum(tot.values())} total: the kernel's {kernel.op_counts()['total']} and the regressor "
            f"product loops' {loops['total']}), before Gamma^-1 y")


def c_context(spec: RobotSpec, c: Controller, force: ForceGains) -> dict:
    name = spec.name
    prefix = c_prefix(spec, c)
    d = definition(c)
    estimate_name, estimate_doc = d.estimate_out, d.estimate_doc
    docs = signal_docs(spec)
    if spec.friction_columns() and d.estimate_is_matrix:  # docs/theory.md section 10
        estimate_doc = "m_hat (n x 13, one row per link: its 10 parameters, then the joint's viscous, coulomb, armature)"
    kernel_args = [p.name for p in c.kernel.inputs]
    step_args = _c_step_args(spec, c, d, docs)
    call = _c_kernel_call(spec, c, d, kernel_args)
    gamma_inv, diag = default_gamma_inverse(spec, c)
    # <prefix>_step_batch: one row of the packed input is the step's array signals in order,
    # one row of the packed output its outputs in order
    row_inputs, step_outputs = c_signals(c), c_outputs(spec, c)
    kernel = c.kernel if c.product_kernel is None else c.product_kernel
    force_outputs = [{"name": p.name, "size": p.size} for p in c.kernel.outputs[2:]]
    force_names = {o["name"] for o in force_outputs}
    if c.product_kernel is None:
        kernel_outputs, kernel_out_call, locals_ = ["tau", "y"], ["tau", "y"], []
    else:  # the product-free kernel into stack arrays, then the loops (docs/performance.md)
        kernel_outputs = [p.name for p in kernel.outputs if p.name not in force_names]
        kernel_out_call = [f"k_{o}" for o in kernel_outputs]
        locals_ = [{"name": f"k_{p.name}", "size": p.size} for p in kernel.outputs if p.name not in force_names]
    products = _product_context(spec, c, d)
    ops = _c_ops_comment(c, kernel) if products else ops_comment(kernel)
    kernel_lines = c_statements(kernel, kernel_args, [p.name for p in kernel.outputs],
                                muladd=f"{prefix.upper()}_MULADD", sincos=SINCOS)
    return {
        "name": name, "NAME": name.upper(), "ctrl": c.name, "prefix": prefix, "PREFIX": prefix.upper(),
        "title": d.title, "doc": c.kernel.doc, "uses_table": d.uses_table, "adaptive": d.adaptive, "ops": ops,
        "kernel_outputs": kernel_outputs, "kernel_out_call": kernel_out_call, "locals": locals_,
        "products": products, "estimate_in": d.estimate,
        "product_rows": max((pr["r"] for pr in products), default=0),
        "gains": _gain_entries(spec, c, force), "gamma_blocks": list(c.gamma_blocks),
        "gamma_storage": sum(b * b for b in c.gamma_blocks), "n_estimate": sum(c.gamma_blocks),
        "gamma_inv_default": gamma_inv, "gamma_diagonal_default": diag,
        # its diagonal, block by block: <prefix>_gains_default fills Gamma_inv with a loop
        # over this table (2500 single stores took gcc -O2 16 s for ur6; docs/testing.md)
        "gamma_inv_diagonal": [gamma_inv[b * size * size + r * size + r]
                               for size in c.gamma_blocks[:1] for b in range(len(c.gamma_blocks))
                               for r in range(size)],
        "estimate_name": estimate_name, "estimate_doc": estimate_doc,
        "step_args": step_args, "kernel_args": kernel_args, "kernel_call": call,
        "kernel_lines": kernel_lines,
        "trig": any(line.startswith(f"{SINCOS}(") for line in kernel_lines),  # a batch is called
        "force_outputs": force_outputs,
        "row_inputs": row_inputs, "row_size": row_inputs[-1]["stop"] if row_inputs else 0,
        "step_outputs": step_outputs, "out_size": step_outputs[-1]["stop"],
    }


def _product_context(spec: RobotSpec, c: Controller, d: ControllerDef) -> list[dict]:
    """The product blocks of the C step (docs/performance.md, "Regressor products with SIMD"):
    per block the matrix's address, its shape, the tau rows and their sign, the slices of the
    estimate and of y."""
    out = []
    for pr in c.products:
        r, p = pr.shape
        if r == 0 or p == 0:
            continue
        src = (f"row + {spec.name.upper()}_TABLE_{pr.matrix.upper()}" if pr.matrix in d.table_inputs
               else f"k_{pr.matrix}")
        out.append({"matrix": pr.matrix, "rows": list(pr.rows), "r": r, "p": p,
                    "src": src, "sign": "-" if pr.subtract else "+", "theta0": pr.theta[0],
                    "t": None if pr.t is None else f"k_{pr.t}", "y0": None if pr.y is None else pr.y[0],
                    "starts": list(pr.starts) if pr.starts is not None else None, "stored": pr.stored()})
    return out


def product_block_counts(r: int, p: int, adaptive: bool, starts: tuple[int, ...] | None = None) -> dict[str, int]:
    """Arithmetic of one product block W (r x p, row i stored from column ``starts[i]``, all
    of it if None) in the portable loops of ahc_products: tau = W theta -/+ tau_pre costs one
    mul per stored entry and as many adds (one less per row, the sums started at the first
    products, and 1 with tau_pre); y = W' t (if ``adaptive``) one mul per stored entry and one
    add less per column that any row stores.  Dense: r p mul and r p add, then r p mul and
    (r - 1) p add."""
    starts = (0,) * r if starts is None else tuple(starts)
    stored = sum(p - s for s in starts)
    mul, add = stored, sum(p - s - 1 for s in starts if s < p) + r
    if adaptive:
        mul += stored
        add += stored - sum(1 for j in range(p) if any(s <= j for s in starts))
    return {"add": add, "mul": mul, "div": 0, "fun": 0, "total": add + mul}


def product_loop_counts(products) -> dict[str, int]:
    """Arithmetic of all the product blocks of a step (:func:`product_block_counts`)."""
    out = {"add": 0, "mul": 0, "div": 0, "fun": 0, "total": 0}
    for pr in products:
        r, p = pr.shape
        if r == 0 or p == 0:
            continue
        for k, v in product_block_counts(r, p, pr.y is not None, pr.starts).items():
            out[k] += v
    return out


def constructor_arguments(c: Controller) -> list[str]:
    """The constructor's parameters in the order of README.md, "The generated package
    `generated/<name>/`": the gains with Gamma after the matrix gains, then sigma (table),
    then the table."""
    args = [g for g in c.gains if g != "sigma"] + (["Gamma"] if definition(c).adaptive else [])
    if "sigma" in c.gains:
        args += ["sigma"]
    if definition(c).uses_table:
        args += ["table"]
    return args


def _python_arg_docs(spec: RobotSpec, c: Controller, d: ControllerDef) -> list[str]:
    """One line per step argument: name, shape, meaning, unit; then what step returns."""
    docs = signal_docs(spec)
    args = (["k"] if d.uses_table else []) + [s for s in c.signals if s not in d.table_inputs]
    lines = []
    for a in args:
        shape, doc = ("int", "control tick, t = k DT (0 <= k < the table's n_ticks)") if a == "k" else docs[a]
        lines.append(f"{a} {shape}: {doc}")
    est = docs[d.estimate][0]
    if "z" in c.signals:
        lines.append(f"returns (tau (n,) joint torques/forces, d{d.estimate} {est} its time derivative "
                     f"Gamma^-1 y, dz (n-m,) the integral force state's rate; both for the caller "
                     f"to integrate)")
    else:
        lines.append(f"returns (tau (n,) joint torques/forces, d{d.estimate} {est} its time derivative "
                     f"Gamma^-1 y, for the caller to integrate)")
    return lines


#: what step() refuses, both backends alike (_runtime.py); the table's step checks its tick too
_REFUSES = ("Refuses (both backends alike, _runtime.py): arguments that are not real numbers",
            "(InputTypeError) or of the wrong shape (InputShapeError), NaN or infinite entries",
            "(NonFiniteInputError); DomainError when finite inputs give no finite result.")
_REFUSES_TICK = ("Refuses (both backends alike, _runtime.py): a tick that is not an integer",
                 "(InputTypeError) or outside the table (TickRangeError), arguments that are not real",
                 "numbers (InputTypeError) or of the wrong shape (InputShapeError), NaN or infinite",
                 "entries (NonFiniteInputError); DomainError when finite inputs give no finite result.")


def _python_step_doc(spec: RobotSpec, c: Controller, d: ControllerDef) -> list[str]:
    """The lines of step()'s docstring: what it computes, its arguments, what it refuses."""
    if d.uses_table:
        head = ["tau and d/dt theta_hat at control tick k (t = k dt) of the table; the desired",
                "trajectory and the regressor rows come from the table."]
    else:
        head = [f"tau and d/dt {d.estimate}."]
    return head + [""] + _python_arg_docs(spec, c, d) + list(_REFUSES_TICK if d.uses_table else _REFUSES)


def python_context(spec: RobotSpec, c: Controller) -> dict:
    d = definition(c)
    class_name, title = d.class_name, d.title
    ports = {p.name: p for p in c.kernel.inputs}
    return {
        "name": spec.name, "math_names": math_imports(), "ctrl": c.name, "cprefix": c_prefix(spec, c), "class_name": class_name, "title": title,
        "kernel": function_context(c.kernel, name="_kernel"),
        "signals": [{"name": s, "size": ports[s].size} for s in c.signals],
        "step_doc": _python_step_doc(spec, c, d),
        "table_row": ", ".join(ROW_BLOCKS),  # tablefile's row(k), in the format's order
        "gains": [{"name": g, "dim": ports[g].shape[0], "scalar": g in SCALAR_GAINS,
                   "vector": g in VECTOR_GAINS, "doc": GAIN_DOCS[g], "diagonal": diagonal_gain(spec, g)}
                  for g in c.gains],
        "force_outputs": [{"name": p.name, "size": p.size} for p in c.kernel.outputs[2:]],
        "gamma_blocks": list(c.gamma_blocks),
        "ctor_args": constructor_arguments(c),
        "estimate_name": d.estimate_out, "uses_table": d.uses_table,
        "estimate_is_matrix": d.estimate_is_matrix, "estimate_arg": d.estimate, "adaptive": d.adaptive,
        "status_messages": status_context()["status_messages"],
        "c_signals": c_signals(c),
        "c_outputs": c_outputs(spec, c),
        "c_row_size": sum(x["size"] for x in c_signals(c)),
        "c_out_size": c_outputs(spec, c)[-1]["stop"],
    }


def _estimate_shape(c: Controller, d: ControllerDef) -> list[int]:
    """The estimate's Python shape: (n, 10 or 13) for Newton-Euler's m_hat, else (p,)."""
    return [len(c.gamma_blocks), c.gamma_blocks[0]] if d.estimate_is_matrix else [sum(c.gamma_blocks)]


def c_signals(c: Controller) -> list[dict]:
    """The step's array inputs passed to C (the table's signals left out), in <prefix>_step's
    order, with their Python shapes and places [start, stop) in the packed input row of
    <prefix>_step_batch."""
    d = definition(c)
    ports = {p.name: p for p in c.kernel.inputs}
    out, start = [], 0
    for s in c.signals:
        if s in d.table_inputs:
            continue
        size = ports[s].size
        shape = _estimate_shape(c, d) if s == d.estimate else [size]
        out.append({"name": s, "size": size, "shape": shape, "start": start, "stop": start + size})
        start += size
    return out


def c_outputs(spec: RobotSpec, c: Controller) -> list[dict]:
    """The step's outputs in <prefix>_step's order (tau, d/dt estimate, the force law's dz:
    docs/theory.md section 9.6), with their Python shapes and places [start, stop) in the
    packed output row of <prefix>_step_batch."""
    d = definition(c)
    sizes = [("tau", spec.n, [spec.n]), (d.estimate_out, sum(c.gamma_blocks), _estimate_shape(c, d))]
    sizes += [(port.name, port.size, [port.size]) for port in c.kernel.outputs[2:]]
    out, start = [], 0
    for name, size, shape in sizes:
        out.append({"name": name, "start": start, "stop": start + size, "shape": shape})
        start += size
    return out


def common_context(spec: RobotSpec, reg: Regressors) -> dict:
    """c/<name>_common.h: the dimensions, the input's hash and the status codes."""
    name = spec.name
    return {"name": name, "NAME": name.upper(), "n": spec.n, "m": spec.m,
            "p1": len(reg.base1.columns), "p2": len(reg.base2.columns), "input_hash": spec.input_hash,
            **status_context()}


def python_controller_artefacts(spec: RobotSpec, controllers: dict[str, Controller]) -> list[Artefact]:
    """<controller>.py of every controller (the Python backend's manifest)."""
    return [Artefact(f"{c.name}.py", "controller.py.jinja", python_context(spec, c)) for c in controllers.values()]


def c_controller_artefacts(spec: RobotSpec, reg: Regressors, controllers: dict[str, Controller],
                           force: ForceGains) -> list[Artefact]:
    """c/<name>_common.h, then c/<prefix>.h and .c of every controller (the C backend's manifest)."""
    out = [Artefact(f"c/{spec.name}_common.h", "c/common.h.jinja", common_context(spec, reg))]
    for c in controllers.values():
        ctx, prefix = c_context(spec, c, force), c_prefix(spec, c)
        out += [Artefact(f"c/{prefix}.h", "c/controller.h.jinja", ctx), Artefact(f"c/{prefix}.c", "c/controller.c.jinja", ctx)]
    return out


def controller_files(spec: RobotSpec, reg: Regressors, controllers: dict[str, Controller],
                     force: ForceGains) -> dict[str, bytes]:
    """Python module and C header/source of every controller, and the shared C header."""
    return produce(python_controller_artefacts(spec, controllers)
                   + c_controller_artefacts(spec, reg, controllers, force))
