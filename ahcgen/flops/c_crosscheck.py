"""The cross-check: count the operators in the rendered C text, independently of the
expression graph (docs/flops.md, "Cross-check against the emitted C")."""
from __future__ import annotations

import re

from .opcounts import FORMULATIONS, gamma_counts, minus, plus, total, zero

_ASSIGN = re.compile(r"^\s*w\d+\s*=\s*(.*);\s*$")
_W = r"w\d+"
_NUM = r"-?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?"
#: a store to an output element: tau[3] = w12;  W2[7] = 0.0;
_STORE = re.compile(rf"^\s*[A-Za-z_]\w*\[\d+\]\s*=\s*(?:w\d+|{_NUM});\s*$")
#: the comment heading a product block of the step (docs/performance.md, "Regressor products with SIMD")
_PRODUCT = re.compile(r"/\* product (\w+) \((\d+) x (\d+)\): tau = \w+ theta [-+] tau_pre[^;*]*(; y = \w+' t)?"
                      r"[^\n]*\n\s*\{\n\s*static const int rows\[\d+\] = \{[^}]*\};\n"
                      r"(?:\s*static const int start\[\d+\] = \{ ([\d, ]+) \};)?")


def classify_c_expression(rhs: str) -> str | None:
    """The counter class of the right-hand side of one ``wN = ...;`` line, or None if it is
    free (an input read ``q[3]`` or a constant); "muladd" for the printer's multiply-add
    macro, which counts one mul and one add."""
    rhs = rhs.strip()
    if re.fullmatch(r"trig_[sc]\d+\[\d+\]", rhs):
        return "fun"  # a sine or cosine read from its batch (docs/flops.md)
    if re.fullmatch(r"[A-Za-z_]\w*\[\d+\]", rhs) or re.fullmatch(_NUM, rhs):
        return None
    if re.fullmatch(rf"-{_W}", rhs):
        return "add"  # negation
    if re.fullmatch(rf"2\.0\*{_W}", rhs):
        return "mul"  # doubling
    if re.fullmatch(rf"1\.0/{_W}", rhs):
        return "div"  # reciprocal
    mo = re.fullmatch(rf"({_W})\*({_W})", rhs)
    if mo:
        return "mul"  # square (a*a) or any product printed without spaces
    mo = re.fullmatch(rf"{_W} ([-+*/]) {_W}", rhs)
    if mo:
        return {"+": "add", "-": "add", "*": "mul", "/": "div"}[mo.group(1)]
    if re.fullmatch(rf"[A-Z][A-Z0-9_]*_MULADD\(-?{_W}, {_W}, -?{_W}\)", rhs):
        return "muladd"  # a * b + c: one mul and one add (docs/flops.md)
    if re.fullmatch(rf"[a-z][a-z0-9]*\({_W}(, {_W})?\)", rhs):
        return "fun"
    raise ValueError(f"unrecognised C expression: {rhs!r}")


def _function_body(text: str, signature: str) -> str:
    start = text.index(signature)
    brace = text.index("{", start)
    depth, i = 0, brace
    while True:
        if text[i] == "{":
            depth += 1
        elif text[i] == "}":
            depth -= 1
            if depth == 0:
                return text[brace + 1:i]
        i += 1


