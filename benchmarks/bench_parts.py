"""The Newton-Euler and Lagrange ticks in parts, against Pinocchio's rnea, in ONE binary
(not a test).

    python benchmarks/bench_parts.py [--reps 11] [--calls 100000] [--examples ur6 panda] [--keep DIR]

Where the time of the generated steps goes, each part printed by the generator's own C
printer (multiply-adds, batched sines and cosines) and timed beside Pinocchio's rnea on
the same robot:

Newton-Euler (C1)-C3), (3.14)-(3.18)), from the robot's chain:

* ``plain_rnea``: inverse dynamics M(q) ddq + C(q, dq) dq + G(q) with the 10 n inertial
  parameters as inputs (what an unrolled RNEA costs when the parameters are estimates);
* ``recursion``: C2)'s recursion of the law, two velocities v_i and v_ir and the rho term,
  the torques p_r only;
* ``recursion_w``: the same with the adaptation regressor w_i of every link;
* ``newton_euler_step``: the generated controller's whole ``<prefix>_step`` (adds C1)'s
  Omega, E and F, C3)'s force terms, Gamma^-1 w and the output check).

Lagrange ((3.4)-(3.7)), from the controller's own expressions
(``controllers.lagrange.certainty_equivalence`` and ``adaptation``), on its inputs:

* ``lagrange_regressor``: W1 and W2 at the measured state (the base regressor of the
  reduced model, (3.1)-(3.2)), stored;
* ``lagrange_torque``: W1 theta1 and W2 theta2 (the regressor and the products of
  (3.5)-(3.6));
* ``lagrange_torque_y``: the same with the adaptation's w' t of (3.7);
* ``lagrange_step``: the generated controller's whole ``<prefix>_step``.

Same flags as bench_vs_rnea.py (-O3 -march=native), the order of the cases rotated per
repetition, the median ns/call and its ratio to rnea printed.  docs/performance.md, "The
ticks in parts", has a run, and "What the laws cost" what it says."""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import casadi as ca

