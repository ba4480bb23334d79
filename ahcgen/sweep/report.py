"""What a user reads of a campaign: the counts, quantiles of each metric, the worst runs
with the ``ahcgen simulate`` command that reproduces each, and one figure (every metric
against every varied input, and each metric's histogram)."""
from __future__ import annotations

import math
import shlex

from .design import OPTION_FIELDS

#: the metrics summarized and drawn (those a row has)
METRICS = ("q2_err.final_over_initial", "q2_err.max", "lambda_err.steady_rms", "lambda_err.max",
           "contact_lost_s", "mujoco.liftoff_ticks_after_0.2s", "limits_crossed", "wall_seconds")
DEFAULT_WORST_BY = "q2_err.final_over_initial"
QUANTILES = (0.0, 0.05, 0.5, 0.95, 1.0)


def varied_names(campaign: dict) -> list[str]:
    return [text.split("=", 1)[0] for text in campaign["vary"]]


def _column(rows, name) -> list:
    return rows.column(name).to_pylist() if name in rows.column_names else [None] * rows.num_rows


def _finite(values) -> list[float]:
    return [float(v) for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(v)]


def quantile(sorted_values: list[float], q: float) -> float:
    """Linear interpolation between order statistics (numpy's default)."""
    if not sorted_values:
        return math.nan
    pos = q * (len(sorted_values) - 1)
    i = int(math.floor(pos))
    j = min(i + 1, len(sorted_values) - 1)
    return sorted_values[i] + (pos - i) * (sorted_values[j] - sorted_values[i])


def lost_contact(row: dict) -> bool:
    """Contact lost after the start: the MuJoCo plant's lift-off after 0.2 s, or the rigid
    plant's pulling ticks (where a real contact would lift off)."""
    after = row.get("mujoco.liftoff_ticks_after_0.2s")
    if after is not None:
        return after > 0
    return (row.get("contact_lost_s") or 0) > 0


def worst_rows(rows, by: str, count: int) -> list[dict]:
    """Runs that did not finish first (earliest failure first), then the largest ``by``."""
    records = rows.to_pylist()

    def key(r):
        v = r.get(by)
        v = v if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) else math.inf
        failed = r.get("status") != "ok"
        return (0 if failed else 1, r.get("failure.t") or 0.0 if failed else -v)

    return sorted(records, key=key)[:count]


def reproduce_command(campaign: dict, row: dict) -> str:
    """The ``ahcgen simulate`` command of one row (the same options, plant numbers and seed)."""
    args = ["ahcgen", "simulate", campaign["robot"], "--controller", campaign["controller"],
            "--plant", campaign["plant"], "--force-law", campaign["force_law"], "--backend", campaign["backend"],
            "--force-feedback", campaign["force_feedback"]]
    if campaign.get("duration") is not None:
        args += ["--duration", repr(campaign["duration"])]
    values = dict(campaign.get("set", {})) | {n: row.get(n) for n in varied_names(campaign)}
    for name, value in values.items():
        text = str(int(value)) if name == "substeps" else repr(float(value))
        if name in OPTION_FIELDS:
            args += [f"--{name}", text]
        elif name.startswith("gain."):
            args += ["--gain", f"{name[5:]}={text}"]
        else:
            args += ["--set", f"{name}={text}"]
    if campaign["plant"] == "mujoco":
        args += ["--seed", str(row.get("seed"))]
    return shlex.join(args + ["--json"])