def c_kernel_counts(text: str, prefix: str) -> dict[str, int]:
    """Operators of ``static void <prefix>_kernel(...)`` in a rendered c/<prefix>.c."""
    from ..codegen.c_files import SINCOS_HEADER
    from ..codegen.controllers import SINCOS

    body = _function_body(text, f"static void {prefix}_kernel(")
    c = zero()
    called: dict[str, int] = {}  # trig batch -> lanes its call computed, so far
    batch_call = re.compile(rf"^\s*{SINCOS}\(trig_x(\d+), trig_s\1, trig_c\1, (\d+)\);\s*$")
    for line in body.splitlines():
        mo = _ASSIGN.match(line)
        call = batch_call.match(line)
        if call:  # the sines and cosines are counted where they are read, one fun each
            if f'#include "{SINCOS_HEADER}"' not in text:
                raise ValueError(f"c/{prefix}.c calls {SINCOS} without including {SINCOS_HEADER}")
            called[call.group(1)] = int(call.group(2))
        elif mo:
            read = re.fullmatch(r"trig_[sc](\d+)\[(\d+)\]", mo.group(1).strip())
            if read and int(read.group(2)) >= called.get(read.group(1), 0):
                raise ValueError(f"{prefix}_kernel reads {mo.group(1).strip()} before its batch computed it")
            kind = classify_c_expression(mo.group(1))
            for k in (("mul", "add") if kind == "muladd" else (kind,) if kind else ()):
                c[k] += 1
        elif "=" in line and not line.strip().startswith(("double ", "(void)")) \
                and not _STORE.match(line):
            raise ValueError(f"unrecognised C line in {prefix}_kernel: {line.strip()!r}")
    return total(c)


def c_product_counts(text: str, prefix: str) -> dict[str, int]:
    """Arithmetic of the regressor products of ``<prefix>_step`` from their dimensions in the
    C text: per block ``W`` (r x p, stored from the columns of its ``start`` array, if any),
    :func:`ahcgen.codegen.controllers.product_block_counts`: the portable loops of
    ``ahc_products`` (c/ahc_products.h) exactly.
    The SIMD path does the same multiplications, in fused multiply-adds, with its four lane
    sums started at zero: 4 more additions per row of W theta (p >= 4), 1 more per column of y
    in the four-column steps (docs/flops.md).
    Zero when the step calls the whole kernel."""
    from ..codegen.controllers import product_block_counts

    body = _function_body(text, f"int {prefix}_step(")
    c = zero()
    blocks = _PRODUCT.findall(body)
    for _, r, p, adapt, starts in blocks:  # the dimensions (and where rows are stored from) read off the C text
        first = tuple(int(v) for v in starts.split(",")) if starts else None
        c = plus(c, product_block_counts(int(r), int(p), bool(adapt), first))
    if blocks:  # the loops themselves (the static c/ahc_products.h), not only their comments
        from ..codegen.c_files import PRODUCTS_HEADER
        from ..codegen.render import STATIC_DIR

        assert f'#include "{PRODUCTS_HEADER}"' in text
        helper = _function_body((STATIC_DIR / "c" / PRODUCTS_HEADER).read_text(), "static void ahc_products(")
        assert "dot[r] = W[b + f] * th[f];" in helper and "y[j] += W[b + j] * tr;" in helper
        assert len(re.findall(r"\bahc_products\(", body)) == len(blocks)
    return total(c)


def product_extra_counts(c) -> tuple[dict[str, int], dict[str, int]]:
    """What the C step's loops and product-free kernel execute beyond the full kernel
    (``Controller.kernel``, which ``ahcgen flops`` counts), from the graphs, in two parts:

    * ``zeros``: the loops multiply every stored entry of W, also the ones that are the
      constant 0 in the full kernel (the graph skips them): per such entry one mul and one
      add in W theta, and in y = W' t one mul and one add, one add less for a column whose
      stored entries are all zeros;
    * ``rest``: the remainder, W entries the full kernel never forms on their own (a
      negation or doubling casadi folded into the product with theta) and CSE that finds
      other sharing without the products.  0 for the table controller (W is its input)."""
    from ..codegen.controllers import product_loop_counts

    if c.product_kernel is None:
        return total(zero()), total(zero())
    k = c.product_kernel
    outs = {p.name: i for i, p in enumerate(k.outputs)}
    defs = {ins.out: ins for ins in k.body}
    z = zero()
    for pr in c.products:
        r, p = pr.shape
        starts = pr.starts if pr.starts is not None else (0,) * r
        if pr.zeros is not None:  # a table input: its zeros are given
            zero_at = [list(row) for row in pr.zeros]
        elif pr.matrix in outs:
            res = k.results[outs[pr.matrix]]
            zero_at = [[res[i * p + j] is None or (defs[res[i * p + j]].op == "const" and defs[res[i * p + j]].value == 0.0)
                        for j in range(p)] for i in range(r)]
        else:
            continue  # a table input whose zeros are not known
        touched = [[zero_at[i][j] and j >= starts[i] for j in range(p)] for i in range(r)]
        nz = sum(map(sum, touched))
        z["mul"] += nz
        z["add"] += nz
        if pr.y is not None:
            z["mul"] += nz
            z["add"] += nz - sum(1 for j in range(p) if any(j >= starts[i] for i in range(r))
                                 and all(zero_at[i][j] for i in range(r) if j >= starts[i]))
    step = plus(k.op_counts(), product_loop_counts(c.products))
    rest = minus(minus(step, c.kernel.op_counts()), z)
    return total(z), rest


