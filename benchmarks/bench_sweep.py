"""Throughput of `ahcgen sweep` (docs/sweep.md, "Throughput"): a campaign on a LocalCluster
of 1 worker and of 2 workers, against the same runs done bare, one after the other in
this process (``simulate()`` in a loop, no Dask, no Parquet).  Not a test.

    python benchmarks/bench_sweep.py [--runs 16] [--duration 1.0] [--robot examples/planar3.yaml]

Prints, per setting, the wall time of the runs (from submission to the last row; the
start-up, once per campaign, is printed apart: the cluster, the workers' imports and the
package loaded in each), runs per second, the CPU time
the runs took (the workers' processes over each run, plus the driver's and the
LocalCluster scheduler's: on a machine shared with other work, the number that load does
not change), and
    speed-up   = throughput with 2 workers / with 1 worker      (goal >= 1.7 on 2 cores)
    overhead   = wall per run with 1 worker / bare wall per run - 1   (goal <= 10 %)
"""
from __future__ import annotations

import os
import sys
import tempfile
import time

from harness import ROOT, alternate, checkout_env, load_line, parser

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    ap = parser(__doc__, first_line=True)
    ap.add_argument("--robot", default=str(ROOT / "examples" / "planar3.yaml"))
    ap.add_argument("--controller", default="lagrange")
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--rounds", type=int, default=1, help="alternating rounds of bare / 1 worker / 2 workers")
    ap.add_argument("--cli", type=int, default=3, help="also time this many `ahcgen simulate` processes (a shell loop)")
    args = ap.parse_args()

    from ahcgen.commands.sweep import set_up_campaign
    from ahcgen.simulate.run import simulate
    from ahcgen.simulate.setup import prepare
    from ahcgen.sweep import store
    from ahcgen.sweep.engine import client_for, run_points
    from ahcgen.sweep.runner import load_shipped, options_for, ship

    varies = ("param-scale=0.5:1.5", "initial-error=0:0.1")
    campaign, plan, (spec, base, sets) = set_up_campaign(args.robot, args.controller, "rigid", None, "python",
                                                         "algebraic", args.duration, varies, (), "lhs", args.runs,
                                                         None, 1)
    _, pkg, directory = prepare(args.robot)
    shipped = ship(spec, directory, base, sets)
    points = [{"run": i, "seed": plan["seed"][i], **{k: v[i] for k, v in plan["columns"].items()}}
              for i in range(plan["count"])]

    def bare() -> tuple[float, float]:
        t0, c0 = time.perf_counter(), time.process_time()
        for p in points:
            opts, _ = options_for(shipped, {k: v for k, v in p.items() if k not in ("run", "seed")}, p["seed"])
            simulate(spec, pkg, opts, progress=False)
        return time.perf_counter() - t0, time.process_time() - c0

    def swept(workers: int) -> tuple[float, float, float]:
        t0 = time.perf_counter()
        with client_for(None, workers) as client, tempfile.TemporaryDirectory() as tmp:
            # start-up, once per campaign: the worker processes, their imports (numpy, Pinocchio,
            # sympy for the robot description) and the package written and imported
            client.run(lambda s: load_shipped(s) and None, shipped)
            started = time.perf_counter() - t0
            writer = store.RowWriter(tmp)
            rows = []
            t1, c1 = time.perf_counter(), time.process_time()
            run_points(client, shipped, points, lambda r: (rows.append(r), writer.add(r)))
            writer.close()
            # CPU: the runs' in their workers, plus this process (the driver and the LocalCluster's scheduler)
            cpu = sum(r["cpu_seconds"] for r in rows) + time.process_time() - c1
            return time.perf_counter() - t1, started, cpu

    print(f"{spec.name}, {args.controller}, {args.runs} runs of {args.duration:g} s; {load_line()}")

    def report(_round: int, name, run) -> None:
        if name == "bare":
            wall, cpu = run
            print(f"  bare loop        {wall:8.2f} s  ({args.runs / wall:.3f} runs/s; CPU {cpu:.2f} s)")
        else:
            wall, started, cpu = run
            print(f"  sweep, {name} worker{'s' if name > 1 else ' '} {wall:8.2f} s  ({args.runs / wall:.3f} runs/s; "
                  f"CPU {cpu:.2f} s; start-up {started:.2f} s)")

    runs = alternate(args.rounds, {"bare": bare, 1: lambda: swept(1), 2: lambda: swept(2)}, report)
    results = {k: [r[0] for r in v] for k, v in runs.items()}
    cpus = {k: [r[-1] for r in v] for k, v in runs.items()}
    if args.cli:
        import subprocess

        env = checkout_env()
        t0 = time.perf_counter()
        for p in points[:args.cli]:
            subprocess.run([sys.executable, "-m", "ahcgen.cli", "simulate", args.robot, "--controller", args.controller,
                            "--duration", repr(args.duration), "--param-scale", repr(p["param-scale"]),
                            "--initial-error", repr(p["initial-error"]), "--json"], env=env, check=True,
                           capture_output=True)
        cli = (time.perf_counter() - t0) / args.cli
        print(f"  `ahcgen simulate` processes: {cli:.2f} s per run ({args.cli} runs; a shell loop)")
    b, one, two = (min(results[k]) for k in ("bare", 1, 2))
    print(f"speed-up 2 workers / 1 worker: {one / two:.2f} x   (goal >= 1.7)")
    print(f"overhead per run, 1 worker vs bare: {100 * (one / b - 1):+.1f} %   (goal <= 10 %)")
    print(f"CPU per run: bare {min(cpus['bare']) / args.runs:.3f} s, 1 worker {min(cpus[1]) / args.runs:.3f} s "
          f"({100 * (min(cpus[1]) / min(cpus['bare']) - 1):+.1f} %), 2 workers {min(cpus[2]) / args.runs:.3f} s "
          f"({100 * (min(cpus[2]) / min(cpus['bare']) - 1):+.1f} %)")
    print(f"wall per run: bare {b / args.runs:.3f} s, 1 worker {one / args.runs:.3f} s, 2 workers {two / args.runs:.3f} s")
    print(f"load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
