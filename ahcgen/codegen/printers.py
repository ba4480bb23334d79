"""Print kernels as straight-line Python (floats + math, one numpy array per output) and as
C99 statements.  Templates only lay out what is printed here."""
from __future__ import annotations

import heapq
from collections import Counter
from dataclasses import dataclass

from ..functions import CALLS, MATH_NAMES
from ..kernel import Instr, Kernel

# C name -> Python name where they differ (from the one function table); pow is printed **
PY_FUNCS = {c: py for c, py, _ in CALLS.values() if py != c} | {"pow": None}


def literal(x: float) -> str:
    """Shortest round-trip decimal, valid in Python and C (always with '.' or 'e')."""
    r = repr(float(x))
    if r in ("inf", "-inf", "nan"):
        raise ValueError(f"non-finite constant {r}")
    return r if ("." in r or "e" in r) else r + ".0"


@dataclass(frozen=True)
class Syntax:
    """What differs between the languages' statements: the name of a whitelisted function
    (ahcgen/functions.py), how pow is written, the statement terminator.  A backend's printer
    choice (ahcgen/codegen/backends.py)."""

    name: str
    functions: dict[str, str]  # casadi's C name -> this language's name, where they differ
    pow_infix: bool            # a ** b rather than pow(a, b)
    terminator: str

    def call(self, symbol: str, args: list[str]) -> str:
        if symbol == "pow" and self.pow_infix:
            return f"{args[0]}**{args[1]}"
        return f"{self.functions.get(symbol, symbol)}({', '.join(args)})"


PYTHON = Syntax("py", {c: py for c, py in PY_FUNCS.items() if py is not None}, pow_infix=True, terminator="")
C = Syntax("c", {}, pow_infix=False, terminator=";")


def _expr(ins: Instr, syntax: Syntax) -> str:
    a = [f"w{i}" for i in ins.args]
    if ins.op == "binop":
        return f"{a[0]} {ins.symbol} {a[1]}"
    if ins.op == "neg":
        return f"-{a[0]}"
    if ins.op == "sq":
        return f"{a[0]}*{a[0]}"
    if ins.op == "twice":
        return f"2.0*{a[0]}"
    if ins.op == "inv":
        return f"1.0/{a[0]}"
    if ins.op == "call":
        return syntax.call(ins.symbol, a)
    raise ValueError(ins.op)


def _assignment(ins: Instr, input_names: list[str], syntax: Syntax) -> str:
    """One instruction; input element e of input i is read as ``input_names[i][e]``."""
    if ins.op == "input":
        i, e = ins.input
        rhs = f"{input_names[i]}[{e}]"
    elif ins.op == "const":
        rhs = literal(ins.value)
    else:
        rhs = _expr(ins, syntax)
    return f"w{ins.out} = {rhs}{syntax.terminator}"


def _assignments(kernel: Kernel, input_names: list[str], syntax: Syntax) -> list[str]:
    return [_assignment(ins, input_names, syntax) for ins in kernel.body]


def python_statements(kernel: Kernel, input_names: list[str]) -> list[str]:
    """Assignments of the kernel body (the caller binds the input names to flat sequences
    of floats)."""
    return _assignments(kernel, input_names, PYTHON)


def result_ref(kernel: Kernel, o: int, e: int) -> str:
    slot = kernel.results[o][e]
    return "0.0" if slot is None else f"w{slot}"


def python_result(kernel: Kernel, o: int) -> str:
    """A numpy array expression for output o: 1-D for vectors, 2-D for matrices."""
    port = kernel.outputs[o]
    rows, cols = port.shape
    refs = [result_ref(kernel, o, e) for e in range(port.size)]
    if not port.matrix:
        return f"_np.array([{', '.join(refs)}])"
    body = ", ".join("[" + ", ".join(refs[r * cols:(r + 1) * cols]) + "]" for r in range(rows))
    return f"_np.array([{body}])"


