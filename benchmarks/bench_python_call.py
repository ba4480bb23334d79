"""Cost of one generated-controller call from Python (not a test).

    python benchmarks/bench_python_call.py [--examples ur6 planar3] [--runs 7] [--batch 1000]

For each example: build it into a temp dir, load the package and time, with timeit
(median of RUNS runs), one ``step`` of every controller through the C backend -- through
the extension module _<name>_ext (column "C ext") and through ctypes (a controller made
with AHCGEN_C_EXTENSION=0, column "C ctypes"; "n/a" where the extension does not build) --
and through the Python backend, and ``step_batch`` over BATCH states (ctypes, reported per
state).  The inputs are numpy float64 arrays of the declared shapes
(the fast path); ``--lists`` passes Python lists instead (the general path)."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from harness import EXAMPLES, median_us, parser


def arguments(pkg, b, cls_name, lists: bool):
    from ahcgen.codegen.c_files import initial_state

    st = initial_state(b)
    n = b.spec.n
    if cls_name == "TableController":
        args = [0, st["q"], st["dq"], st["lam"], st["theta"]]
    else:
        est = st["m_hat"].reshape(n, 10) if cls_name == "NewtonEulerController" else st["theta"]
        args = [st["q"], st["dq"], st["lam"], st["q2d"], st["dq2d"], st["ddq2d"], st["lam_d"], est]
    args = [a if isinstance(a, int) else np.array(a, dtype=float) for a in args]
    return [a.tolist() if lists and isinstance(a, np.ndarray) else a for a in args]


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--examples", nargs="*", default=["ur6", "planar3"])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--lists", action="store_true")
    args = ap.parse_args()

    from bench_ticks import CLASSES, write_package

    from ahcgen import load
    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    print(f"{'example':<9} {'controller':<22} {'C ext us':>9} {'C ctypes us':>12} {'C batch us/state':>17} {'Python step us':>15}")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        os.environ.setdefault("AHCGEN_CACHE", str(tmp / "cache"))
        for name in args.examples:
            b = build(load_robot(EXAMPLES[name]), table_dir=tmp)
            pkg = load(write_package(b, tmp))
            for cls_name in list(CLASSES.values()) + ["ComputedTorqueController"]:
                cls = getattr(pkg, cls_name)
                a = arguments(pkg, b, cls_name, args.lists)
                c, py = cls(backend="c"), cls(backend="python")
                saved = os.environ.get("AHCGEN_C_EXTENSION")
                os.environ["AHCGEN_C_EXTENSION"] = "0"  # read when the controller is made
                try:
                    plain = cls(backend="c")
                finally:
                    if saved is None:
                        del os.environ["AHCGEN_C_EXTENSION"]
                    else:
                        os.environ["AHCGEN_C_EXTENSION"] = saved
                t_e = median_us(lambda: c.step(*a), args.runs) if c._ext is not None else float("nan")
                t_c = median_us(lambda: plain.step(*a), args.runs)
                t_py = median_us(lambda: py.step(*a), args.runs)
                N = args.batch
                batch = [np.full(N, x) if isinstance(x, int) else np.broadcast_to(np.asarray(x, float), (N,) + np.shape(x)).copy()
                         for x in a]
                t_b = median_us(lambda: c.step_batch(*batch), args.runs) / N
                print(f"{name:<9} {cls_name:<22} {t_e:>9.2f} {t_c:>12.2f} {t_b:>17.3f} {t_py:>15.1f}", flush=True)

if __name__ == "__main__":
    main()