def c_gamma_counts(text: str, prefix: str, diagonal: bool = True) -> dict[str, int]:
    """Arithmetic of the Gamma^-1 y loop of ``<prefix>_step``, from the loop structure:
    ``for (b < NB) for (i < B) d[i] = g[..] * yb[i]`` (diagonal) or
    ``acc += g[..] * yb[j]`` over ``j < B`` (full)."""
    body = _function_body(text, f"int {prefix}_step(")
    body = body[body.index("d/dt estimate = Gamma^-1 y"):]  # after the product loops, if any
    nb = int(re.search(r"for \(b = 0; b < (\d+); \+\+b\)", body).group(1))
    bs = int(re.search(r"for \(i = 0; i < (\d+); \+\+i\) \{", body).group(1))
    if diagonal:
        assert re.search(r"d\[i\] = g\[[^\]]*\] \* yb\[i\];", body)
        return total({"mul": nb * bs})
    assert re.search(r"for \(j = 0; j < (\d+); \+\+j\) acc \+= g\[[^\]]*\] \* yb\[j\];", body)
    return total({"mul": nb * bs * bs, "add": nb * bs * bs})


def c_cross_check(files: dict[str, bytes], spec, controllers: dict) -> dict[str, dict]:
    """Per formulation: the counts from the C text, beside the counts from the graph."""
    from ..codegen.controllers import c_prefix
    from ..controllers import BY_NAME

    out = {}
    for name in (n for n in FORMULATIONS if n in controllers):
        c = controllers[name]
        prefix = c_prefix(spec, c)
        text = files[f"c/{prefix}.c"]
        text = text.decode() if isinstance(text, bytes) else text
        ck = c_kernel_counts(text, prefix)
        cp = c_product_counts(text, prefix)
        adaptive = BY_NAME[name].adaptive  # a non-adaptive step writes zeros, no Gamma loop
        cg = c_gamma_counts(text, prefix) if adaptive else total(zero())
        zeros, rest = product_extra_counts(c)
        # the step's arithmetic from the C text, less what it does beyond the full kernel
        # (from the graphs): equal to the full kernel's count plus Gamma^-1 y exactly when the
        # C text is the product-free kernel and loops of the graphs
        c_full = minus(minus(plus(plus(ck, cp), cg), zeros), rest)
        out[name] = {"c_kernel": ck, "c_products": cp, "c_gamma": cg, "c_step": plus(plus(ck, cp), cg),
                     "product_zeros": zeros, "product_rest": rest, "c_total": c_full,
                     "graph_kernel": total(c.kernel.op_counts()),
                     "graph_total": plus(c.kernel.op_counts(),
                                         gamma_counts(c.gamma_blocks) if adaptive else total(zero()))}
    return out


__all__ = ["classify_c_expression", "c_kernel_counts", "c_product_counts", "product_extra_counts",
           "c_gamma_counts", "c_cross_check"]
