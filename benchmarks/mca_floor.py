"""How far each generated kernel is from what its instructions allow, by llvm-mca (not a test).

    python benchmarks/mca_floor.py [--examples ur6 ur6_plane panda] [--mcpu native] [--ghz G]

Each controller's ``<prefix>_kernel`` (the whole straight-line computation of its tick; the
table controller's kernel is the part without the products with the row, which run in
``ahc_products``) is compiled as the benchmarks compile it, ``gcc -std=c99 -O3
-march=native``, marked noinline so that its assembly stands alone, and given to llvm-mca
for one call on the machine's core (``-mcpu=native``, or e.g. ``znver3``).  Printed per
kernel:

* instructions, and how many of them read or write the stack (register spills and reloads:
  the kernels keep 100-250 values live, on 16 vector registers);
* mca's cycles for one call (its model of the out-of-order core: latencies, ports, a window
  of in-flight instructions; calls, such as libm's out-of-range sines, count as one
  instruction);
* the block's reciprocal throughput: the cycles the busiest execution ports need for these
  instructions, whatever their order, i.e. the floor of this compiled code;
* both in ns at GHZ (the clock from /proc/cpuinfo by default), to set beside the same
  kernel's time in ``bench_vs_rnea.py`` or ``bench_parts.py``.

The kernels take the shipped examples' generated C when it is checked in
(``generated/<name>/c``) and a fresh build otherwise (ur6_plane).  docs/performance.md,
"What the laws cost", has a run and what it says."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from harness import EXAMPLES, ROOT, machine, parser

FLAGS = ["-std=c99", "-O3", "-march=native"]
#: an instruction with a stack operand: a spill, a reload or an operand read from a spill slot
STACK = re.compile(r"\((%rsp|%rbp)\)")


def sources(name: str, work: Path) -> Path:
    """The C folder of ``name``'s package: the checked-in golden, else a fresh build."""
    golden = ROOT / "generated" / name / "c"
    if golden.is_dir():
        return golden
    from ahcgen.build import build, write_build
    from ahcgen.description.load import load_robot

    print(f"mca_floor: building {name}", file=sys.stderr, flush=True)
    b = build(load_robot(EXAMPLES[name]), table_dir=work)
    write_build(b, work / name)
    return work / name / "c"


def kernel_assembly(src: Path, kernel: str, work: Path) -> list[str]:
    """The instructions of ``kernel`` in ``src`` compiled with FLAGS, noinline."""
    text = re.sub(rf"^static void ({kernel})\(", r"__attribute__((noinline)) void \1(", src.read_text(),
                  flags=re.M)
    c, s = work / f"{kernel}.c", work / f"{kernel}.s"
    c.write_text(text)
    subprocess.run(["gcc", *FLAGS, f"-I{src.parent}", "-S", str(c), "-o", str(s)], check=True)
    body, inside = [], False
    for line in s.read_text().splitlines():
        if line == f"{kernel}:":
            inside = True
        elif inside and ".cfi_endproc" in line:
            break
        elif inside and not line.lstrip().startswith(".") and not line.startswith(".L"):
            body.append(line)
    return body


def mca(body: list[str], mcpu: str, work: Path) -> dict[str, float]:
    path = work / "body.s"
    path.write_text("\n".join(body) + "\n")
    out = subprocess.run(["llvm-mca", f"-mcpu={mcpu}", "-iterations=1", str(path)], check=True,
                         capture_output=True, text=True).stdout
    grab = {k: float(re.search(rf"{k}:\s+([\d.]+)", out).group(1))
            for k in ("Instructions", "Total Cycles", "Block RThroughput")}
    return grab


def clock_ghz() -> float:
    try:
        mhz = [float(line.split(":")[1]) for line in open("/proc/cpuinfo") if line.startswith("cpu MHz")]
        return mhz[0] / 1000 if mhz else 0.0
    except OSError:
        return 0.0


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--examples", nargs="*", default=["ur6", "ur6_plane", "panda"])
    ap.add_argument("--mcpu", default="native")
    ap.add_argument("--ghz", type=float, default=clock_ghz())
    args = ap.parse_args()
    if not shutil.which("llvm-mca"):
        raise SystemExit("mca_floor: llvm-mca is not on PATH (Debian: apt install llvm)")
    ghz = args.ghz or 1.0
    print(f"One call of each kernel, gcc {' '.join(FLAGS)}, llvm-mca -mcpu={args.mcpu}; ns at {ghz:.3f} GHz")
    print("| example | kernel | instructions | on the stack | mca cycles | ns | throughput floor, cycles | ns |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name in args.examples:
            c_dir = sources(name, work)
            for src in sorted(c_dir.glob(f"{name}_*.c")):
                m = re.search(r"^static void (\w+_kernel)\(", src.read_text(), flags=re.M)
                if not m:
                    continue
                body = kernel_assembly(src, m.group(1), work)
                r = mca(body, args.mcpu, work)
                stack = sum(1 for line in body if STACK.search(line))
                print(f"| {name} | {m.group(1)[len(name) + 1:]} | {r['Instructions']:.0f} | "
                      f"{stack} ({stack / max(len(body), 1):.0%}) | {r['Total Cycles']:.0f} | "
                      f"{r['Total Cycles'] / ghz:.0f} | {r['Block RThroughput']:.0f} | "
                      f"{r['Block RThroughput'] / ghz:.0f} |")
    print("machine: " + "; ".join(machine()))


if __name__ == "__main__":
    main()
