"""Operation counts of one robot per control tick: the controller kernels (after casadi's
simplification and one CSE over all outputs), the Gamma^-1 y product, the table's loads,
and the stage split by cumulative prefixes (CSE makes costs non-additive otherwise)."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from .c_crosscheck import c_cross_check
from .opcounts import FORMULATIONS, gamma_counts, minus, plus, total, zero

from ..controllers import BY_NAME, CONTROLLERS

#: the table row's signals (every table-driven controller reads the same row)
TABLE_ROW = tuple(dict.fromkeys(s for c in CONTROLLERS for s in c.table_inputs))


def table_loads(kernel) -> int:
    """Distinct elements of the table row that the table kernel reads per tick."""
    row = {i for i, p in enumerate(kernel.inputs) if p.name in TABLE_ROW}
    return sum(1 for ins in kernel.body if ins.op == "input" and ins.input[0] in row)


def _packed_counts(inputs, exprs) -> dict[str, int]:
    """Cost of computing all of ``exprs`` together: one output, so one CSE over all."""
    import casadi as ca

    from ..kernel import make_kernel

    packed = ca.vertcat(*[ca.vec(ca.densify(e)) for e in exprs])
    # the controllers' own rewrites (make_kernel reassociate), so the stages sum to the kernel
    return total(make_kernel("prefix", "", inputs, [("o", packed)], reassociate=True).op_counts())


def stage_split(controller, kernel: dict[str, int]) -> tuple[dict[str, dict[str, int]], bool]:
    """Cost of each stage as the difference of cumulative prefixes: the work of computing
    the outputs of stages 1..k together minus that of stages 1..k-1.  The last stage ends
    with the controller's (tau, y), whose joint cost is the kernel's (one CSE over all
    outputs), so the stages always sum to ``kernel``.  The stages come from the controller
    itself (Controller.stages), never rebuilt here.  Also returns whether every
    intermediate is a node of (tau, y) (the last prefix costs exactly what (tau, y) alone
    cost): then the split is exact."""
    inputs, stages = list(controller.inputs), [(name, list(exprs)) for name, exprs in controller.stages]
    outs, prev, split = [], total(zero()), {}
    for stage, exprs in stages[:-1]:
        outs += exprs
        cum = _packed_counts(inputs, outs)
        split[stage] = minus(cum, prev)
        prev = cum
    stage, final = stages[-1]
    last = _packed_counts(inputs, outs + final)
    joint = _packed_counts(inputs, final)
    split[stage] = minus(joint, prev)
    if joint != kernel:
        raise AssertionError(f"{controller.name}: (tau, y) under one CSE cost {joint}, the kernel {kernel}")
    return split, last == joint


@dataclass
class Counts:
    robot: str
    n: int
    m: int
    p: int  # p1 + p2
    formulations: dict[str, dict] = field(default_factory=dict)
    seconds: float = 0.0
    family: str | None = None  # the chain family of a sweep row (not in as_json)

    def as_json(self) -> dict:
        return {"robot": self.robot, "n": self.n, "m": self.m, "p": self.p,
                "formulations": self.formulations, "notes": NOTES}


NOTES = {
    "counted": "add includes subtraction and negation; mul includes x*x and 2*x; div includes "
               "1/x; fun counts sin, cos, sqrt, pow, ...; constants and input reads are free",
    "lagrange": "controller_lagrange kernel + Gamma^-1 y with diagonal Gamma (p mul); a full "
                "Gamma costs p^2 mul + p(p-1) add instead",
    "table": "on-line work only: controller_table kernel + p mul; 'loads' = table elements "
             "read per tick, not in total",
    "newton_euler": "controller_newton_euler kernel + 10n mul for diagonal Gamma_i; full "
                    "Gamma_i: 100n mul + 90n add",
}


def count_model(cm, reg, controllers: dict, stages: bool = True, formulations=FORMULATIONS) -> Counts:
    spec = cm.spec
    p = reg.w1.shape[1] + reg.w2.shape[1]
    out = Counts(spec.name, spec.n, spec.m, p)
    for name in formulations:
        c = controllers[name]
        kern = total(c.kernel.op_counts())
        adaptive = BY_NAME[name].adaptive
        gam = gamma_counts(c.gamma_blocks) if adaptive else total(zero())
        entry = dict(plus(kern, gam))
        entry["kernel"] = kern
        entry["gamma"] = gam
        entry["gamma_full"] = gamma_counts(c.gamma_blocks, diagonal=False) if adaptive else total(zero())
        if BY_NAME[name].uses_table:
            entry["loads"] = table_loads(c.kernel)
        if stages:
            split, exact = stage_split(c, kern)
            entry["stages_exact"] = exact
            summed = total(zero())
            for v in split.values():
                summed = plus(summed, v)
            if summed != kern:
                raise AssertionError(f"{spec.name}: {name}: stages sum to {summed}, kernel has {kern}")
            if adaptive:
                split["adaptation"] = plus(split["adaptation"], gam)  # Gamma^-1 y belongs to it
            entry["stages"] = split
        out.formulations[name] = entry
    return out


def count_spec(spec, stages: bool = True, c_check: bool = False, formulations=FORMULATIONS) -> Counts:
    """The same derivation as ``ahcgen build`` (derivation.derive), counted (no tables)."""
    from ..codegen.controllers import controller_files
    from ..derivation import derive

    t0 = time.perf_counter()
    d = derive(spec)
    out = count_model(d.model, d.regressors, d.controllers, stages=stages, formulations=formulations)
    if c_check:
        check = c_cross_check(controller_files(spec, d.regressors, d.controllers, d.force), spec, d.controllers)
        for name, v in check.items():
            out.formulations[name]["c"] = v["c_total"]
    out.seconds = time.perf_counter() - t0
    return out


__all__ = ["Counts", "NOTES", "TABLE_ROW", "count_spec", "count_model", "stage_split", "table_loads"]
