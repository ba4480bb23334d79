"""What the benchmark scripts share: this checkout's ahcgen first on the path, the examples,
one jinja environment for the C drivers, the controllers' C step calls, the argument parser,
the machine's description, alternating rounds of variants and the timing helpers.

    import harness                      # (benchmarks/ is the script's folder: on sys.path)
    ap = harness.parser(__doc__)        # argparse with the docstring as its description
    print(*harness.machine(), sep="\\n")  # CPU model, cores, caches, load average
    harness.alternate(2, {"old": a, "new": b})   # a, b, a, b: both under the same load
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import timeit
from pathlib import Path
from typing import Callable

import jinja2

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))  # this checkout's ahcgen, not an installed copy

#: the robots the benchmarks time, by name
EXAMPLES = {"planar3": ROOT / "examples" / "planar3.yaml", "scara4": ROOT / "examples" / "scara4.yaml",
            "ur6": ROOT / "examples" / "ur6" / "ur6.yaml", "panda": ROOT / "examples" / "panda" / "panda.yaml",
            "ur6_plane": ROOT / "examples" / "ur6" / "ur6_plane.yaml", "chain7": ROOT / "benchmarks" / "chain7.yaml",
            "chain12": ROOT / "benchmarks" / "chain12.yaml"}
#: the explicit-Omega robots of the derivation-time and Pinocchio comparisons
JOINT_SPACE = [EXAMPLES[name] for name in ("planar3", "scara4", "ur6", "chain7")]


def parser(doc: str | None, first_line: bool = False) -> argparse.ArgumentParser:
    """An ArgumentParser described by a script's docstring (its first line only, if asked)."""
    if first_line and doc:
        return argparse.ArgumentParser(description=doc.splitlines()[0])
    return argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)


def checkout_env(**extra: str) -> dict:
    """os.environ with ROOT first on PYTHONPATH (a child process runs this checkout's ahcgen)."""
    paths = [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(paths), **extra)


# ---- rendering the C drivers -------------------------------------------------------------------

def jinja_env() -> jinja2.Environment:
    """The one environment of the benchmarks' C templates (strict, as the generator's)."""
    return jinja2.Environment(undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                              keep_trailing_newline=True)


def render(template: str | Path, **context) -> str:
    """A template (a file, or the template's text) rendered with ``context``."""
    text = template.read_text() if isinstance(template, Path) else template
    return jinja_env().from_string(text).render(**context)


def step_cases(b, table: str = "table") -> tuple[list[dict], list[dict]]:
    """(arrays, controllers) for a C driver calling every controller's step of the build
    ``b`` with its initial state: ``arrays`` the state's C arrays (``<key>0``), ``controllers``
    each controller's prefix and argument list (the registry's estimate argument -- theta or
    m_hat -- as ``estimate``, the table as ``table``)."""
    from ahcgen.codegen.c_files import initial_state
    from ahcgen.codegen.controllers import c_context
    from ahcgen.controllers import BY_NAME

    st = initial_state(b)
    arrays = [{"name": f"{k}0", "size": len(v), "init": ", ".join(repr(float(x)) for x in v)}
              for k, v in st.items()]
    controllers = []
    for c in b.controllers.values():
        ctx = c_context(b.spec, c, b.force)
        entry = BY_NAME[c.name]
        est = entry.estimate
        call = [{"table": table, "k": "k", "q": "q", est: "estimate"}.get(s["name"], f"{s['name']}0")
                for s in ctx["step_args"]]
        controllers.append({"ctrl": c.name, "prefix": ctx["prefix"], "PREFIX": ctx["PREFIX"], "call": call,
                            "estimate_init": f"{est}0", "uses_table": entry.uses_table})
    return arrays, controllers


# ---- the machine and the timing -----------------------------------------------------------------

def machine() -> list[str]:
    """The machine, one fact a line: lscpu's CPU model, cores and caches, and the load average."""
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout if _has("lscpu") else ""
    keep = ("Model name", "CPU(s)", "Thread(s) per core", "L1d cache", "L2 cache", "L3 cache", "Hypervisor vendor")
    info = {k.strip(): v.strip() for k, _, v in (line.partition(":") for line in out.splitlines())}
    return [f"{k}: {info[k]}" for k in keep if k in info] + [load_line()]


def load_line() -> str:
    return "load average: " + " ".join(f"{x:.1f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores"


def _has(command: str) -> bool:
    from shutil import which

    return which(command) is not None


def median_us(fn: Callable[[], object], runs: int, budget: float = 0.2) -> float:
    """Median microseconds per call of ``fn`` over ``runs`` repetitions of about ``budget`` s."""
    fn()
    number = max(1, int(budget / max(timeit.timeit(fn, number=3) / 3, 1e-9)))
    return statistics.median(timeit.repeat(fn, number=number, repeat=runs)) / number * 1e6


def alternate(rounds: int, variants: dict[str, Callable[[], object]],
              report: Callable[[int, str, object], None] | None = None) -> dict[str, list]:
    """Run the variants in turn, ``rounds`` times (A, B, A, B: each round under the same load),
    ``report(round, name, result)`` after each run; name -> the results of its rounds."""
    results: dict[str, list] = {name: [] for name in variants}
    for r in range(rounds):
        for name, run in variants.items():
            results[name].append(run())
            if report is not None:
                report(r, name, results[name][-1])
    return results
