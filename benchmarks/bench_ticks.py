"""Time per control tick of the generated controllers (not a test).

    python benchmarks/bench_ticks.py [--ticks 100000] [--runs 7] [--examples ur6 panda ...]

For each example: build into a temp dir; render benchmarks/c_harness/harness.c.jinja
against the generated C, compile it with ``gcc -std=c99 -O2`` (no -march=native, so the
numbers are reproducible across machines of one architecture) and run it: each
controller's step TICKS times per run, median ns/tick over RUNS runs.  Then the Python
backend (and the C backend through ctypes) in µs/tick, median of RUNS timeit runs, and,
for scale, Pinocchio's Python ``pin.rnea`` and ``pin.computeJointTorqueRegressor`` on the
same robot (ahcgen.description.pinocchio_model.to_pinocchio).  Prints one table, then the
C ns/tick of the three controllers side by side, one column per example (by default ur6,
the 6-joint arm with an explicit constraint, and the Panda, 7 joints on a surface)."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from harness import EXAMPLES, ROOT, median_us, parser, render, step_cases

from ahcgen.controllers import BY_NAME  # noqa: E402  (after harness put this checkout first)

HARNESS = ROOT / "benchmarks" / "c_harness" / "harness.c.jinja"

#: the adaptive controllers timed, by the registry's names and classes
CLASSES = {name: BY_NAME[name].class_name for name in ("lagrange", "table", "newton_euler")}
CFLAGS = ["-std=c99", "-O2"]


def harness_source(b) -> str:
    arrays, controllers = step_cases(b, table="table")
    return render(HARNESS, name=b.spec.name, NAME=b.spec.name.upper(), arrays=arrays, controllers=controllers,
                  perturb=b.spec.constraint.independent[0])


def write_package(b, out: Path) -> Path:
    from ahcgen.build import write_build

    write_build(b, out / b.spec.name)  # table.bin moved into place, not read into memory
    return out / b.spec.name


def time_c(b, root: Path, work: Path, ticks: int, runs: int) -> dict[str, float]:
    src = work / f"harness_{b.spec.name}.c"
    src.write_text(harness_source(b))
    exe = work / f"harness_{b.spec.name}"
    sources = [str(p) for p in sorted((root / "c").glob("*.c")) if p.name != "main.c"]
    subprocess.run([os.environ.get("CC", "gcc"), *CFLAGS, "-Wall", "-Wextra", f"-I{root / 'c'}", str(src),
                    *sources, "-o", str(exe), "-lm"], check=True)
    out = subprocess.run([str(exe), str(root / "table.bin"), str(ticks), str(runs)], check=True,
                         capture_output=True, text=True).stdout
    return {line.split()[0]: float(line.split()[1]) for line in out.splitlines()}


def time_python(pkg, b, runs: int) -> dict[str, dict[str, float]]:
    from ahcgen.codegen.c_files import initial_state

    st = initial_state(b)
    n = b.spec.n
    out = {}
    for ctrl, cls_name in CLASSES.items():
        cls = getattr(pkg, cls_name)
        d = BY_NAME[ctrl]
        if d.uses_table:
            args = (0, st["q"], st["dq"], st["lam"], st["theta"])
        else:
            est = st["m_hat"].reshape(n, -1) if d.estimate_is_matrix else st["theta"]
            args = (st["q"], st["dq"], st["lam"], st["q2d"], st["dq2d"], st["ddq2d"], st["lam_d"], est)
        out[ctrl] = {}
        for backend in ("python", "c"):
            c = cls(backend=backend)
            out[ctrl][backend] = median_us(lambda: c.step(*args), runs)
    return out


def time_pinocchio(b, runs: int) -> dict[str, float]:
    import pinocchio as pin

    from ahcgen.codegen.c_files import initial_state
    from ahcgen.description.pinocchio_model import to_pinocchio

    model = to_pinocchio(b.spec)
    data = model.createData()
    st = initial_state(b)
    q, v, a = st["q"], st["dq"], np.full(b.spec.n, 0.1)
    return {"rnea": median_us(lambda: pin.rnea(model, data, q, v, a), runs),
            "regressor": median_us(lambda: pin.computeJointTorqueRegressor(model, data, q, v, a), runs)}


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--ticks", type=int, default=100_000)
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--examples", nargs="*", default=["ur6", "panda"], choices=list(EXAMPLES))
    args = ap.parse_args()

    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    rows, pins = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ.setdefault("AHCGEN_CACHE", str(tmp / "cache"))
        for name in args.examples:
            print(f"bench_ticks: {name}: building and compiling", file=sys.stderr, flush=True)
            b = build(load_robot(EXAMPLES[name]), table_dir=tmp)
            root = write_package(b, tmp)
            c_ns = time_c(b, root, tmp, args.ticks, args.runs)
            py = time_python(load(root), b, args.runs)
            pins[name] = time_pinocchio(b, args.runs)
            for ctrl in CLASSES:
                rows.append((name, b.spec.n, ctrl, c_ns[ctrl], py[ctrl]["c"], py[ctrl]["python"]))

    print(f"C: gcc {' '.join(CFLAGS)}, {args.ticks} ticks/run, median of {args.runs} runs; "
          f"Python: timeit, median of {args.runs}")
    print(f"{'example':<8} {'n':>2} {'controller':<13} {'C ns/tick':>10} {'ctypes us/tick':>15} "
          f"{'Python us/tick':>15} {'Python/C':>9}")
    for name, n, ctrl, c, ct, p in rows:
        print(f"{name:<8} {n:>2} {ctrl:<13} {c:>10.1f} {ct:>15.2f} {p:>15.1f} {p * 1e3 / c:>9.0f}")
    print()
    names = list(dict.fromkeys(r[0] for r in rows))
    c_ns = {(r[0], r[2]): r[3] for r in rows}
    dims = {r[0]: r[1] for r in rows}
    print("C ns/tick side by side (" + ", ".join(f"{nm}: n = {dims[nm]}" for nm in names) + ")")
    print(f"{'controller':<13}" + "".join(f" {nm:>10}" for nm in names))
    for ctrl in CLASSES:
        print(f"{ctrl:<13}" + "".join(f" {c_ns[(nm, ctrl)]:>10.1f}" for nm in names))
    print()
    print(f"{'example':<8} {'pin.rnea us':>12} {'pin.computeJointTorqueRegressor us':>36}")
    for name, t in pins.items():
        print(f"{name:<8} {t['rnea']:>12.2f} {t['regressor']:>36.2f}")


if __name__ == "__main__":
    main()
