"""Two campaigns of `ahcgen sweep` side by side: a metric against one varied input, coloured
by another (docs/sweep.md, the Panda's two force laws).

    python examples/plot_sweep.py campaign_paper/ campaign_integral/ -o docs/sweep_panda_laws.png \
        [--x param-scale] [--color contact.stiffness] [--metric lambda_err.steady_rms]
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaigns", nargs="+")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--x", default="param-scale")
    ap.add_argument("--color", default="contact.stiffness")
    ap.add_argument("--metric", default="lambda_err.steady_rms")
    args = ap.parse_args()

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ahcgen.sweep.report import lost_contact
    from ahcgen.sweep.store import read_campaign, read_rows

    from matplotlib.colors import LogNorm, Normalize

    every = [r for d in args.campaigns for r in read_rows(d).to_pylist()]
    cs = [r[args.color] for r in every]
    norm = LogNorm(min(cs), max(cs)) if min(cs) > 0 and max(cs) > 10 * min(cs) else Normalize(min(cs), max(cs))
    logx = all(r[args.x] > 0 for r in every) and max(r[args.x] for r in every) > 100 * min(r[args.x] for r in every)
    fig, axes = plt.subplots(1, len(args.campaigns), figsize=(5.2 * len(args.campaigns), 4.2), squeeze=False,
                             sharey=True)
    for ax, directory in zip(axes[0], args.campaigns):
        campaign, rows = read_campaign(directory), read_rows(directory).to_pylist()
        ok = [r for r in rows if r["status"] == "ok" and isinstance(r.get(args.metric), float)
              and math.isfinite(r[args.metric])]
        kept = [r for r in ok if not lost_contact(r)]
        lost = [r for r in ok if lost_contact(r)]
        bad = [r for r in rows if r["status"] != "ok"]
        sc = ax.scatter([r[args.x] for r in kept], [r[args.metric] for r in kept], c=[r[args.color] for r in kept],
                        cmap="viridis", norm=norm, s=22, label="contact kept")
        if lost:
            ax.scatter([r[args.x] for r in lost], [r[args.metric] for r in lost], c=[r[args.color] for r in lost],
                       cmap="viridis", norm=norm, s=60, marker="^", edgecolors="C3",
                       label="contact lost after 0.2 s")
        if bad:
            top = max([r[args.metric] for r in ok], default=1.0)
            ax.plot([r[args.x] for r in bad], [top] * len(bad), "x", color="C3", label="diverged / error")
        if logx:
            ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(args.x)
        ax.set_title(f"{campaign['force_law']} force law ({len(rows)} runs)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8, loc="upper left")
    axes[0][0].set_ylabel(args.metric)
    fig.colorbar(sc, ax=axes[0].tolist(), label=args.color)
    fig.savefig(args.output, dpi=100, bbox_inches="tight")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
