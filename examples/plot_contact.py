"""The figures of docs/contact.md: one robot and task on the rigid plant and on MuJoCo's soft
contact, the paper's force law against the integral law, the measured contact force
against the desired one.

    python examples/plot_contact.py [ROBOT.yaml] [--controller lagrange] [--duration 10] [-o docs]

writes <name>_contact_rigid.png and <name>_contact_mujoco.png (MuJoCo: the optional extra)
and prints each run's steady force error (the last 20 % of the run), the time without
contact and the force's peak.  It uses the same code
path as `ahcgen simulate --plant {rigid,mujoco} --force-law {paper,integral} --backend c`.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ahcgen.simulate import Options, simulate  # noqa: E402
from ahcgen.simulate.setup import prepare  # noqa: E402

HERE = Path(__file__).resolve().parent


def run(robot, plant, law, controller, duration, noise=0.0):
    spec, pkg, _ = prepare(robot, backend="c", force_law=law)
    opts = Options(controller=controller, backend="c", duration=duration, plant=plant, force_noise=noise)
    return simulate(spec, pkg, opts, progress=False)


def figure(results, path, title):
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, (law, r) in zip(axes, results.items()):
        t, f, fd = r.series["t"], r.series["lam"], r.series["lam_d"]
        s = r.summary
        for j in range(f.shape[1]):
            ax.plot(t, f[:, j], lw=1.0, label="f measured" if j == 0 else None)
            ax.plot(t, fd[:, j], "k--", lw=1.0, label="f_d desired" if j == 0 else None)
        e = s["lambda_err"]
        ax.set_title(f"{law} force law: steady |f - f_d| rms {e['steady_rms']:.3g} N, max {e['steady_max']:.3g} N",
                     fontsize=10)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_ylabel("contact force [N]")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("robot", nargs="?", default=str(HERE / "panda" / "panda.yaml"))
    ap.add_argument("--controller", default="lagrange")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--plants", default="rigid,mujoco")
    ap.add_argument("-o", "--outdir", default=str(HERE.parent / "docs"))
    args = ap.parse_args()
    for plant in args.plants.split(","):
        results = {law: run(args.robot, plant, law, args.controller, args.duration) for law in ("paper", "integral")}
        name = results["paper"].summary["robot"]
        for law, r in results.items():
            s = r.summary
            print(f"{name} {plant} {law}: Kf {s['Kf']}, |q2~| final/initial {s['q2_err']['final_over_initial']:.4f}, "
                  f"steady |f~| rms {s['lambda_err']['steady_rms']:.4g} N max {s['lambda_err']['steady_max']:.4g} N, "
                  f"contact lost {s.get('contact_lost_s', 0.0):g} s, peak f {s['surface']['force_max']:.4g} N")
        out = Path(args.outdir) / f"{name}_contact_{plant}.png"
        figure(results, out, f"{name}, {args.controller} controller, {plant} plant, {args.duration:g} s "
                             f"(ahcgen simulate --plant {plant} --force-law paper|integral)")
        print(f"wrote {out}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
