"""Support files of the C backend: the loader ``_cbackend.py`` (ctypes, and the CPython
extension where Python's headers exist), the extension's source ``pyext/<name>_pyext.c``,
``c/Makefile``, ``c/CMakeLists.txt`` and the example program ``c/main.c``.

``c_support_files(build)`` needs only ``build.spec``, ``build.model``, ``build.regressors``
and ``build.controllers`` (a Build whose ``files`` are not filled yet will do).  The example
bakes in the state on the desired trajectory at t = 0, evaluated here from the model."""
from __future__ import annotations

import casadi as ca
import numpy as np

from ..fixed_order import matmul as mm

from ..symbolic import friction as fr
from ..table_layout import table_layout
from .controllers import c_outputs, c_prefix, c_signals, definition
from .printers import literal
from .render import Artefact, produce

#: the static C headers (ahcgen/package_runtime/c/): the kernels' sines and cosines, the
#: steps' regressor products
SINCOS_HEADER = "ahc_sincos.h"
PRODUCTS_HEADER = "ahc_products.h"
#: opening table.bin (a regular file only), included by <name>_table.c
FILE_HEADER = "ahc_file.h"
#: the static helpers of the CPython extension (ahcgen/package_runtime/pyext/)
PYEXT_HEADER = "pyext/ahc_pyext.h"
#: the example keeps the table in a static buffer up to this size, else it skips the table
STATIC_TABLE_LIMIT = 256 * 1024 * 1024
EXAMPLE_TICKS = 3


def c_source_names(build) -> tuple[list[str], list[str]]:
    """The library's C sources and headers (relative to c/), in a fixed order; main.c apart."""
    name = build.spec.name
    prefixes = [c_prefix(build.spec, c) for c in build.controllers.values()]
    sources = sorted([f"{p}.c" for p in prefixes] + [f"{name}_table.c", f"{name}_constraint.c"])
    headers = sorted([f"{p}.h" for p in prefixes] + [f"{name}_table.h", f"{name}_common.h",
                                                     f"{name}_constraint.h", SINCOS_HEADER, PRODUCTS_HEADER,
                                                     FILE_HEADER])
    return sources, headers


def initial_state(build) -> dict[str, np.ndarray]:
    """q, dq on the constraint at the desired q2d(0), dq2d(0), the desired signals at t = 0,
    lam = lam_d(0), and the nominal estimates theta = [T1 pi; T2 pi], m_hat = pi."""
    spec, cm, reg = build.spec, build.model, build.regressors
    from ..gains.along import desired_path

    path = build.path if build.path is not None else desired_path(cm.ck)
    q2d, dq2d, ddq2d, lam_d = (np.array(x, dtype=float).ravel() for x in path.desired(0))
    config = np.asarray(path.config[0])
    f = ca.Function("q_E", [cm.config], [cm.ck.q, cm.E])
    q, E = (np.asarray(x.full(), dtype=float) for x in f(config))
    q = q.ravel()
    c = spec.constraint
    dq = np.zeros(spec.n)
    dq[list(c.dependent)] = mm(E, dq2d).ravel()  # fixed order: printed into main.c
    dq[list(c.independent)] = dq2d
    pi = fr.parameters(spec)  # pi, then the friction coefficients (symbolic/friction.py)
    theta = np.concatenate([mm(reg.base1.T, pi), mm(reg.base2.T, pi)])
    out = {"q": q, "dq": dq, "lam": lam_d, "q2d": q2d, "dq2d": dq2d, "ddq2d": ddq2d,
           "lam_d": lam_d, "theta": theta, "m_hat": fr.m_hat_nominal(spec).ravel()}
    for key, value in out.items():
        if not np.isfinite(value).all():
            raise ArithmeticError(f"{spec.name}: {key} at t = 0 is not finite")
    return out


def _lines(values, per_line: int = 4) -> list[str]:
    lit = [literal(v) for v in values]
    return [", ".join(lit[i:i + per_line]) + "," for i in range(0, len(lit), per_line)]


