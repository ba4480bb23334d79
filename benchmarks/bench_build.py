"""Wall time of `ahcgen build` per example and for a 7-joint chain (not a test).

    python benchmarks/bench_build.py [--repeat N]

Each build runs in a fresh process (`ahcgen build -q -o <tmp>`), so imports and caches
count as a user sees them; the best of N runs is reported."""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ROBOTS = [ROOT / "examples" / "planar3.yaml", ROOT / "examples" / "scara4.yaml",
          ROOT / "examples" / "ur6" / "ur6.yaml", ROOT / "benchmarks" / "chain7.yaml"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'robot':<10} {'best [s]':>9} {'runs':>5}")
    for robot in ROBOTS:
        times = []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as out:
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "ahcgen.cli", "build", "-q", str(robot), "-o", out],
                               check=True)
                times.append(time.perf_counter() - t0)
        print(f"{robot.stem:<10} {min(times):>9.2f} {len(times):>5}")


if __name__ == "__main__":
    main()
