"""The first C controller and `make` of generated packages: how long the compile takes (not a test).

    python benchmarks/bench_first_compile.py [--rounds 2] [--make] DIR [DIR ...]

DIR: generated package folders (``generated/<name>`` or any ``ahcgen build -o`` output),
e.g. one built by an older checkout beside one built by this one.  Per round, for every DIR
in turn (so that two builds alternate under the same load):

- ``first controller``: a fresh Python process with an empty $AHCGEN_CACHE loads the
  package and constructs ``LagrangeController(backend="c")`` (the compile of the library
  and the extension module, then the load), timed around the constructor;
- with ``--make``: ``make`` and ``make -j2`` of a fresh copy of ``DIR/c``.

Prints wall seconds and CPU seconds (user + system of the child processes: the compilers)
for each; CPU time depends much less than wall time on what else the machine runs.
"""
from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

from harness import alternate, checkout_env, load_line, parser

CONSTRUCT = r"""
import sys, time, resource, ahcgen
pkg = ahcgen.load(sys.argv[1])
t0 = time.perf_counter()
ctrl = pkg.LagrangeController(backend="c")
wall = time.perf_counter() - t0
r = resource.getrusage(resource.RUSAGE_CHILDREN)
print(wall, r.ru_utime + r.ru_stime)
"""


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def first_controller(pkg: Path) -> tuple[float, float]:
    with tempfile.TemporaryDirectory(prefix="ahcgen-bench-cache-") as cache:
        out = subprocess.run([sys.executable, "-c", CONSTRUCT, str(pkg)], env=checkout_env(AHCGEN_CACHE=cache),
                             capture_output=True, text=True, check=True)
        wall, cpu = map(float, out.stdout.split()[-2:])
        return wall, cpu


def make(pkg: Path, jobs: int) -> tuple[float, float]:
    with tempfile.TemporaryDirectory(prefix="ahcgen-bench-make-") as tmp:
        work = Path(tmp) / "c"
        shutil.copytree(pkg / "c", work)
        cpu0, t0 = _children_cpu(), time.perf_counter()
        subprocess.run(["make", "-s", f"-j{jobs}"], cwd=work, check=True, capture_output=True)
        return time.perf_counter() - t0, _children_cpu() - cpu0


def main() -> None:
    ap = parser(__doc__, first_line=True)
    ap.add_argument("dirs", nargs="+", type=Path)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--make", action="store_true", help="also time make and make -j2 of DIR/c")
    args = ap.parse_args()

    def measure(d: Path) -> list[tuple[str, float, float]]:
        rows = [("first controller:", *first_controller(d))]
        if args.make:
            rows += [(f"make -j{jobs}:        ", *make(d, jobs)) for jobs in (1, 2)]
        return rows

    def report(r: int, d: str, rows) -> None:
        for label, w, c in rows:
            print(f"round {r}  {d}  {label} {w:7.2f} s wall {c:7.2f} s CPU", flush=True)

    alternate(args.rounds, {str(d): partial(measure, d) for d in args.dirs}, report)
    print(load_line())


if __name__ == "__main__":
    main()