import bench_vs_rnea as one
from harness import EXAMPLES, machine, parser, render

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int pin_load(const char *model_file);
double pin_rnea(int handle, long calls);
int bench_{{ name }}_init(const char *table_file);
double bench_{{ name }}_run(int which, long calls, int *bad);
{% for p in parts %}
void {{ p.fn }}({{ p.params }});
{% for s in p.ins %}static double {{ p.fn }}_in{{ loop.index0 }}[{{ s }}];
{% endfor %}{% for s in p.outs %}static double {{ p.fn }}_out{{ loop.index0 }}[{{ s }}];
{% endfor %}{% endfor %}
static int handle;
static double now(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
/* CALLS calls of one case; the first input (q) moves by 1e-12 per call and the first output
 * goes to the returned checksum, so nothing is hoisted */
static double run(int c, long calls)
{
    double s = 0.0;
    long k;
    int bad = 0;
    switch (c) {
    case 0: return pin_rnea(handle, calls);
{% for p in parts %}
    case {{ loop.index }}:
        for (k = 0; k < calls; ++k) { {{ p.fn }}_in0[0] += 1e-12; {{ p.fn }}({{ p.args }}); s += {{ p.fn }}_out0[0]; }
        return s;
{% endfor %}
{% for st in steps %}
    case {{ parts | length + loop.index }}: s = bench_{{ name }}_run({{ st.index }}, calls, &bad); return bad ? -1e300 : s;
{% endfor %}
    }
    return 0.0;
}
static void fill(double *x, int count) { int i; for (i = 0; i < count; ++i) x[i] = 0.3 + 0.05 * (i % 10) + 0.01 * i; }
static int cmp(const void *a, const void *b) { double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }
int main(int argc, char **argv)
{
    static const char *names[] = { "pin_rnea"{% for p in parts %}, "{{ p.name }}"{% endfor %}{% for st in steps %}, "{{ st.name }}"{% endfor %} };
    enum { CASES = {{ 1 + parts | length + steps | length }} };
    int reps, r, j, i;
    long calls;
    double *t, sink = 0.0;
    if (argc != 5) return 2;
    reps = atoi(argv[1]);
    calls = atol(argv[2]);
    t = malloc(sizeof(double) * CASES * reps);
    if ((handle = pin_load(argv[4])) < 0 || bench_{{ name }}_init(argv[3]) != 0) return 1;
{% for p in parts %}{% for s in p.ins %}    fill({{ p.fn }}_in{{ loop.index0 }}, {{ s }});
{% endfor %}{% endfor %}
    for (r = 0; r < reps; ++r)
        for (j = 0; j < CASES; ++j) {
            int c = (j + r) % CASES;
            double t0 = now();
            sink += run(c, calls);
            t[c * reps + r] = (now() - t0) / calls;
        }
    for (i = 0; i < CASES; ++i) {
        qsort(t + i * reps, reps, sizeof(double), cmp);
        printf("%s %.1f %.1f\n", names[i], t[i * reps + reps / 2], t[i * reps]);
    }
    fprintf(stderr, "checksum %g\n", sink);
    return 0;
}
"""


def newton_euler_parts(spec) -> dict[str, tuple[list, list]]:
    """The three Newton-Euler parts: (inputs, outputs) on free q, dq, dqr, ddqr, the 10 n
    parameters P and rho; the controller's own recursion (ne.adaptive_recursion)."""
    from ahcgen.symbolic import newton_euler as ne
    from ahcgen.symbolic.chain import chain_links

    n = spec.n
    q, dq, dqr, ddqr = (ca.SX.sym(s, n) for s in ("q", "dq", "dqr", "ddqr"))
    P, rho = ca.SX.sym("P", n, 10), ca.SX.sym("rho")
    links = chain_links(spec.joints, q)
    params = [[P[i, k] for k in range(10)] for i in range(n)]
    plain = ne.torques(links, dq, dq, ddqr, spec.gravity, params, ne.NEWTON_EULER)
    tau_r, w = ne.adaptive_recursion(links, dq, dqr, ddqr - rho * (dq - dqr), params, spec.gravity)
    rec_in = [("q", q), ("dq", dq), ("dqr", dqr), ("ddqr", ddqr), ("P", P), ("rho", rho)]
    return {"plain_rnea": ([("q", q), ("dq", dq), ("ddq", ddqr), ("P", P)], [("tau", plain)]),
            "recursion": (rec_in, [("tau", tau_r)]),
            "recursion_w": (rec_in, [("tau", tau_r), ("w", ca.vertcat(*w))])}


def lagrange_parts(model, regressors) -> dict[str, tuple[list, list]]:
    """The three Lagrange parts on the controller's inputs, from its own expressions."""
    from ahcgen.controllers import lagrange

    ce, y = lagrange.certainty_equivalence(model, regressors, lagrange.LAGRANGE.gains, lagrange.adaptation)
    ins = list(ce.signals + ce.gains)
    return {"lagrange_regressor": (ins, [("W1", ce.W1), ("W2", ce.W2)]),
            "lagrange_torque": (ins, [("W1t", ce.W1t), ("W2t", ce.W2t)]),
            "lagrange_torque_y": (ins, [("W1t", ce.W1t), ("W2t", ce.W2t), ("y", y)])}


def kernels_source(b, helper_c: str, parts: dict[str, tuple[list, list]]) -> tuple[str, list[dict], dict[str, int]]:
    """C of ``parts`` for the build ``b``, printed like the controllers' kernels, each as
    ``void parts_<name>(inputs..., outputs...)``; the SIMD switch, multiply-add macro and
    sincos helper are taken from the controller's generated C ``helper_c`` and c/ahc_sincos.h.  Returns the
    source, the driver's view of each part (sizes, parameters) and the operation counts."""
    from ahcgen.codegen.printers import c_statements
    from ahcgen.kernel import make_kernel

    prefix = f"{b.spec.name}_newton_euler"
    start = helper_c.find("#if defined(__AVX2__)")
    start = start if start >= 0 else helper_c.index("/* a * b + c in the kernel")
    end = helper_c.index("/* operations per call")
    helpers = "".join(ln for ln in helper_c[start:end].splitlines(keepends=True) if not ln.startswith('#include "'))
    from ahcgen.codegen.c_files import SINCOS_HEADER
    from ahcgen.codegen.render import STATIC_DIR

    helpers = (STATIC_DIR / "c" / SINCOS_HEADER).read_text() + helpers  # the kernels' ahc_sincos
    lines, views, ops = [helpers.replace(prefix.upper(), "PARTS").replace(prefix, "parts")], [], {}
    for name, (ins, outs) in parts.items():
        fn = f"parts_{name}"
        k = make_kernel(fn, "", ins, outs)
        ops[name] = k.op_counts()["total"]
        body = c_statements(k, [nm for nm, _ in ins], [nm for nm, _ in outs], muladd="PARTS_MULADD",
                            sincos="ahc_sincos")
        params = [f"const double *{nm}" for nm, _ in ins] + [f"double *{nm}" for nm, _ in outs]
        lines.append(f"void {fn}({', '.join(params)})\n{{\n" + "".join(f"    {ln}\n" for ln in body) + "}\n")
        in_sizes = [max(e.nnz(), 1) for _, e in ins]
        out_sizes = [max(e.nnz(), 1) for _, e in outs]
        views.append({"name": name, "fn": fn, "params": ", ".join(params), "ins": in_sizes, "outs": out_sizes,
                      "args": ", ".join([f"{fn}_in{i}" for i in range(len(ins))]
                                        + [f"{fn}_out{i}" for i in range(len(outs))])})
    return "#include <float.h>\n#include <math.h>\n" + "\n".join(lines), views, ops


def all_parts(b) -> dict[str, tuple[list, list]]:
    return newton_euler_parts(b.spec) | lagrange_parts(b.model, b.regressors)


def main() -> None:
    ap = parser(__doc__)
    ap.add_argument("--reps", type=int, default=11)
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--examples", nargs="*", default=["ur6", "panda"])
    ap.add_argument("--keep", type=Path, help="write the sources and the programs here (default: a temp dir)")
    args = ap.parse_args()

    from bench_pinocchio_cpp import model_text
    from bench_ticks import write_package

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
            print(f"bench_parts: {name}: building and compiling", file=sys.stderr, flush=True)
            b = build(load_robot(EXAMPLES[name]), table_dir=work)
            root = write_package(b, work)
            src, views, ops = kernels_source(b, (root / "c" / f"{name}_newton_euler.c").read_text(), all_parts(b))
            (work / f"parts_{name}.c").write_text(src)
            (work / f"cases_{name}.c").write_text(one.cases_source(b))
            cases = [c.name for c in b.controllers.values()]
            steps = [{"name": f"{c}_step", "index": cases.index(c)} for c in ("newton_euler", "lagrange")]
            for c in ("newton_euler", "lagrange"):
                ops[f"{c}_step"] = b.controllers[c].kernel.op_counts()["total"]
            (work / f"driver_{name}.c").write_text(render(DRIVER, name=name, parts=views, steps=steps))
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
            print(f"\n{name} (n = {b.spec.n}): one binary, {' '.join(one.FLAGS)}, median (and min) of "
                  f"{args.reps} x {args.calls} calls")
            print("| part | ns/call | min | x rnea | operations |\n|---|---|---|---|---|")
            for case, med, lo in rows:
                print(f"| {case} | {float(med):.0f} | {float(lo):.0f} | {float(med) / rnea:.3f} | {ops.get(case, '')} |")
    print()
    print("machine: " + "; ".join(machine()))
    print(f"compilers: {one._version(cc)}; {one._version(cxx)}")


if __name__ == "__main__":
    main()
