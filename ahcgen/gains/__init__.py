"""Gains that work sampled (docs/gains.md): the model along the desired trajectory
(``along``), the ``gains: auto`` rules (``auto``), per-controller resolution of robot.yaml's
gains (``resolve``) and the build's sampled-loop check (``sampled``)."""
from __future__ import annotations

from .along import AlongTrajectory, along_trajectory
from .resolve import check_sections, origin, resolve_gains
from .sampled import SAMPLING_LIMIT, check_sampled_loops, loop_ratios

__all__ = ["AlongTrajectory", "along_trajectory", "check_sections", "origin", "resolve_gains",
           "SAMPLING_LIMIT", "check_sampled_loops", "loop_ratios"]
