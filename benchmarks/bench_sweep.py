"""Throughput of `ahcgen sweep` (docs/sweep.md, "Throughput"): a campaign on a LocalCluster
of 1 worker and of 2 workers, against the same runs done bare, one after the other in
this process (``simulate()`` in a loop, no Dask, no Parquet).  Not a test.

    python benchmarks/bench_sweep.py [--runs 16] [--duration 1.0] [--robot examples/planar3.yaml]

Prints, per setting, the wall time of the runs (from submission to the last row, the
cluster already started; its start-up is printed apart), runs per second, and
    speed-up   = throughput with 2 workers / with 1 worker      (goal >= 1.7 on 2 cores)
    overhead   = wall per run with 1 worker / bare wall per run - 1   (goal <= 10 %)
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default=str(ROOT / "examples" / "planar3.yaml"))
    ap.add_argument("--controller", default="lagrange")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--rounds", type=int, default=1, help="alternating rounds of bare / 1 worker / 2 workers")
    args = ap.parse_args()

    from ahcgen.commands.sweep import set_up_campaign
    from ahcgen.simulate.run import simulate
    from ahcgen.simulate.setup import prepare
    from ahcgen.sweep import store
    from ahcgen.sweep.engine import client_for, run_points
    from ahcgen.sweep.runner import options_for, ship

    varies = ("param-scale=0.5:1.5", "initial-error=0:0.1")
    campaign, plan, (spec, base, sets) = set_up_campaign(args.robot, args.controller, "rigid", None, "python",
                                                         "algebraic", args.duration, varies, (), "lhs", args.runs,
                                                         None, 1)
    _, pkg, directory = prepare(args.robot)
    shipped = ship(spec, directory, base, sets)
    points = [{"run": i, "seed": plan["seed"][i], **{k: v[i] for k, v in plan["columns"].items()}}
              for i in range(plan["count"])]

    def bare() -> float:
        t0 = time.perf_counter()
        for p in points:
            opts, _ = options_for(shipped, {k: v for k, v in p.items() if k not in ("run", "seed")}, p["seed"])
            simulate(spec, pkg, opts, progress=False)
        return time.perf_counter() - t0

    def swept(workers: int) -> tuple[float, float]:
        t0 = time.perf_counter()
        with client_for(None, workers) as client, tempfile.TemporaryDirectory() as tmp:
            started = time.perf_counter() - t0
            writer = store.RowWriter(tmp)
            t1 = time.perf_counter()
            run_points(client, shipped, points, writer.add)
            writer.close()
            return time.perf_counter() - t1, started

    load = os.getloadavg()[0]
    print(f"{spec.name}, {args.controller}, {args.runs} runs of {args.duration:g} s; {os.cpu_count()} cores; "
          f"load average {load:.2f}")
    results = {"bare": [], 1: [], 2: []}
    for _ in range(args.rounds):
        results["bare"].append(bare())
        print(f"  bare loop        {results['bare'][-1]:8.2f} s  ({args.runs / results['bare'][-1]:.3f} runs/s)")
        for w in (1, 2):
            wall, started = swept(w)
            results[w].append(wall)
            print(f"  sweep, {w} worker{'s' if w > 1 else ' '} {wall:8.2f} s  ({args.runs / wall:.3f} runs/s; "
                  f"cluster start {started:.2f} s)")
    b, one, two = (min(results[k]) for k in ("bare", 1, 2))
    print(f"speed-up 2 workers / 1 worker: {one / two:.2f} x   (goal >= 1.7)")
    print(f"overhead per run, 1 worker vs bare: {100 * (one / b - 1):+.1f} %   (goal <= 10 %)")
    print(f"load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
