"""The scaling study of docs/flops.md: ``python benchmarks/flops_sweep.py [N]`` counts the
spatial and planar chain families n = 2..N (default 12), prints the table, the fitted
exponents and the crossover, writes docs/flops_sweep.png and reports the run time.
Same as ``ahcgen flops --sweep N --plot docs/flops_sweep.png``."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from ahcgen import flops


def main() -> None:
    n_max = int(sys.argv[1]) if len(sys.argv) > 1 else 12
    t0 = time.perf_counter()
    rows = flops.sweep(n_max, progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    fits = flops.fit(rows)
    png = Path(__file__).resolve().parents[1] / "docs" / "flops_sweep.png"
    flops.plot(rows, png)
    print(flops.format_sweep(rows, fits))
    print(f"\nplot: {png}\nsweep n = 2..{n_max}: {time.perf_counter() - t0:.1f} s wall")


if __name__ == "__main__":
    main()
