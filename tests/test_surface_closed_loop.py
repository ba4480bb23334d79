"""Closed loop on surface robots (the Panda on a table, the ur6 groove with two surface
equations), all three controllers, C backend: the motion converges (Theorems 3.2, 3.5),
the contact force error in newtons scales as 1/Kf, and q stays on the surface to rounding.

Setups (duration, options) per (robot, controller) that reach 2 % of the initial error;
the Newton-Euler runs need an adaptation matched to the light wrist links (a per-parameter
Gamma_ik = 1 / max(|pi_ik|, 1e-3)^2 on the groove, Gamma = 1 with rho = 20 on the Panda;
docs/simulate.md explains why)."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import SURFACES

from ahcgen.simulate import Options, simulate
from ahcgen.simulate.setup import prepare

SETUPS = {
    ("panda", "lagrange"): (10.0, {}),
    ("panda", "table"): (10.0, {}),
    ("panda", "newton-euler"): (10.0, dict(gains={"Gamma": 1, "rho": 20})),
    ("ur6_groove", "lagrange"): (10.0, dict(gains={"Gamma": 1})),
    ("ur6_groove", "table"): (10.0, dict(gains={"Gamma": 1})),
    ("ur6_groove", "newton-euler"): (10.0, dict(initial_error=0.1, param_scale=0.9,
                                                gains={"Gamma": "scaled", "rho": 10})),
}


def scaled_gamma(pkg, floor=1e-3):
    pi = np.asarray(pkg.model.PI_NOMINAL).reshape(-1, 10)
    return [np.diag(1.0 / np.maximum(np.abs(row), floor) ** 2) for row in pi]


@pytest.fixture(scope="module")
def packages():
    cache = {}

    def get(name):
        if name not in cache:
            spec, pkg, _ = prepare(SURFACES[name], backend="c")
            cache[name] = (spec, pkg)
        return cache[name]

    return get


def run(packages, name, controller, duration, kw, **extra):
    spec, pkg = packages(name)
    kw = dict(kw) | extra
    gains = dict(kw.pop("gains", {}))
    if gains.get("Gamma") == "scaled":
        gains["Gamma"] = scaled_gamma(pkg)
    opts = Options(controller=controller, duration=duration, backend="c", gains=gains, **kw)
    return simulate(spec, pkg, opts, progress=False, identifiable=False)


@pytest.mark.slow
@pytest.mark.parametrize("name,controller", list(SETUPS))
def test_motion_converges_on_the_surface(packages, name, controller):
    duration, kw = SETUPS[(name, controller)]
    s = run(packages, name, controller, duration, kw).summary
    assert s["complete"]
    assert s["q2_err"]["final_over_initial"] < 0.02, s["q2_err"]
    su = s["surface"]
    assert su["force_unit"] == "N"
    assert su["max_abs_phi"] < 1e-14  # rounding level: q1 is projected every step
    assert su["pulling_ticks"] == 0 and su["force_min"] > 0  # the contact pushes throughout
    assert s["residual_2_3"]["relative"] < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("name,controller", [("panda", "lagrange"), ("ur6_groove", "table"),
                                             ("panda", "newton-euler")])
def test_force_error_in_newtons_falls_tenfold_with_kf(packages, name, controller):
    _, kw = SETUPS[(name, controller)]
    steady = {}
    for kf in (1.0, 10.0):
        s = run(packages, name, controller, 2.0, kw, kf=kf).summary
        steady[kf] = s["lambda_err"]["steady_max"]
        assert np.allclose(s["Kf"], kf * np.eye(np.atleast_2d(s["Kf"]).shape[0]))
    ratio = steady[1.0] / steady[10.0]
    assert 7.0 <= ratio <= 13.0, steady