def main_context(build) -> dict:
    spec = build.spec
    state = initial_state(build)
    arrays = [{"name": f"{k}0", "size": len(v), "lines": _lines(v)} for k, v in state.items()]
    controllers = []
    for c in build.controllers.values():
        prefix = c_prefix(spec, c)
        d = definition(c)
        call = []
        for s in ([*c.signals] if not d.uses_table else ["table", "k", *c.signals]):
            if s in d.table_inputs:
                continue  # from the table row
            call.append({"table": "table", "k": "k", "z": "z"}.get(s, "estimate" if s == d.estimate else f"{s}0"))
        controllers.append({"ctrl": c.name, "prefix": prefix, "PREFIX": prefix.upper(),
                            "title": d.title, "call": call, "uses_table": d.uses_table,
                            "estimate_name": d.estimate_out, "estimate_init": f"{d.estimate}0",
                            "integral": "z" in c.signals})
    row = table_layout(build).row_doubles
    table_bytes = int(spec.trajectory.n_ticks) * row * 8
    return {"name": spec.name, "NAME": spec.name.upper(), "ticks": EXAMPLE_TICKS,
            "dt": literal(float(spec.trajectory.dt)), "arrays": arrays, "controllers": controllers,
            "table_static": table_bytes <= STATIC_TABLE_LIMIT, "table_bytes": table_bytes}


def extension_context(build) -> dict:
    """pyext/<name>_pyext.c: per controller its step's array inputs and outputs with their
    shapes, in the order of <prefix>_step (docs/performance.md, "The Python call")."""
    spec = build.spec
    controllers = []
    for c in build.controllers.values():
        d = definition(c)
        first = 3 if d.uses_table else 1  # gains[, table, k]
        inputs = [{"name": s["name"], "shape": s["shape"], "size": s["size"]} for s in c_signals(c)]
        controllers.append({"ctrl": c.name, "prefix": c_prefix(spec, c), "title": d.title,
                            "uses_table": d.uses_table, "inputs": inputs, "first": first,
                            "nargs": first + len(inputs),
                            "outputs": [{"name": o["name"], "shape": o["shape"]} for o in c_outputs(spec, c)]})
    return {"name": spec.name, "NAME": spec.name.upper(), "controllers": controllers}


def c_support_artefacts(build) -> list[Artefact]:
    """The C backend's support files: its Python loader (the static ``_cbackend.py`` and the
    robot's ``_build_info.py`` it reads), the static ``c/ahc_sincos.h``, the extension's source,
    ``c/Makefile``, ``c/CMakeLists.txt`` and the example ``c/main.c``."""
    name = build.spec.name
    sources, headers = c_source_names(build)
    make = {"name": name, "sources": sources, "headers": headers}
    return [
        Artefact("_build_info.py", "_build_info.py.jinja", {"name": name, "sources": repr(tuple(sources))}),
        Artefact("_cbackend.py", static="_cbackend.py"),
        Artefact(f"c/{SINCOS_HEADER}", static=f"c/{SINCOS_HEADER}"),
        Artefact(f"c/{PRODUCTS_HEADER}", static=f"c/{PRODUCTS_HEADER}"),
        Artefact(f"c/{FILE_HEADER}", static=f"c/{FILE_HEADER}"),
        Artefact(PYEXT_HEADER, static=PYEXT_HEADER),
        Artefact(f"pyext/{name}_pyext.c", "c/pyext.c.jinja", extension_context(build)),
        Artefact("c/Makefile", "c/Makefile.jinja", make),
        Artefact("c/CMakeLists.txt", "c/CMakeLists.txt.jinja", make),
        Artefact("c/main.c", "c/main.c.jinja", main_context(build)),
    ]


def c_support_files(build) -> dict[str, bytes]:
    """{path: bytes} of :func:`c_support_artefacts`."""
    return produce(c_support_artefacts(build))


__all__ = ["c_support_artefacts", "c_support_files", "c_source_names", "extension_context", "initial_state", "main_context"]
