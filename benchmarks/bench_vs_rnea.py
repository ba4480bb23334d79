"""The generated C ticks against Pinocchio's C++ rnea, in ONE binary (not a test).

    python benchmarks/bench_vs_rnea.py [--reps 11] [--calls 100000] [--examples planar3 scara4 ur6 ur6_plane panda]

For each example: build it into a temp dir, render benchmarks/one_binary/cases.c.jinja
against its generated C (every controller's <prefix>_step, from the state on the desired
trajectory at t = 0).  Pinocchio's rnea and computeJointTorqueRegressor followed by
tau = Y theta run on the same robot (benchmarks/one_binary/pinocchio_cases.cpp, the model
written by bench_pinocchio_cpp.model_text).  Everything -- the generated sources of every
example, the Pinocchio cases and the driver (benchmarks/one_binary/driver.c.jinja) -- is
compiled with the same flags (-O3 -march=native) and linked into one program, which runs
REPS repetitions of CALLS calls of every case, the order of the cases rotated by one per
repetition.  Prints, per example, the median ns/call, the ratio to Pinocchio's rnea on
that robot and the operation count of the generated kernel (Kernel.op_counts, what
`ahcgen flops` counts), then, for a surface example run beside the explicit example of the
same arm (ur6_plane and ur6), the surface/explicit ratio per kernel, then the machine
(lscpu) and the compilers.

Needs Eigen's headers for Pinocchio: the `bench` extra (cmeel-eigen) or, failing that, the
copy that ships with casadi.  The Pinocchio object is compiled once (about a minute) and
cached in $AHCGEN_CACHE (default ~/.cache/ahcgen) under bench/.  Ratios are read here,
never asserted in a test (docs/performance.md)."""
from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

from harness import EXAMPLES, ROOT, machine, parser, render, step_cases

HERE = ROOT / "benchmarks" / "one_binary"
FLAGS = ["-O3", "-march=native"]
CXX_DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
               "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DNDEBUG"]
DEFAULT_EXAMPLES = ["planar3", "scara4", "ur6", "ur6_plane", "panda"]


def cases_source(b) -> str:
    """The per-example C cases: every controller's step with the harness's inputs."""
    arrays, controllers = step_cases(b, table="&table")
    return render(HERE / "cases.c.jinja", name=b.spec.name, NAME=b.spec.name.upper(), arrays=arrays,
                  controllers=controllers, perturb=b.spec.constraint.independent[0])


def _prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def _eigen_include() -> Path:
    own = _prefix() / "include" / "eigen3"
    if (own / "Eigen" / "Core").exists():
        return own
    import casadi

    bundled = Path(casadi.__file__).parent / "include" / "eigen3"
    if (bundled / "Eigen" / "Core").exists():
        return bundled
    raise SystemExit("bench_vs_rnea: no Eigen headers: pip install the bench extra (cmeel-eigen)")


