"""The Newton-Euler tick in parts, against Pinocchio's rnea, in ONE binary (not a test).

    python benchmarks/bench_ne_parts.py [--reps 11] [--calls 100000] [--examples ur6 panda] [--keep DIR]

Where the time of the generated Newton-Euler step (C1)-C3), (3.14)-(3.18)) goes, each part
printed by the generator's own C printer (multiply-adds, batched sines and cosines) from
the robot's chain and timed beside Pinocchio's rnea on the same robot:

* ``plain_rnea``: inverse dynamics M(q) ddq + C(q, dq) dq + G(q) with the 10 n inertial
  parameters as inputs (what an unrolled RNEA costs when the parameters are estimates);
* ``recursion``: C2)'s recursion of the law, two velocities v_i and v_ir and the rho term,
  the torques p_r only;
* ``recursion_w``: the same with the adaptation regressor w_i of every link;
* ``newton_euler_step``: the generated controller's whole ``<prefix>_step`` (adds C1)'s
  Omega, E and F, C3)'s force terms, Gamma^-1 w and the output check).

Same flags as bench_vs_rnea.py (-O3 -march=native), the order of the cases rotated per
repetition, the median ns/call and its ratio to rnea printed.  docs/performance.md, "The
Newton-Euler tick in parts", has a run and what it says about issue 14's goal."""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

import bench_vs_rnea as one

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int pin_load(const char *model_file);
double pin_rnea(int handle, long calls);
int bench_{{ name }}_init(const char *table_file);
double bench_{{ name }}_run(int which, long calls, int *bad);
void parts_plain_rnea(const double *q, const double *qd, const double *qdd, const double *P, double *tau);
void parts_recursion(const double *q, const double *qd, const double *qdr, const double *qddr,
                     const double *P, const double *rho, double *tau);
void parts_recursion_w(const double *q, const double *qd, const double *qdr, const double *qddr,
                       const double *P, const double *rho, double *tau, double *w);
#define N {{ n }}
static double q[N], qd[N], qdr[N], qddr[N], P[10 * N], rho = 5.0, tau[N], w[10 * N];
static int handle;
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
/* CALLS calls of one case; the first joint moves by 1e-12 per call and outputs go to the
 * returned checksum, so nothing is hoisted */