def multiply_adds(kernel: Kernel) -> dict[int, tuple[str, str, str, int]]:
    """The additions and subtractions of the body that take a product read nowhere else:
    slot of the sum -> (a, b, c, slot of the product) with the sum equal to a * b + c, the
    negations written into a or c (``x - p*q`` is ``(-p) * q + x``, ``p*q - x`` is
    ``p * q + (-x)``: exactly the same doubles unfused, since negation is exact).  The C
    printer writes these as one multiply-add (docs/performance.md, "Multiply-adds")."""
    uses = Counter(a for ins in kernel.body for a in ins.args)
    uses.update(w for r in kernel.results for w in r if w is not None)
    defs = {ins.out: ins for ins in kernel.body}
    taken: set[int] = set()
    out = {}

    def product(w):
        d = defs[w]
        return d.op == "binop" and d.symbol == "*" and uses[w] == 1 and w not in taken

    for ins in kernel.body:
        if ins.op != "binop" or ins.symbol not in "+-" or ins.args[0] == ins.args[1]:
            continue
        x, y = ins.args
        if product(y):  # x + p*q, x - p*q
            p, q = defs[y].args
            out[ins.out] = (f"w{p}" if ins.symbol == "+" else f"-w{p}", f"w{q}", f"w{x}", y)
            taken.add(y)
        elif product(x):  # p*q + y, p*q - y
            p, q = defs[x].args
            out[ins.out] = (f"w{p}", f"w{q}", f"w{y}" if ins.symbol == "+" else f"-w{y}", x)
            taken.add(x)
    return out


#: functions evaluated together by the C helper ``ahc_sincos`` of c/ahc_sincos.h
#: (docs/performance.md, "Sines and cosines, four at a time"), lanes per SIMD step
TRIG = ("sin", "cos")
TRIG_LANES = 4


