"""Wall time, CPU time and peak memory of `ahcgen build` per example (not a test).

    python benchmarks/bench_build.py [--repeat N] [--robots planar3 chain12 ...] [--checkout DIR]

Each build runs in a fresh process (`python -m ahcgen.cli build -q -o <tmp>` in the
checkout, this one or ``--checkout DIR``, e.g. another worktree for before/after numbers;
the robots are always this checkout's), so imports and template compilation count as a
user sees them.  Reported per
robot: the best wall time of N runs, the user+system CPU time of that run (the better
measure on a shared machine), and the largest peak resident set size (the child's
ru_maxrss, from os.wait4) over the runs; and the size of table.bin.

The robots: the examples, the 7-joint chain, a 12-joint chain with a 10 s table
(benchmarks/chain12.yaml) and the same chain with a 60 s table (written to the temp dir):
the table is streamed block by block, so the peak memory of the last two is the same."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from harness import EXAMPLES, ROOT, parser

ROBOTS = {
    **{name: EXAMPLES[name] for name in ("planar3", "scara4", "ur6", "panda", "chain7", "chain12")},
    "chain12_60s": None,  # chain12.yaml with duration 60 s, written at run time
}


def robot_path(name: str, tmp: Path) -> Path:
    if name != "chain12_60s":
        return ROBOTS[name]
    text = ROBOTS["chain12"].read_text().replace("duration: 10.0", "duration: 60.0")
    assert "duration: 60.0" in text
    path = tmp / "chain12_60s.yaml"
    path.write_text(text)
    return path


def run_once(robot: Path, out: Path, checkout: Path = ROOT) -> tuple[float, float, int]:
    """(wall s, user+sys s, peak RSS bytes) of one build in a fresh process."""
    t0 = time.perf_counter()
    p = subprocess.Popen([sys.executable, "-m", "ahcgen.cli", "build", "-q", str(robot), "-o", str(out)],
                         cwd=checkout)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise SystemExit(f"bench_build: building {robot} failed ({p.returncode})")
    return wall, ru.ru_utime + ru.ru_stime, ru.ru_maxrss * 1024  # ru_maxrss is in KiB on Linux


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--robots", nargs="*", default=list(ROBOTS), choices=list(ROBOTS))
    ap.add_argument("--checkout", type=Path, default=ROOT, help="run the ahcgen of this source tree")
    args = ap.parse_args()
    checkout = args.checkout.resolve()
    print(f"{'robot':<12} {'wall [s]':>9} {'cpu [s]':>8} {'peak RSS [MB]':>14} {'table.bin [MB]':>15} {'runs':>5}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name in args.robots:
            robot = robot_path(name, tmp)
            runs = []
            for _ in range(args.repeat):
                with tempfile.TemporaryDirectory(dir=tmp) as out:
                    runs.append(run_once(robot, Path(out), checkout))
                    tables = list(Path(out).glob("*/table.bin"))
                    size = tables[0].stat().st_size if tables else 0
            wall, cpu, _ = min(runs)
            rss = max(r[2] for r in runs)
            print(f"{name:<12} {wall:>9.2f} {cpu:>8.2f} {rss / 1e6:>14.0f} {size / 1e6:>15.1f} {len(runs):>5}",
                  flush=True)


if __name__ == "__main__":
    main()