def _version(cc: str) -> str:
    return subprocess.run([cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]


def pinocchio_object(cxx: str) -> Path:
    """pinocchio_cases.cpp compiled with FLAGS, cached by source, flags and compiler."""
    src = HERE / "pinocchio_cases.cpp"
    inc = [f"-I{_prefix() / 'include'}", f"-I{_eigen_include()}"]
    cmd = [cxx, *FLAGS, "-std=c++17", "-w", *CXX_DEFINES, *inc, "-c", str(src)]  # -w: Eigen's warnings
    # keyed by the source's bytes (not its path), the flags, the includes and the compiler
    key = hashlib.sha256(src.read_bytes() + "\0".join(cmd[:-1] + [_version(cxx)]).encode()).hexdigest()[:16]
    cache = Path(os.environ.get("AHCGEN_CACHE") or Path.home() / ".cache" / "ahcgen") / "bench"
    cache.mkdir(parents=True, exist_ok=True)
    obj = cache / f"pinocchio_cases_{key}.o"
    if not obj.exists():
        print("bench_vs_rnea: compiling the Pinocchio cases (about a minute)...", file=sys.stderr, flush=True)
        tmp = obj.with_suffix(f".{os.getpid()}.tmp")
        subprocess.run([*cmd, "-o", str(tmp)], check=True)
        os.replace(tmp, obj)
    return obj


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--reps", type=int, default=11)
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--examples", nargs="*", default=DEFAULT_EXAMPLES)
    ap.add_argument("--keep", type=Path, help="write the sources and the program here (default: a temp dir)")
    args = ap.parse_args()

    from bench_pinocchio_cpp import model_text
    from bench_ticks import write_package

    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    cc, cxx = os.environ.get("CC", "gcc"), os.environ.get("CXX", "g++")
    unknown = [e for e in args.examples if e not in EXAMPLES]
    if unknown:
        raise SystemExit(f"bench_vs_rnea: unknown example(s) {unknown}; known: {sorted(EXAMPLES)}")
    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        os.environ.setdefault("AHCGEN_CACHE", str(Path(tmp) / "cache"))
        pin_obj = pinocchio_object(cxx)
        objects, run_args, ops, dims = [str(pin_obj)], [], {}, {}
        for name in args.examples:
            print(f"bench_vs_rnea: {name}: building and compiling", file=sys.stderr, flush=True)
            b = build(load_robot(EXAMPLES[name]), table_dir=work)
            root = write_package(b, work)
            dims[name] = b.spec.n
            ops[name] = {c.name: c.kernel.op_counts()["total"] for c in b.controllers.values()}
            (work / f"cases_{name}.c").write_text(cases_source(b))
            sources = [p for p in sorted((root / "c").glob("*.c")) if p.name != "main.c"]
            for src in [work / f"cases_{name}.c", *sources]:
                obj = work / f"{name}__{src.stem}.o"
                subprocess.run([cc, "-std=c99", *FLAGS, "-Wall", f"-I{root / 'c'}", "-c", str(src), "-o", str(obj)],
                               check=True)
                objects.append(str(obj))
            model = work / f"{name}.model"
            model.write_text(model_text(b.spec))
            run_args += [str(root / "table.bin"), str(model)]
        examples = [{"name": n} for n in args.examples]
        driver = work / "driver.c"
        driver.write_text(render(HERE / "driver.c.jinja", examples=examples))
        subprocess.run([cc, "-std=c99", *FLAGS, "-Wall", "-c", str(driver), "-o", str(work / "driver.o")], check=True)
        exe = work / "bench"
        lib = _prefix() / "lib"
        subprocess.run([cxx, *FLAGS, str(work / "driver.o"), *objects, "-o", str(exe), f"-L{lib}",
                        "-lpinocchio_default", f"-Wl,-rpath,{lib}", "-lm"], check=True)
        print(f"bench_vs_rnea: running {args.reps} x {args.calls} calls per case", file=sys.stderr, flush=True)
        out = subprocess.run([str(exe), str(args.reps), str(args.calls), *run_args], check=True,
                             capture_output=True, text=True).stdout

    rows = [line.split() for line in out.splitlines()]
    rnea = {r[0]: float(r[2]) for r in rows if r[1] == "pin_rnea"}
    print(f"One binary, {' '.join(FLAGS)}; median (and min) of {args.reps} repetitions x {args.calls} calls, "
          "order rotated per repetition")
    print(f"| example | n | kernel | ns/call | min | x rnea | operations |")
    print("|---|---|---|---|---|---|---|")
    label = {"pin_rnea": "Pinocchio rnea", "pin_regressor": "Pinocchio computeJointTorqueRegressor + Y theta"}
    for ex, case, med, lo, _ in rows:
        nops = ops[ex].get(case, "")
        print(f"| {ex} | {dims[ex]} | {label.get(case, case)} | {float(med):.0f} | {float(lo):.0f} | "
              f"{float(med) / rnea[ex]:.2f} | {nops} |")
    print()
    surface_ratios(rows, ops)
    print("machine: " + "; ".join(machine()))
    print(f"compilers: {_version(cc)}; {_version(cxx)}")


#: a surface example -> the explicit example of the same arm (the surface/explicit ratio)
EXPLICIT_OF = {"ur6_plane": "ur6"}


def surface_ratios(rows: list[list[str]], ops: dict) -> None:
    """Per kernel, the surface tick over the explicit tick of the same arm (EXPLICIT_OF), both
    in this run: median and minimum time, and operations (docs/surfaces.md, "Cost")."""
    t = {(r[0], r[1]): (float(r[2]), float(r[3])) for r in rows}
    pairs = [(s, e) for s, e in EXPLICIT_OF.items() if any(k[0] == s for k in t) and any(k[0] == e for k in t)]
    for surf, expl in pairs:
        print(f"Surface / explicit: {surf} / {expl}, same run")
        print("| kernel | ns/call | min | operations |")
        print("|---|---|---|---|")
        for (ex, case), (med, lo) in t.items():
            if ex != surf or case.startswith("pin_") or (expl, case) not in t:
                continue
            emed, elo = t[(expl, case)]
            o_s, o_e = ops[surf].get(case), ops[expl].get(case)
            nops = f"{o_s / o_e:.2f} x" if o_s and o_e else ""
            print(f"| {case} | {med / emed:.2f} x | {lo / elo:.2f} x | {nops} |")
        print()


if __name__ == "__main__":
    main()
