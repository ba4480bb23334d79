"""Size and evaluation time of the off-line tables (3.11)-(3.13) per example (not a test).

    python benchmarks/bench_table_size.py [--repeat N]

For each robot: the doubles per row, the bytes per second of trajectory at its own dt, the
size of a 10 s, 1 kHz table (whatever the robot.yaml says), and the time to evaluate that
table (ahcgen.tables.evaluate_table, best of N) and to pack it into table.bin bytes.
The build (symbolic derivation) is not timed here; see bench_build.py."""
from __future__ import annotations

import dataclasses
import time

from harness import JOINT_SPACE as ROBOTS, parser

from ahcgen import tables
from ahcgen.build import build
from ahcgen.description.load import load_robot

LIMIT_MB = {"ur6": 50.0}  # the 10 s, 1 kHz ur6 table must stay below this


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(f"{'robot':<9} {'n':>2} {'m':>2} {'p1':>3} {'p2':>3} {'row':>5} {'kB/s traj':>10} "
          f"{'10s@1kHz MB':>12} {'eval [s]':>9} {'pack [s]':>9}")
    for path in ROBOTS:
        b = build(load_robot(path))
        tr = b.spec.trajectory
        spec = dataclasses.replace(b.spec, trajectory=dataclasses.replace(tr, duration=10.0, dt=0.001))
        b10 = dataclasses.replace(b, spec=spec)
        n, m, p1, p2 = tables._dims(b)
        R = tables.row_doubles(n, m, p1, p2)
        best = float("inf")
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            arrays = tables.evaluate_table(b10)
            best = min(best, time.perf_counter() - t0)
        t0 = time.perf_counter()
        data = tables.table_bytes(b10, arrays)
        pack = time.perf_counter() - t0
        mb = len(data) / 1e6
        flag = ""
        if b.spec.name in LIMIT_MB:
            flag = "  ok" if mb < LIMIT_MB[b.spec.name] else f"  OVER {LIMIT_MB[b.spec.name]:g} MB"
        print(f"{b.spec.name:<9} {n:>2} {m:>2} {p1:>3} {p2:>3} {R:>5} {8 * R / tr.dt / 1e3:>10.1f} "
              f"{mb:>12.2f} {best:>9.3f} {pack:>9.3f}{flag}")


if __name__ == "__main__":
    main()
