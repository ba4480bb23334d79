"""Pinocchio's own C++ rnea and computeJointTorqueRegressor per call, for scale beside the
generated controllers' ns per tick (benchmarks/bench_ticks.py).  Not a test.

    python benchmarks/bench_pinocchio_cpp.py

Needs the `bench` extra (cmeel-eigen, for Eigen's headers; Pinocchio's headers and library
come with the `pin` wheel).  Compiles benchmarks/pinocchio_cpp/bench_pinocchio.cpp once
(about a minute: Pinocchio is heavy to compile) with -O2 -DNDEBUG and the Boost limits of
Pinocchio's CMake config, then runs it on each example."""
from __future__ import annotations

import hashlib
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

from harness import JOINT_SPACE as ROBOTS, ROOT

SRC = ROOT / "benchmarks" / "pinocchio_cpp" / "bench_pinocchio.cpp"
DEFINES = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
           "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12", "-DNDEBUG"]


def prefix() -> Path:
    return Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"


def compile_bench(cache: Path) -> Path:
    flags = ["-O2", "-std=c++17", *DEFINES]
    key = hashlib.sha256(SRC.read_bytes() + " ".join(flags).encode()).hexdigest()[:16]
    exe = cache / f"bench_pinocchio_{key}"
    if exe.exists():
        return exe
    p = prefix()
    cmd = ["g++", *flags, f"-I{p / 'include'}", f"-I{p / 'include' / 'eigen3'}", str(SRC), "-o", str(exe),
           f"-L{p / 'lib'}", "-lpinocchio_default", f"-Wl,-rpath,{p / 'lib'}"]
    print("compiling Pinocchio benchmark (about a minute)...", file=sys.stderr)
    subprocess.run(cmd, check=True)
    return exe


def model_text(spec) -> str:
    lines = [str(spec.n)]
    for j in spec.joints:
        i = j.inertia
        ic = np.asarray(i.inertia_com)
        vals = [*j.axis, *np.asarray(j.rotation).ravel(), *j.translation, i.mass, *i.com,
                ic[0, 0], ic[0, 1], ic[0, 2], ic[1, 1], ic[1, 2], ic[2, 2]]
        lines.append(("R " if j.kind == "revolute" else "P ") + " ".join(repr(float(v)) for v in vals))
    return "\n".join(lines) + "\n"


def main() -> None:
    from ahcgen.description.load import load_robot

    cache = Path.home() / ".cache" / "ahcgen"
    cache.mkdir(parents=True, exist_ok=True)
    exe = compile_bench(cache)
    print(f"{'robot':<10} {'n':>3} {'rnea [ns]':>10} {'regressor [ns]':>15}")
    for robot in ROBOTS:
        spec = load_robot(robot)
        with tempfile.NamedTemporaryFile("w", suffix=".txt") as f:
            f.write(model_text(spec))
            f.flush()
            out = subprocess.run([str(exe), f.name], check=True, capture_output=True, text=True).stdout
        vals = dict(line.split() for line in out.splitlines())
        print(f"{spec.name:<10} {spec.n:>3} {float(vals['rnea_ns']):>10.0f} {float(vals['regressor_ns']):>15.0f}")


if __name__ == "__main__":
    main()
