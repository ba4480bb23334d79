"""The figure of a run (matplotlib, Agg): position errors, contact force against the desired
one, parameter estimates, joint torques, and the Lyapunov function V."""
from __future__ import annotations

import numpy as np

#: a parameter's error is plotted relative to its true value only where |true| is at least
#: this fraction of the largest |true|; nearer zero a relative error means nothing (a true
#: value of 1e-6 turns an error of 0.2 into 2e5), so those are plotted as absolute errors
NEAR_ZERO_FRACTION = 0.01
TITLE_SIZE = 10


def plot_result(result, path, title: str | None = None) -> None:
    """Write the figure of ``result`` to ``path`` (the format from its suffix)."""
    fig = make_figure(result, title)  # selects the Agg backend before pyplot is imported
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=110)
    plt.close(fig)


def make_figure(result, title: str | None = None):
    """The matplotlib figure of ``result`` (the caller saves and closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a, names, s = result.series, result.names, result.summary
    t = a["t"]
    task = "path_err" in s and "task_p" in a
    fig = plt.figure(figsize=(11, 12.5 if task else 9.5), layout="constrained")
    grid = fig.add_gridspec(4 if task else 3, 2)
    ax_q, ax_f, ax_tau = fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
    ax_v, ax_txt = fig.add_subplot(grid[2, 0]), fig.add_subplot(grid[2, 1])
    if task:  # the contact point's path on the surface (simulate/task_space.py)
        from .task_space import plot_path, plot_path_error

        plot_path(fig.add_subplot(grid[3, 0]), result)
        plot_path_error(fig.add_subplot(grid[3, 1]), result)

    for j, name in enumerate(names["independent"]):
        ax_q.plot(t, a["q2t"][:, j], lw=1.2, label=name)
    ax_q.axhline(0, color="k", lw=0.5)
    ax_q.set_title("position errors q2 - q2d", fontsize=TITLE_SIZE)
    ax_q.set_ylabel("rad or m")
    ax_q.legend(fontsize=8, ncol=2)

    surface = "surface" in s
    sym = ("f", "f_d") if surface else ("lambda", "lambda_d")
    for j, name in enumerate(names["dependent"]):
        line, = ax_f.plot(t, a["lam"][:, j], lw=1.2, label=f"{sym[0]} measured ({name})")
        ax_f.plot(t, a["lam_d"][:, j], "--", color=line.get_color(), lw=1.2, label=f"{sym[1]} desired ({name})")
    ax_f.set_title(f"{'contact force f' if surface else 'constraint force lambda'}, "
                   f"{s.get('force_law', 'paper')} force law", fontsize=TITLE_SIZE)
    ax_f.set_ylabel("N, along the surface normal" if surface else "N or N m (constraint coordinates)")
    ax_f.legend(fontsize=8)

    _parameter_panels(fig, grid[1, 0], t, a["est"], _true(result))

    for j, name in enumerate(names["joints"]):
        ax_tau.plot(t, a["tau"][:, j], lw=1.0, label=name)
    ax_tau.set_title("joint torques / forces", fontsize=TITLE_SIZE)
    ax_tau.set_ylabel("N m or N")
    ax_tau.legend(fontsize=8, ncol=2)

    V = a["V"]
    ax_v.semilogy(t, np.maximum(V, 1e-300), lw=1.2, color="C3", label="V")
    ax_v.semilogy(t, np.maximum(a["perr"], 1e-300), lw=1.0, color="C0", label="|theta~|")
    if np.isfinite(a["perr_id"]).all():
        ax_v.semilogy(t, np.maximum(a["perr_id"], 1e-300), "--", lw=1.0, color="C0", label="|theta~| identifiable")
    ax_v.set_title("Lyapunov function V and parameter error", fontsize=TITLE_SIZE)
    ax_v.set_xlabel("t [s]")
    ax_v.legend(fontsize=8)

    ax_txt.axis("off")
    ax_txt.text(0.0, 1.0, _text(s), va="top", ha="left", family="monospace", fontsize=8.5, transform=ax_txt.transAxes)
    fig.suptitle(title or f"{s['robot']}: {s['controller']} controller, {s.get('plant', 'rigid')} plant, "
                          f"{s.get('force_law', 'paper')} force law, {s['force_feedback']} force feedback")
    return fig


def near_zero(true) -> np.ndarray:
    """The parameters whose true value is too close to zero for a relative error."""
    true = np.abs(np.asarray(true, dtype=float))
    return (true < NEAR_ZERO_FRACTION * float(true.max(initial=0.0))) | (true == 0)


def _parameter_panels(fig, cell, t, est, true) -> None:
    """The estimates' errors, one line each: (hat - true) / |true| where |true| is well away
    from zero, hat - true (absolute) in a second panel for the others."""
    err = np.asarray(est, dtype=float) - true
    small = near_zero(true)
    cut = NEAR_ZERO_FRACTION * float(np.abs(true).max(initial=0.0))
    panels = [(~small, "relative"), (small, "absolute")]
    panels = [(mask, kind) for mask, kind in panels if mask.any()] or [(small, "absolute")]
    sub = cell.subgridspec(len(panels), 1)
    for row, (mask, kind) in enumerate(panels):
        ax = fig.add_subplot(sub[row, 0])
        idx = np.flatnonzero(mask)
        y = err[:, idx] / np.abs(true[idx]) if kind == "relative" else err[:, idx]
        for i in range(y.shape[1]):
            ax.plot(t, y[:, i], lw=0.8)
        ax.axhline(0, color="k", lw=0.5)
        if kind == "relative":
            ax.set_title(f"parameters, relative error (hat - true) / |true|: {idx.size} with |true| >= {cut:.2g}",
                         fontsize=TITLE_SIZE)
        else:
            ax.set_title(f"parameters, absolute error hat - true: {idx.size} near zero (|true| < {cut:.2g})",
                         fontsize=TITLE_SIZE)
        if row == len(panels) - 1:
            ax.set_xlabel("t [s]")


def _true(result):
    return np.asarray(result.names["true_parameters"], dtype=float)


def _text(s) -> str:
    if "q2_err" not in s:
        return "no data"
    q, lm, p, V = s["q2_err"], s["lambda_err"], s["param_err"], s["V"]
    lines = [
        f"{s['ticks'] - 1} ticks of {s['dt']:g} s, Kf = {s['Kf']}",
        f"initial error {s['initial_error']:g}, estimate x{s['param_scale']:g}",
        "",
        f"|q2~|      {q['initial']:.3g} -> {q['final']:.3g}"
        + (f"  ({100 * q['final_over_initial']:.3g}%)" if q["final_over_initial"] is not None else ""),
        f"|lambda~|  max {lm['max']:.3g}, steady {lm['steady_max']:.3g}",
        f"|theta~|   {p['initial']:.3g} -> {p['final']:.3g}",
    ]
    if "identifiable_initial" in p:
        lines.append(f"  identifiable ({p['identifiable_dimension']}/{p['dimension']}): "
                     f"{p['identifiable_initial']:.3g} -> {p['identifiable_final']:.3g}")
    lines += [
        f"V          {V['initial']:.4g} -> {V['final']:.4g}",
        f"  rose beyond tolerance: {'YES' if V['rose'] else 'no'} ({V['ticks_rising_beyond_tolerance']} ticks)",
    ]
    if "residual_2_3" in s:  # the rigid plant; the MuJoCo plant has no (2.3) to check
        lines.append(f"residual of (2.3): {s['residual_2_3']['max']:.2g}")
    if "mujoco" in s:
        lines.append(f"MuJoCo plant, k = {s['mujoco']['stiffness']:g} N/m; max |phi| {s['surface']['max_abs_phi']:.2g} m")
    if not s.get("complete", True):
        lines += ["", "RUN STOPPED EARLY"]
    return "\n".join(lines)


__all__ = ["plot_result", "make_figure", "near_zero", "NEAR_ZERO_FRACTION"]
