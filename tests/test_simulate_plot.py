"""The figure of ``ahcgen simulate --plot``: parameter errors relative to the true value only
where that value is well away from zero (absolute, in a panel of their own, elsewhere), and
every title inside the figure without overlapping another."""
from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("matplotlib")

from ahcgen.simulate.plots import NEAR_ZERO_FRACTION, make_figure, near_zero, plot_result  # noqa: E402
from ahcgen.simulate.recorder import Result  # noqa: E402

#: 1 and 0.5 well away from zero; 1e-6 and 0 near it; 0.02 exactly at 2 % of the largest
TRUE = np.array([1.0, 1e-6, 0.5, 0.0, 0.02, -0.3])


def fake_result(name="a_robot_with_a_rather_long_name", surface=True) -> Result:
    t = np.linspace(0.0, 1.0, 101)
    est = TRUE * 0.8 + 0.2 * np.outer(np.exp(-t), np.ones(TRUE.size))  # every error about 0.2 at t = 0
    series = {"t": t, "q2t": np.outer(np.exp(-5 * t), [0.05, 0.05]), "lam": np.full((t.size, 1), 9.5),
              "lam_d": np.full((t.size, 1), 10.0), "tau": np.outer(np.ones_like(t), [1.0, 2.0, 3.0]),
              "est": est, "V": np.exp(-t), "perr": np.linalg.norm(est - TRUE, axis=1),
              "perr_id": np.linalg.norm(est - TRUE, axis=1)}
    names = {"independent": ["joint_one", "joint_three"], "dependent": ["joint_two"],
             "joints": ["joint_one", "joint_two", "joint_three"], "parameters": [f"p{i}" for i in range(TRUE.size)],
             "true_parameters": TRUE.tolist()}
    summary = {"robot": name, "controller": "newton-euler", "plant": "mujoco", "force_law": "integral",
               "force_feedback": "delayed"}
    if surface:
        summary["surface"] = {}
    return Result(summary, series, names)


def test_near_zero_is_relative_to_the_largest_parameter():
    assert near_zero(TRUE).tolist() == [False, True, False, True, False, False]
    assert NEAR_ZERO_FRACTION * 1.0 < 0.02
    assert near_zero(np.zeros(3)).all()


def _parameter_axes(fig):
    return {("relative" if "relative" in ax.get_title() else "absolute"): ax
            for ax in fig.axes if ax.get_title().startswith("parameters")}


def test_parameter_panels_relative_only_away_from_zero():
    import matplotlib.pyplot as plt

    fig = make_figure(fake_result())
    try:
        axes = _parameter_axes(fig)
        assert set(axes) == {"relative", "absolute"}
        rel = np.array([line.get_ydata() for line in axes["relative"].get_lines() if len(line.get_ydata()) > 2])
        ab = np.array([line.get_ydata() for line in axes["absolute"].get_lines() if len(line.get_ydata()) > 2])
        assert rel.shape[0] == 4 and ab.shape[0] == 2  # one line per parameter, in the right panel
        far = ~near_zero(TRUE)
        est = fake_result().series["est"]
        np.testing.assert_allclose(np.sort(rel[:, 0]), np.sort((est[0, far] - TRUE[far]) / np.abs(TRUE[far])))
        np.testing.assert_allclose(np.sort(ab[:, 0]), np.sort(est[0, ~far] - TRUE[~far]))
        assert np.abs(rel).max() < 20  # the 1e-6 parameter's relative error (2e5) is not there
        assert "near zero" in axes["absolute"].get_title() and "|true|" in axes["relative"].get_title()
    finally:
        plt.close(fig)


@pytest.mark.parametrize("surface", [True, False])
def test_titles_fit_the_figure(surface):
    import matplotlib.pyplot as plt

    fig = make_figure(fake_result(surface=surface))
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        frame = fig.bbox
        boxes = [ax.title.get_window_extent(renderer) for ax in fig.axes if ax.get_title()]
        boxes.append(fig._suptitle.get_window_extent(renderer))
        for b in boxes:
            assert frame.x0 <= b.x0 and b.x1 <= frame.x1 and frame.y0 <= b.y0 and b.y1 <= frame.y1, (b, frame)
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert not a.overlaps(b), (a, b)
    finally:
        plt.close(fig)


def test_only_near_zero_parameters_give_one_absolute_panel(tmp_path):
    r = fake_result()
    r.names["true_parameters"] = [0.0, 0.0]
    r.series["est"] = r.series["est"][:, :2]
    import matplotlib.pyplot as plt

    fig = make_figure(r)
    try:
        assert set(_parameter_axes(fig)) == {"absolute"}
    finally:
        plt.close(fig)
    plot_result(fake_result(), tmp_path / "run.png")
    assert (tmp_path / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
