"""What a campaign varies and the points it runs (docs/sweep.md, "Designs").

``--vary NAME=LO:HI[:SCALE]`` names one input and its range; SCALE is ``lin`` (default),
``log`` (log-uniform, 0 < LO), ``grid`` (evenly spaced levels, LO and HI included) or
``loggrid`` (log-spaced levels).  The non-grid inputs are sampled ``--samples`` times by
the design, ``random`` (independent uniform draws) or ``lhs`` (a Latin hypercube: each
input's range cut into N equal strata, one draw in each, the strata paired at random); the
grid inputs form a full factorial product, crossed with those samples.

Every point is drawn on the driver from ``numpy.random.default_rng(seed)`` before any run
starts, so the plan depends on the seed and the options only, never on the number of
workers or the order in which runs finish.  Each run also gets its own noise seed, from
``SeedSequence([seed, 1])``."""
from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass

import numpy as np

from ahcgen.description.schema import FORCE_LAW_GAIN_NAMES
from ahcgen.description.schema import GAIN_NAMES as SCHEMA_GAIN_NAMES
from ahcgen.errors import InputError

SCALES = ("lin", "log", "grid", "loggrid")
DESIGNS = ("random", "lhs")
#: the simulate options a campaign can vary (their CLI names) and their Options field
OPTION_FIELDS = {"param-scale": "param_scale", "initial-error": "initial_error", "force-noise": "force_noise",
                 "kf": "kf", "substeps": "substeps"}
INTEGER_NAMES = ("substeps",)
#: gains a campaign can vary as gain.<K> (a scalar: that times identity)
GAIN_NAMES = SCHEMA_GAIN_NAMES + FORCE_LAW_GAIN_NAMES
MAX_RUNS = 1_000_000
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VARY = re.compile(rf"^([A-Za-z][A-Za-z0-9_.\-]*)=({_NUMBER}):({_NUMBER})(?::([a-z]+))?$")


@dataclass(frozen=True)
class Vary:
    """One varied input: its name as written, its range and its scale."""

    name: str
    lo: float
    hi: float
    scale: str = "lin"

    @property
    def is_grid(self) -> bool:
        return self.scale in ("grid", "loggrid")

    @property
    def is_log(self) -> bool:
        return self.scale in ("log", "loggrid")

    def at(self, u: np.ndarray) -> np.ndarray:
        """The input at fractions u in [0, 1] of its range (log-spaced for log scales)."""
        if self.is_log:
            v = np.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            v = self.lo + u * (self.hi - self.lo)
        v = np.clip(v, self.lo, self.hi)  # exp/log rounding never leaves the range
        return np.round(v) if self.name in INTEGER_NAMES else v

    def text(self) -> str:
        return f"{self.name}={self.lo!r}:{self.hi!r}:{self.scale}"


def known_name(name: str, plant_names: tuple[str, ...]) -> bool:
    if name in OPTION_FIELDS or name in plant_names:
        return True
    return name.startswith("gain.") and name[5:] in GAIN_NAMES


def parse_vary(text: str, source: str, plant_names: tuple[str, ...], key: str = "--vary") -> Vary:
    """``NAME=LO:HI[:SCALE]`` -> Vary, or an InputError naming what is wrong."""
    m = _VARY.match(text.strip())
    if not m:
        raise InputError(source, key, f"expected NAME=LO:HI[:log|:grid|:loggrid] with LO, HI numbers, got {text!r}")
    name, lo, hi, scale = m.group(1), float(m.group(2)), float(m.group(3)), m.group(4) or "lin"
    if not known_name(name, plant_names):
        raise InputError(source, key, f"unknown name {name!r}; one of: {', '.join(OPTION_FIELDS)}, "
                                      f"gain.<K> (K in {' '.join(GAIN_NAMES)}), {', '.join(plant_names)}")
    if scale not in SCALES:
        raise InputError(source, key, f"{name}: unknown scale {scale!r} (lin, log, grid, loggrid)")
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(source, key, f"{name}: LO and HI must be finite, got {text!r}")
    if not hi > lo:
        raise InputError(source, key, f"{name}: empty range {lo:g}:{hi:g} (needs LO < HI; "
                                      f"a constant is --set {name}=VALUE)")
    if scale in ("log", "loggrid") and lo <= 0:
        raise InputError(source, key, f"{name}: a log scale needs 0 < LO < HI, got {lo:g}:{hi:g}")
    if name in INTEGER_NAMES and math.floor(hi) < math.ceil(lo):
        raise InputError(source, key, f"{name}: an integer input, and {lo:g}:{hi:g} holds no integer")
    return Vary(name, lo, hi, scale)


def parse_set(text: str, source: str, plant_names: tuple[str, ...], key: str = "--set") -> tuple[str, float]:
    """``NAME=VALUE`` (a constant of the campaign, the same names as --vary)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not sep or not math.isfinite(number):
        raise InputError(source, key, f"expected NAME=VALUE with VALUE a finite number, got {text!r}")
    if not known_name(name, plant_names):
        raise InputError(source, key, f"unknown name {name!r} (the names of --vary)")
    return name, number


def unit_samples(design: str, n: int, d: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) fractions in [0, 1): ``random`` independent uniform, ``lhs`` a Latin
    hypercube (column j: a random permutation of the n strata, plus a uniform offset in
    each)."""
    if design == "random":
        return rng.random((n, d))
    if design == "lhs":
        u = np.empty((n, d))
        for j in range(d):
            u[:, j] = (rng.permutation(n) + rng.random(n)) / n
        return u
    raise ValueError(f"unknown design {design!r}")


def plan(varies: list[Vary], design: str, samples: int, seed: int, grid_points: int | None = None) -> dict:
    """The campaign's points: {"columns": {name: values}, "seed": run seeds, "count": N}.
    Run i is row i; grid points vary slowest, samples fastest."""
    sampled = [v for v in varies if not v.is_grid]
    grids = [v for v in varies if v.is_grid]
    if grid_points is None:
        grid_points = samples if not sampled else 5
    rng = np.random.default_rng(seed)
    n_samples = samples if sampled else 1
    u = unit_samples(design, n_samples, len(sampled), rng)
    levels = [v.at(np.linspace(0.0, 1.0, grid_points)) if grid_points > 1 else v.at(np.zeros(1)) for v in grids]
    count = n_samples * math.prod(len(lv) for lv in levels)
    if count > MAX_RUNS:
        raise ValueError(f"{count} runs exceed the limit of {MAX_RUNS}")
    columns = {v.name: np.empty(count) for v in varies}
    i = 0
    for point in itertools.product(*levels) if grids else [()]:
        for k in range(n_samples):
            for v, x in zip(grids, point):
                columns[v.name][i] = x
            for j, v in enumerate(sampled):
                columns[v.name][i] = v.at(u[k:k + 1, j])[0]
            i += 1
    seeds = np.random.SeedSequence([seed, 1]).generate_state(count, dtype=np.uint32) & 0x7FFFFFFF
    return {"columns": {k: [float(x) for x in vals] for k, vals in columns.items()},
            "seed": [int(s) for s in seeds], "count": count}


__all__ = ["Vary", "parse_vary", "parse_set", "plan", "unit_samples", "DESIGNS", "SCALES", "OPTION_FIELDS",
           "GAIN_NAMES", "INTEGER_NAMES", "known_name"]