def summary_text(campaign: dict, rows, worst: int = 5, worst_by: str | None = None) -> str:
    by = worst_by or DEFAULT_WORST_BY
    records = rows.to_pylist()
    n = len(records)
    status = [r.get("status") for r in records]
    lines = [f"campaign {campaign['robot_name']}: {campaign['controller']} controller, {campaign['force_law']} "
             f"force law, {campaign['plant']} plant; {n} of {campaign['runs']} runs finished"
             + ("" if n == campaign["runs"] else f" ({campaign['runs'] - n} missing: --resume runs them)"),
             "  varied: " + "  ".join(campaign["vary"]) + f"  ({campaign['design']} design, seed {campaign['seed']})"]
    if campaign.get("set"):
        lines.append("  constants: " + "  ".join(f"{k}={v!r}" for k, v in campaign["set"].items()))
    if not n:
        return "\n".join(lines)
    diverged = status.count("diverged")
    errors = status.count("error")
    lost = sum(lost_contact(r) for r in records if r.get("status") == "ok")
    lines.append(f"  ok {status.count('ok')}   diverged {diverged} ({100 * diverged / n:.1f} %)   "
                 f"error {errors} ({100 * errors / n:.1f} %)   lost contact (after 0.2 s) {lost} "
                 f"({100 * lost / n:.1f} %)")
    lines.append(f"  {'metric (runs that finished)':<36}" + "".join(f"{label:>12}" for label in
                                                                  ("min", "5 %", "median", "95 %", "max")))
    ok = [r for r in records if r.get("status") == "ok"]
    for metric in METRICS:
        values = sorted(_finite(r.get(metric) for r in ok))
        if values:
            lines.append(f"  {metric:<36}" + "".join(f"{quantile(values, q):>12.4g}" for q in QUANTILES))
    if worst:
        lines.append(f"  the {min(worst, n)} worst runs (not finished first, then by {by}):")
        for r in worst_rows(rows, by, worst):
            inputs = ", ".join(f"{k}={r.get(k):.4g}" for k in varied_names(campaign))
            what = (f"{r['status']}: {r.get('reason', '')}" if r.get("status") != "ok"
                    else f"{by} = {r.get(by):.4g}" if isinstance(r.get(by), (int, float)) else f"{by} = {r.get(by)}")
            lines.append(f"    run {r['run']}: {inputs}; {what}")
            lines.append(f"      {reproduce_command(campaign, r)}")
    return "\n".join(lines)


def plot_campaign(campaign: dict, rows, path) -> None:
    """One figure: a row per metric, a column per varied input (the metric against it,
    failed runs marked at the top in red) plus the metric's histogram."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    records = rows.to_pylist()
    inputs = varied_names(campaign)
    metrics = [m for m in METRICS if m != "wall_seconds" and len(set(_finite(r.get(m) for r in records))) > 1]
    metrics = metrics or ["wall_seconds"]  # every metric constant: draw at least the run times
    log_inputs = {t.split("=", 1)[0] for t in campaign["vary"] if t.endswith(("log", "loggrid"))}
    fig, axes = plt.subplots(len(metrics), len(inputs) + 1, figsize=(3.2 * (len(inputs) + 1), 2.4 * len(metrics)),
                             squeeze=False)
    ok = [r for r in records if r.get("status") == "ok"]
    bad = [r for r in records if r.get("status") != "ok"]
    for i, metric in enumerate(metrics):
        values = _finite(r.get(metric) for r in ok)
        positive = values and min(values) > 0 and max(values) / min(values) > 100
        for j, name in enumerate(inputs):
            ax = axes[i][j]
            xs = [r[name] for r in ok if _finite([r.get(metric)])]
            ys = [r[metric] for r in ok if _finite([r.get(metric)])]
            ax.plot(xs, ys, ".", ms=4, color="C0")
            if bad:
                top = max(values) if values else 1.0
                ax.plot([r[name] for r in bad], [top] * len(bad), "x", color="C3", ms=5,
                        label=f"{len(bad)} not finished")
                if i == 0 and j == 0:
                    ax.legend(fontsize=7)
            if name in log_inputs:
                ax.set_xscale("log")
            if positive:
                ax.set_yscale("log")
            if i == len(metrics) - 1:
                ax.set_xlabel(name)
            if j == 0:
                ax.set_ylabel(metric, fontsize=8)
        ax = axes[i][-1]
        if values:
            if positive:
                import numpy as np

                ax.hist(values, bins=np.geomspace(min(values), max(values), 20))
                ax.set_xscale("log")
            else:
                ax.hist(values, bins=20)
        if i == len(metrics) - 1:
            ax.set_xlabel("histogram")
    fig.suptitle(f"{campaign['robot_name']}: {campaign['controller']}, {campaign['force_law']} force law, "
                 f"{campaign['plant']} plant, {len(records)} runs", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


__all__ = ["summary_text", "plot_campaign", "reproduce_command", "worst_rows", "quantile", "METRICS"]
