"""robot.yaml ``gains``: the shared gains, ``auto`` and per-controller sections
(docs/gains.md), and the forms a gain may take (a scalar, a positive diagonal, a symmetric
positive definite matrix).  Controller names are checked against the registry by the build
(ahcgen/gains/resolve.py)."""
from __future__ import annotations

import numpy as np

from ahcgen.description.bounds import GAIN_NAMES, MAX_BANDWIDTH, MAX_GAIN, MIN_BANDWIDTH, MIN_GAIN, TOLERANCE
from ahcgen.description.reader import Reader, join
from ahcgen.description.schema import AutoGains, Gains, freeze_mat


def read_gains(r: Reader, value, m: int, n_dep: int) -> Gains:
    """gains: the shared keys, ``auto`` (or the string ``auto``) and per-controller
    sections ``<controller>: {...}``."""
    if value == "auto":
        return Gains(auto=AutoGains())
    if isinstance(value, dict):
        sections = {k: v for k, v in value.items() if isinstance(k, str) and k not in GAIN_NAMES
                    and k != "auto" and isinstance(v, dict)}
        shared = {k: v for k, v in value.items() if k not in sections}
    else:
        sections, shared = {}, value
    g = r.mapping(shared, "gains", optional=(*GAIN_NAMES, "auto", "structure"))
    out = read_gain_values(r, g, "gains", m, n_dep)
    auto = read_auto_gains(r, g["auto"]) if "auto" in g else None
    per = tuple((name, tuple(read_gain_values(r, r.mapping(sec, join("gains", name), optional=GAIN_NAMES),
                                              join("gains", name), m, n_dep).items()))
                for name, sec in sorted(sections.items()))
    structure = read_gain_structure(r, g, out)  # docs/performance.md, "Gain structure"
    return Gains(**out, given=tuple(k for k in GAIN_NAMES if k in out), auto=auto, per_controller=per,
                 structure=structure)


def read_gain_values(r: Reader, g: dict, key: str, m: int, n_dep: int) -> dict:
    out = {}
    for k in ("kr", "sigma", "rho"):
        if k in g:
            out[k] = r.number(g[k], join(key, k), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
    for k, size in (("Kv", m), ("Kp", m), ("Kf", n_dep)):
        if k in g:
            out[k] = read_gain_matrix(r, g[k], join(key, k), size)
    if "Gamma" in g:
        out["Gamma"] = read_gamma(r, g["Gamma"], join(key, "Gamma"))
    return out


def read_auto_gains(r: Reader, value) -> AutoGains:
    """gains.auto: ``{bandwidth: rad/s}`` (or ``{}`` / ``true`` for the default)."""
    key = "gains.auto"
    if value is True:
        return AutoGains()
    a = r.mapping(value if value is not None else {}, key, optional=("bandwidth",))
    if "bandwidth" not in a:
        return AutoGains()
    return AutoGains(bandwidth=r.number(a["bandwidth"], join(key, "bandwidth"), positive=True,
                                        limit=MAX_BANDWIDTH, minimum=MIN_BANDWIDTH, unit=" rad/s"))


def read_gain_structure(r: Reader, g, out) -> str:
    """gains.structure: "diagonal" (Kv, Kp, Kf fixed diagonal at build time) or "full";
    when absent, "full" if robot.yaml writes one of them as a matrix (docs/performance.md)."""
    written_full = [k for k in ("Kv", "Kp", "Kf") if isinstance(out.get(k), tuple) and out[k]
                    and isinstance(out[k][0], tuple)]
    if "structure" not in g:
        return "full" if written_full else "diagonal"
    value = g["structure"]
    if value not in ("diagonal", "full"):
        r.fail("gains.structure", f"expected 'diagonal' or 'full', got {value!r}")
    if value == "diagonal" and written_full:
        r.fail("gains.structure", f"'diagonal', but gains.{written_full[0]} is a full matrix")
    return value


def read_positive_diagonal(r: Reader, value, key: str, size: int) -> tuple[float, ...]:
    """A positive scalar (that for every entry) or a list of ``size`` positive numbers."""
    if not isinstance(value, list):
        return (r.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN),) * size
    items = r.sequence(value, key)
    if len(items) != size:
        r.fail(key, f"expected {size} entries (one per dependent joint), got {len(items)}")
    return tuple(r.number(x, join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                 for i, x in enumerate(items))


def read_gain_matrix(r: Reader, value, key: str, size: int):
    """Scalar > 0, a positive diagonal of length ``size``, or a symmetric positive
    definite size x size matrix; kept in the form written."""
    if not isinstance(value, list):
        return r.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
    if not value or not isinstance(value[0], list):
        items = r.sequence(value, key)
        if len(items) != size:
            r.fail(key, f"expected {size} diagonal entries, got {len(items)}")
        return tuple(r.number(x, join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                     for i, x in enumerate(items))
    return read_spd_matrix(r, value, key, size)


def read_spd_matrix(r: Reader, value: list, key: str, size: int) -> tuple[tuple[float, ...], ...]:
    if len(value) != size:
        r.fail(key, f"expected a {size}x{size} matrix, got {len(value)} rows")
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != size:
            r.fail(join(key, i), f"expected a row of {size} numbers")
        rows.append([r.number(x, f"{join(key, i)}[{j}]", limit=MAX_GAIN) for j, x in enumerate(row)])
    a = np.array(rows)
    scale = max(1.0, float(np.abs(a).max()))
    if not np.allclose(a, a.T, rtol=0.0, atol=TOLERANCE * scale):
        r.fail(key, "matrix is not symmetric")
    if np.linalg.eigvalsh(0.5 * (a + a.T))[0] <= 0:
        r.fail(key, "matrix is not positive definite")
    return freeze_mat(a)


def read_gamma(r: Reader, value, key: str):
    """Adaptation gain: scalar > 0 or a list of positives (its length depends on the
    parameter count, which is known only at build time: ahcgen/derivation.py)."""
    if not isinstance(value, list):
        return r.number(value, key, positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
    items = r.sequence(value, key)
    return tuple(r.number(x, join(key, i), positive=True, limit=MAX_GAIN, minimum=MIN_GAIN)
                 for i, x in enumerate(items))


__all__ = ["read_gains", "read_gain_values", "read_auto_gains", "read_gain_structure",
           "read_positive_diagonal", "read_gain_matrix", "read_spd_matrix", "read_gamma"]