static double run(int c, long calls)
{
    double s = 0.0;
    long k;
    int bad = 0;
    switch (c) {
    case 0: return pin_rnea(handle, calls);
    case 1: for (k = 0; k < calls; ++k) { q[0] += 1e-12; parts_plain_rnea(q, qd, qddr, P, tau); s += tau[0]; } return s;
    case 2: for (k = 0; k < calls; ++k) { q[0] += 1e-12; parts_recursion(q, qd, qdr, qddr, P, &rho, tau); s += tau[0]; } return s;
    case 3: for (k = 0; k < calls; ++k) { q[0] += 1e-12; parts_recursion_w(q, qd, qdr, qddr, P, &rho, tau, w); s += tau[0] + w[10 * N - 1]; } return s;
    default: s = bench_{{ name }}_run({{ ne_case }}, calls, &bad); return bad ? -1e300 : s;
    }
}
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(int argc, char **argv)
{
    static const char *names[5] = { "pin_rnea", "plain_rnea", "recursion", "recursion_w", "newton_euler_step" };
    int reps = atoi(argv[1]), r, j, i;
    long calls = atol(argv[2]);
    double *t = malloc(sizeof(double) * 5 * reps), sink = 0.0;
    if ((handle = pin_load(argv[4])) < 0 || bench_{{ name }}_init(argv[3]) != 0) return 1;
    for (i = 0; i < N; ++i) {
        q[i] = 0.3 + 0.2 * i; qd[i] = 0.2 - 0.05 * i; qdr[i] = 0.9 * qd[i]; qddr[i] = 0.1 * (i + 1);
    }
    for (i = 0; i < 10 * N; ++i) P[i] = 0.01 * (i % 10 + 1) + 0.001 * i;
    for (r = 0; r < reps; ++r)
        for (j = 0; j < 5; ++j) {
            int c = (j + r) % 5;
            double t0 = now();
            sink += run(c, calls);
            t[c * reps + r] = (now() - t0) / calls;
        }
    for (i = 0; i < 5; ++i) {
        qsort(t + i * reps, reps, sizeof(double), cmp);
        printf("%s %.1f %.1f\n", names[i], t[i * reps + reps / 2], t[i * reps]);
    }
    fprintf(stderr, "checksum %g\n", sink);
    return 0;
}
"""


def kernels_source(spec, helper_c: str) -> tuple[str, dict[str, int]]:
    """C of the three parts for ``spec``, printed like the controllers' kernels; the sincos
    helper and the multiply-add macro are taken from the controller's generated C."""
    from ahcgen.codegen.printers import c_statements
    from ahcgen.kernel import make_kernel
    from ahcgen.symbolic import newton_euler as ne
    from ahcgen.symbolic.chain import chain_links

    n = spec.n
    q, qd, qdr, qddr = (ca.SX.sym(s, n) for s in ("q", "qd", "qdr", "qddr"))
    P, rho = ca.SX.sym("P", n, 10), ca.SX.sym("rho")
    links = chain_links(spec.joints, q)
    params = [[P[i, k] for k in range(10)] for i in range(n)]
    plain = ne.torques(links, qd, qd, qddr, spec.gravity, params, ne.NEWTON_EULER)
    # the controller's own recursion (ne.adaptive_recursion), on free q, qd, qdr, qddr
    tau_r, w = ne.adaptive_recursion(links, qd, qdr, qddr - rho * (qd - qdr), params, spec.gravity)
    rec_in = [("q", q), ("qd", qd), ("qdr", qdr), ("qddr", qddr), ("P", P), ("rho", rho)]
    parts = {"parts_plain_rnea": ([("q", q), ("qd", qd), ("qdd", qddr), ("P", P)], [("tau", plain)]),
             "parts_recursion": (rec_in, [("tau", tau_r)]),
             "parts_recursion_w": (rec_in, [("tau", tau_r), ("w", ca.vertcat(*w))])}
    # the helpers of the generated controller: its SIMD switch, multiply-add macro and sincos
    prefix = f"{spec.name}_newton_euler"
    start = helper_c.find("#if defined(__AVX2__)")
    start = start if start >= 0 else helper_c.index("/* a * b + c in the kernel")
    end = helper_c.index(f"/* operations per call")
    helpers = "".join(ln for ln in helper_c[start:end].splitlines(keepends=True) if not ln.startswith('#include "'))
    lines, ops = [helpers.replace(prefix.upper(), "PARTS").replace(prefix, "parts")], {}
    for name, (ins, outs) in parts.items():
        k = make_kernel(name, "", ins, outs)
        ops[name] = k.op_counts()["total"]
        body = c_statements(k, [nm for nm, _ in ins], [nm for nm, _ in outs], muladd="PARTS_MULADD",
                            sincos="parts_sincos")
        args = [f"const double *{nm}" for nm, _ in ins] + [f"double *{nm}" for nm, _ in outs]
        lines.append(f"void {name}({', '.join(args)})\n{{\n" + "".join(f"    {ln}\n" for ln in body) + "}\n")
    return "#include <float.h>\n#include <math.h>\n" + "\n".join(lines), ops


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=11)
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--examples", nargs="*", default=["ur6", "panda"])
    ap.add_argument("--keep", type=Path, help="write the sources and the programs here (default: a temp dir)")
    args = ap.parse_args()

    import jinja2
    from bench_pinocchio_cpp import model_text
    from bench_ticks import EXAMPLES, write_package

    from ahcgen.build import build
    from ahcgen.description.load import load_robot

    cc, cxx = os.environ.get("CC", "gcc"), os.environ.get("CXX", "g++")
    with tempfile.TemporaryDirectory() as tmp:
        work = args.keep or Path(tmp)
        work.mkdir(parents=True, exist_ok=True)
        os.environ.setdefault("AHCGEN_CACHE", str(Path(tmp) / "cache"))
        pin_obj = one.pinocchio_object(cxx)
        lib = one._prefix() / "lib"
        for name in args.examples:
            print(f"bench_ne_parts: {name}: building and compiling", file=sys.stderr, flush=True)
            b = build(load_robot(EXAMPLES[name]), table_dir=work)
            root = write_package(b, work)
            ne_c = (root / "c" / f"{name}_newton_euler.c").read_text()
            src, ops = kernels_source(b.spec, ne_c)
            (work / f"parts_{name}.c").write_text(src)
            (work / f"cases_{name}.c").write_text(one.cases_source(b))
            cases = [c.name for c in b.controllers.values()]
            env = jinja2.Environment(undefined=jinja2.StrictUndefined)
            (work / f"driver_{name}.c").write_text(env.from_string(DRIVER).render(
                name=name, n=b.spec.n, ne_case=cases.index("newton_euler")))
            objects = [str(pin_obj)]
            sources = [work / f"parts_{name}.c", work / f"cases_{name}.c", work / f"driver_{name}.c",
                       *(p for p in sorted((root / "c").glob("*.c")) if p.name != "main.c")]
            for s in sources:
                obj = work / f"{name}__{s.stem}.o"
                subprocess.run([cc, "-std=c99", *one.FLAGS, "-Wall", f"-I{root / 'c'}", "-c", str(s), "-o", str(obj)],
                               check=True)
                objects.append(str(obj))
            exe = work / f"parts_{name}"
            subprocess.run([cxx, *one.FLAGS, *objects, "-o", str(exe), f"-L{lib}", "-lpinocchio_default",
                            f"-Wl,-rpath,{lib}", "-lm"], check=True)
            model = work / f"{name}.model"
            model.write_text(model_text(b.spec))
            out = subprocess.run([str(exe), str(args.reps), str(args.calls), str(root / "table.bin"), str(model)],
                                 check=True, capture_output=True, text=True).stdout
            rows = [ln.split() for ln in out.splitlines()]
            rnea = float(rows[0][1])
            ops["newton_euler_step"] = b.controllers["newton_euler"].kernel.op_counts()["total"]
            print(f"\n{name} (n = {b.spec.n}): one binary, {' '.join(one.FLAGS)}, median (and min) of "
                  f"{args.reps} x {args.calls} calls")
            print("| part | ns/call | min | x rnea | operations |\n|---|---|---|---|---|")
            for case, med, lo in rows:
                print(f"| {case} | {float(med):.0f} | {float(lo):.0f} | {float(med) / rnea:.3f} | "
                      f"{ops.get('parts_' + case, ops.get(case, ''))} |")
    print()
    print("machine: " + "; ".join(one.machine()))
    print(f"compilers: {one._version(cc)}; {one._version(cxx)}")


if __name__ == "__main__":
    main()
