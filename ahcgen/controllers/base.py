"""What a controller generator hands to the printers: one per-tick kernel plus how its
inputs split into run-time gains and per-tick signals, and the structure of Gamma."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca

from ..kernel import Kernel, make_kernel
from ..symbolic.constraint import assemble, split_rows
from ..symbolic.reduced import ConstrainedModel
from . import force_law


@dataclass(frozen=True)
class ControllerDef:
    """Everything about one controller that is not its mathematics: the registry entry
    (controllers/__init__.py) that codegen, templates, flops, simulate and the CLI read, so a
    new controller is one module plus one registry line."""

    name: str  # identifier: module and file names, kernel name ("newton_euler")
    cli_name: str  # `--controller` value ("newton-euler")
    class_name: str  # generated Python class
    title: str  # one line, with the paper's equation numbers
    estimate: str  # the step's estimate argument ("theta" or "m_hat")
    estimate_out: str  # its derivative's name in the C API ("dtheta", "dm_hat")
    estimate_doc: str
    #: per-tick signals that come from the off-line table row (empty: no table)
    table_inputs: tuple[str, ...]
    #: C symbol prefix after "<robot>_" (the table controller keeps clear of the loader)
    c_suffix: str
    make: Callable  # (ConstrainedModel, Regressors) -> Controller
    #: run-time gains besides Gamma, in the kernel's (and the C gains struct's) order
    gains: tuple[str, ...] = ()
    #: False: the estimate is a fixed parameter vector (its rate is 0; no Gamma)
    adaptive: bool = True

    @property
    def constructor_gains(self) -> tuple[str, ...]:
        """What the generated class's constructor accepts as gains."""
        return self.gains + (("Gamma",) if self.adaptive else ())

    @property
    def uses_table(self) -> bool:
        return bool(self.table_inputs)

    @property
    def estimate_is_matrix(self) -> bool:
        return self.estimate == "m_hat"


#: the controllers whose generated C step computes the regressor products after a
#: product-free kernel, in the SIMD helper of templates/c/controller.c.jinja (docs/performance.md,
#: "Regressor products with SIMD").  Measured in the one-binary benchmark: the table step gains
#: (its W is the loaded row); the Lagrange and computed-torque steps compute W on line, and
#: through memory it costs more than the products gain, so they keep one kernel.  The split of
#: all three is built and tested (tests/test_c_products.py) with this set widened.
LOOP_PRODUCTS: frozenset[str] = frozenset({"table"})


@dataclass(frozen=True)
class Product:
    """One regressor block whose products the generated C step computes as loops after the
    product-free kernel (docs/performance.md, "Regressor products with SIMD"):

        tau[rows[i]] = sum_j W[i, j] theta[theta[0] + j]  (+ or -)  tau_pre[rows[i]]
        y[y[0] + j]  = sum_i W[i, j] t[i]                 (if y is not None)

    W (shape rows x cols, row-major) is an output of ``Controller.product_kernel`` or, for
    the table controller, a table input of the same name."""

    matrix: str  # "W1" / "W2": a product-kernel output, or a table input
    shape: tuple[int, int]
    rows: tuple[int, ...]  # the rows of tau, in W's row order
    subtract: bool  # tau = W theta - tau_pre (the independent rows (3.6), (3.12)) instead of +
    theta: tuple[int, int]  # slice of the estimate
    t: str | None = None  # product-kernel output multiplied by W' into y (None: no adaptation)
    y: tuple[int, int] | None = None  # slice of y
    #: W stored row by row, row i from column starts[i] (a table block: ahcgen/table_layout.py);
    #: None: dense, row-major
    starts: tuple[int, ...] | None = None
    #: a table input's entries that are the constant 0 in the full kernel (row by row, r x p),
    #: which the loops still multiply where they are stored; None: not known (a kernel output,
    #: whose zeros product_extra_counts reads off the product kernel)
    zeros: tuple[tuple[bool, ...], ...] | None = None

    def stored(self) -> int:
        """Entries of W the loops read."""
        r, p = self.shape
        return r * p if self.starts is None else sum(p - s for s in self.starts)


