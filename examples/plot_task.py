"""The figure of docs/surfaces.md, "Task-space motion": the Panda drawing a circle and the
word "ahc" on its table (examples/panda/panda_draw.yaml, a task trajectory solved off line),
in closed loop on the MuJoCo plant (soft contact) with the integral force law, from a
0.05 rad initial error and an estimate of 0.8 x the nominal parameters.

    .venv/bin/python examples/plot_task.py [OUT.png]

Left: the contact point on the table, requested and realised.  Right: the distance between
them (metres) and the contact force error (newtons) over time."""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ahcgen.simulate import Options, simulate  # noqa: E402
from ahcgen.simulate.setup import prepare  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main(out: Path) -> None:
    spec, pkg, _ = prepare(ROOT / "examples" / "panda" / "panda_draw.yaml", force_law="integral")
    r = simulate(spec, pkg, Options(controller="lagrange", plant="mujoco", force_law="integral"),
                 progress=False, identifiable=False)
    a, s = r.series, r.summary
    p, pd, t = a["task_p"], a["task_pd"], a["t"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.25, 1]})
    ax.plot(pd[:, 1], pd[:, 0], "k--", lw=1.2, label="requested")
    ax.plot(p[:, 1], p[:, 0], "C1", lw=1.0, label="realised (closed loop)")
    ax.plot(p[0, 1], p[0, 0], "C1o", ms=4)
    ax.invert_xaxis()  # seen from above, the robot behind the page
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m)")
    ax.set_aspect("equal")
    ax.set_title("contact point on the table z = 0.45 m")
    ax.legend(loc="lower left", fontsize=8)
    bx.semilogy(t, np.maximum(np.linalg.norm(p - pd, axis=1), 1e-9), lw=1.0, label="|p - p_d| (m)")
    bx.semilogy(t, np.maximum(np.abs(a["lam"][:, 0] - a["lam_d"][:, 0]), 1e-9), lw=1.0, label="|f - f_d| (N)")
    bx.set_xlabel("t (s)")
    bx.set_title(f"path error: steady rms {1e3 * s['path_err']['steady_rms']:.3g} mm")
    bx.legend(loc="upper right", fontsize=8)
    fig.suptitle("Franka Panda drawing on a table: MuJoCo plant, Lagrange controller, integral force law")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    e = s["path_err"]
    print(f"path_err: initial {e['initial']:.3g} m, max {e['max']:.3g} m, final {e['final']:.3g} m, "
          f"steady rms {e['steady_rms']:.3g} m; orientation steady rms {s['orientation_err']['steady_rms']:.3g} rad; "
          f"force steady rms {s['lambda_err']['steady_rms']:.3g} N")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "surfaces_task.png")