@dataclass(frozen=True)
class TrigBatch:
    """The sines and cosines of the kernel whose arguments are ready at the same time: per
    argument slot the slots receiving sin and cos (None where the kernel takes only one)."""

    index: int
    args: tuple[int, ...]
    sin: tuple[int | None, ...]
    cos: tuple[int | None, ...]

    @property
    def padded(self) -> int:
        return -(-len(self.args) // TRIG_LANES) * TRIG_LANES

    @property
    def outs(self) -> tuple[int, ...]:
        return tuple(w for w in self.sin + self.cos if w is not None)


def trig_batches(kernel: Kernel) -> list[TrigBatch]:
    """Group the kernel's sin and cos calls by depth: an argument's depth is the number of
    sin and cos calls on its longest path from the inputs, so the arguments of one depth
    never depend on each other's results (ur6: the four measured joint angles, then the
    cam-law angle computed from a sine).  A depth with a single argument stays as it is
    (gcc already makes one ``sincos`` of a sin and a cos)."""
    depth: dict[int, int] = {}
    calls: dict[int, dict[str, int]] = {}
    for ins in kernel.body:
        if ins.op == "call" and ins.symbol in TRIG:
            calls.setdefault(ins.args[0], {})[ins.symbol] = ins.out
            depth[ins.out] = depth.get(ins.args[0], 0) + 1
        else:
            depth[ins.out] = max((depth.get(a, 0) for a in ins.args), default=0)
    groups: dict[int, list[int]] = {}
    for arg in calls:  # first appearance order
        groups.setdefault(depth.get(arg, 0), []).append(arg)
    batches = []
    for d in sorted(groups):
        args = groups[d]
        if len(args) < 2:
            continue
        batches.append(TrigBatch(len(batches), tuple(args), tuple(calls[a].get("sin") for a in args),
                                 tuple(calls[a].get("cos") for a in args)))
    return batches


def _schedule(kernel: Kernel, batches: list[TrigBatch]) -> list[Instr | TrigBatch]:
    """The body in an order where each batch is one step: a stable topological order (the
    kernel's own order, except that a batch's arguments and what they need come as early
    as its first call did, and the batch right after them)."""
    batched = {w: b for b in batches for w in b.outs}
    items: list[Instr | TrigBatch] = [ins for ins in kernel.body if ins.out not in batched] + batches
    position = {ins.out: k for k, ins in enumerate(kernel.body)}
    producer: dict[int, int] = {}
    for k, it in enumerate(items):
        for w in (it.outs if isinstance(it, TrigBatch) else (it.out,)):
            producer[w] = k
    deps = [sorted({producer[a] for a in it.args}) for it in items]
    prio = [min(position[w] for w in it.outs) if isinstance(it, TrigBatch) else position[it.out]
            for it in items]
    for k in range(len(items) - len(batches), len(items)):  # pull each batch's inputs forward
        stack = list(deps[k])
        while stack:
            j = stack.pop()
            if prio[j] > prio[k]:
                prio[j] = prio[k]
                stack.extend(deps[j])
    users: list[list[int]] = [[] for _ in items]
    waiting = [len(d) for d in deps]
    for k, d in enumerate(deps):
        for j in d:
            users[j].append(k)
    ready = [(prio[k], k) for k in range(len(items)) if waiting[k] == 0]
    heapq.heapify(ready)
    order = []
    while ready:
        _, k = heapq.heappop(ready)
        order.append(items[k])
        for u in users[k]:
            waiting[u] -= 1
            if waiting[u] == 0:
                heapq.heappush(ready, (prio[u], u))
    assert len(order) == len(items), "kernel body is not acyclic"
    return order


def _trig_lines(b: TrigBatch, helper: str) -> list[str]:
    x, s, c = (f"trig_{v}{b.index}" for v in "xsc")
    lines = [f"{x}[{k}] = w{a};" for k, a in enumerate(b.args)]
    lines.append(f"{helper}({x}, {s}, {c}, {len(b.args)});")
    for k in range(len(b.args)):
        lines += [f"w{w} = {arr}[{k}];" for w, arr in ((b.sin[k], s), (b.cos[k], c)) if w is not None]
    return lines


def c_statements(kernel: Kernel, input_names: list[str], output_names: list[str],
                 muladd: str | None = None, sincos: str | None = None) -> list[str]:
    """C99 body: declarations of the work slots, the assignments, the stores to outputs
    (row-major).  Inputs and outputs are ``const double*`` / ``double*`` named as given.
    With ``muladd`` (the name of a macro ``M(a, b, c)`` for a * b + c), every sum of
    :func:`multiply_adds` is one ``M(a, b, c)`` and its product is not written on its own.
    With ``sincos`` (the name of a function ``f(x, s, c, count)``), every batch of
    :func:`trig_batches` is one call of it, through arrays ``trig_x<k>``, ``trig_s<k>``,
    ``trig_c<k>`` padded to a multiple of four lanes (the padding zeros)."""
    fused = multiply_adds(kernel) if muladd else {}
    products = {f[3] for f in fused.values()}
    batches = trig_batches(kernel) if sincos else []
    body = _schedule(kernel, batches) if batches else list(kernel.body)
    batched = {w for b in batches for w in b.outs}
    slots = sorted({ins.out for ins in kernel.body} - products)
    lines = []
    for k in range(0, len(slots), 12):
        lines.append("double " + ", ".join(f"w{s}" for s in slots[k:k + 12]) + ";")
    for b in batches:
        lines.append(f"double trig_x{b.index}[{b.padded}] = {{0.0}}, trig_s{b.index}[{b.padded}], "
                     f"trig_c{b.index}[{b.padded}];")
    for ins in body:
        if isinstance(ins, TrigBatch):
            lines += _trig_lines(ins, sincos)
        elif ins.out in products or ins.out in batched:
            continue
        elif ins.out in fused:
            a, b, c, _ = fused[ins.out]
            lines.append(f"w{ins.out} = {muladd}({a}, {b}, {c});")
        else:
            lines.append(_assignment(ins, input_names, C))
    for o, port in enumerate(kernel.outputs):
        for e in range(port.size):
            lines.append(f"{output_names[o]}[{e}] = {result_ref(kernel, o, e)};")
    return lines


def ops_comment(kernel: Kernel) -> str:
    c = kernel.op_counts()
    return f"operations per call: {c['add']} add, {c['mul']} mul, {c['div']} div, {c['fun']} fun ({c['total']} total)"