@dataclass(frozen=True)
class Controller:
    name: str  # the ControllerDef's name
    kernel: Kernel  # outputs: tau (n), y (adaptation before Gamma^{-1})
    signals: tuple[str, ...]  # per-tick kernel inputs, in step() order
    gains: tuple[str, ...]  # kernel inputs that are gains (a struct in C)
    #: d/dt estimate = Gamma^{-1} y with Gamma block-diagonal with these block sizes:
    #: (p,) for the Lagrange forms, (10,) * n for Newton-Euler (one Gamma_i per link)
    gamma_blocks: tuple[int, ...]
    #: the kernel's inputs as SX symbols, and its intermediate results in the order of the
    #: computation, grouped by stage (the last stage ends with (tau, y)): what the
    #: operation counter splits the tick by
    inputs: tuple[tuple[str, ca.SX], ...] = ()
    stages: tuple[tuple[str, tuple[ca.SX, ...]], ...] = ()
    #: the generated C step: this kernel without the regressor products (outputs tau_pre,
    #: t1, t2, the W it computes, then the force law's), and the products as loops after
    #: it; None: the C step calls ``kernel`` (Python, flops and everything else read ``kernel``)
    product_kernel: Kernel | None = None
    products: tuple[Product, ...] = ()


@dataclass(frozen=True)
class Measured:
    """Per-tick measured and desired signals as SX symbols, and the error signals of
    (3.4) built from them: shared by the three controllers."""

    q: ca.SX
    dq: ca.SX
    lam: ca.SX
    q2: ca.SX
    dq2: ca.SX
    q2_err: ca.SX  # q2~ = q2 - q2d
    dq2r: ca.SX  # (3.4)
    ddq2r: ca.SX
    s: ca.SX  # dq2 - dq2r = dq2~ + kr q2~
    K: ca.SX  # J1' [Kf (lambda - lambda_d) - lambda (+ sat(Ki z))]   (3.5), docs/theory.md 9.3
    EK: ca.SX  # E' K, from the bracket at once: on a surface E' J1' = -J2' (no J1^-1)  (3.6)
    z: ca.SX | None = None  # the integral force law's state (None: the paper's law)
    dz: ca.SX | None = None  # its rate
    force_gains: tuple[tuple[str, ca.SX], ...] = ()  # the force law's gains besides Kf

    def force_signals(self) -> tuple[tuple[str, ca.SX], ...]:
        """The force law's per-tick input (after the estimate in step()), if any."""
        return () if self.z is None else (("z", self.z),)

    def force_results(self) -> tuple[ca.SX, ...]:
        return () if self.dz is None else (self.dz,)

    def force_outputs(self) -> tuple[tuple[str, ca.SX], ...]:
        """The force law's output (after y), if any."""
        return () if self.dz is None else (("dz", self.dz),)


def gain_symbols(cm: ConstrainedModel) -> dict[str, ca.SX]:
    """The gains as SX symbols.  With robot.yaml's gains.structure "diagonal" (the default)
    Kv, Kp, Kf are symbols on a diagonal sparsity: products with them multiply only the
    diagonal, and the kernel's input is the diagonal (make_kernel reads the nonzeros of a
    sparse input; docs/performance.md, "Gain structure")."""
    m, nd = cm.spec.m, cm.spec.n - cm.spec.m

    def matrix(name, k):
        if cm.spec.gains.structure == "diagonal":
            return ca.SX.sym(name, ca.Sparsity.diag(k))
        return ca.SX.sym(name, k, k)

    return {"kr": ca.SX.sym("kr"), "Kv": matrix("Kv", m), "Kp": matrix("Kp", m),
            "Kf": matrix("Kf", nd), "sigma": ca.SX.sym("sigma"), "rho": ca.SX.sym("rho"),
            **force_law.gain_symbols(cm.spec)}


def measured(cm: ConstrainedModel, q2d: ca.SX, dq2d: ca.SX, ddq2d: ca.SX, lam_d: ca.SX,
             g: dict[str, ca.SX]) -> Measured:
    n, nd = cm.spec.n, cm.spec.n - cm.spec.m
    q, dq, lam = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("lam", nd)
    _, q2 = split_rows(cm.spec, q)
    _, dq2 = split_rows(cm.spec, dq)
    kr = g["kr"]
    q2_err = q2 - q2d
    dq2r = dq2d - kr * q2_err  # (3.4)
    ddq2r = ddq2d - kr * (dq2 - dq2d)
    s = dq2 - dq2r
    # (3.5), (3.17); on a surface lam is the force f in newtons and K = J1' [Kf (f - f_d) - f]
    # (docs/theory.md): force_map is the identity for an explicit Omega; the integral law adds
    # sat(Ki z) inside the bracket (docs/theory.md section 9.3)
    force_map, force_map2 = ca.substitute([cm.ck.force_map, cm.ck.force_map2], [cm.config],
                                          [cm.ck.config_of(q)])
    b = force_law.bracket(cm.spec, g["Kf"], lam, lam_d, g)
    K = ca.mtimes(force_map, b.u)
    EK = ca.mtimes(force_map2, b.u)  # = E' K
    fg = tuple((k, g[k]) for k in force_law.gain_names(cm.spec))
    return Measured(q, dq, lam, q2, dq2, q2_err, dq2r, ddq2r, s, K, EK, b.z, b.dz, fg)


def on_model(cm: ConstrainedModel, exprs: list[ca.SX], x: Measured, v: ca.SX, u: ca.SX) -> list[ca.SX]:
    """Evaluate model expressions in (config, dq2, v, u) at the measured state: the
    configuration the constraint form reads off the measured q, and dq2."""
    return ca.substitute(exprs, [cm.config, cm.dq2, cm.v, cm.u], [cm.ck.config_of(x.q), x.dq2, v, u])


def split_products(cm: ConstrainedModel, name: str, doc: str, inputs: list[tuple[str, ca.SX]],
                   pre: tuple[ca.SX, ca.SX], W: tuple[ca.SX | str, ca.SX | str], theta_sizes: tuple[int, int],
                   t: tuple[ca.SX, ca.SX] | None, force_outputs,
                   starts: tuple = (None, None), zeros: tuple = (None, None),
                   ) -> tuple[Kernel, tuple[Product, ...]]:
    """The product-free kernel and the product blocks of a controller whose torque is
    tau1 = W1 theta1 + pre1 (3.5), (3.11) and tau2 = W2 theta2 - pre2 (3.6), (3.12), and whose
    adaptation (if ``t``) is y = [W1' t1; W2' t2] (3.7), (3.13).  An entry of ``W`` is either
    the SX matrix the kernel computes (an output of the same name) or the name of a table
    input (the loops read the loaded row, stored from the columns ``starts``, with the
    constant zeros ``zeros`` of the full kernel: see Product)."""
    nd, m = cm.spec.n - cm.spec.m, cm.spec.m
    dep, ind = cm.spec.constraint.dependent, cm.spec.constraint.independent
    outputs = [("tau_pre", assemble(cm.spec, pre[0], pre[1]))]
    if t is not None:
        outputs += [("t1", t[0]), ("t2", t[1])]
    names = ("W1", "W2")
    outputs += [(nm, w) for nm, w in zip(names, W) if not isinstance(w, str)]
    outputs += list(force_outputs)
    kernel = make_kernel(name, doc, inputs, outputs, matrices=names, reassociate=True)
    p1, p2 = theta_sizes
    products = (
        Product("W1", (nd, p1), tuple(dep), False, (0, p1), "t1" if t is not None else None,
                (0, p1) if t is not None else None, starts[0], zeros[0]),
        Product("W2", (m, p2), tuple(ind), True, (p1, p1 + p2), "t2" if t is not None else None,
                (p1, p1 + p2) if t is not None else None, starts[1], zeros[1]),
    )
    return kernel, products
