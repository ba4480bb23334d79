"""The controller registry: every entry is generated (Python class, C sources, flops row,
simulate choice), and the non-adaptive computed-torque baseline is the Lagrange law with
its adaptation removed, in both backends."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import EXAMPLES, rel_err, run_cli, valid_states

from ahcgen.controllers import CONTROLLERS


@pytest.mark.parametrize("name", ["planar3", "planar3_wall"])
def test_every_registered_controller_is_generated(built, name):
    b, pkg = built(name)
    for c in CONTROLLERS:
        assert hasattr(pkg, c.class_name), c.name
        assert f"{c.name}.py" in b.files
        assert f"c/{name}_{c.c_suffix}.c" in b.files and f"c/{name}_{c.c_suffix}.h" in b.files
        assert f"controller_{c.name}" in b.kernels


@pytest.mark.parametrize("backend", ["python", "c"])
def test_computed_torque_is_lagrange_without_adaptation(built, backend):
    _, pkg = built("planar3")
    md = pkg.model
    ct = pkg.ComputedTorqueController(backend=backend)
    lag = pkg.LagrangeController(backend=backend)
    rng = np.random.default_rng(0)
    for q2, dq2, _, _ in valid_states(pkg, count=6):
        q = np.zeros(md.N_JOINTS)
        q[list(md.INDEPENDENT)], q[list(md.DEPENDENT)] = q2, md.omega(q2)
        dq = np.zeros(md.N_JOINTS)
        dq[list(md.INDEPENDENT)], dq[list(md.DEPENDENT)] = dq2, md.E(q2) @ dq2
        t = rng.uniform(0, md.DURATION)
        des = md.desired(t)
        lam = des[3] + rng.normal(size=des[3].shape)
        theta = np.concatenate(md.theta_from_pi(md.PI_NOMINAL * rng.uniform(0.5, 1.5)))
        tau_ct, d_ct = ct.step(q, dq, lam, *des[:3], des[3], theta)
        tau_l, d_l = lag.step(q, dq, lam, *des[:3], des[3], theta)
        assert rel_err(tau_ct, tau_l) < 1e-13
        assert np.array_equal(d_ct, np.zeros_like(theta)) and np.abs(d_l).max() > 0
    with pytest.raises(TypeError, match="Gamma"):
        pkg.ComputedTorqueController(Gamma=1.0)


def test_computed_torque_in_simulate_and_flops(tmp_path):
    res = run_cli("simulate", EXAMPLES["planar3"], "--controller", "computed-torque", "--duration", "0.2", "--json")
    assert res.returncode == 0, res.output
    import json

    s = json.loads(res.stdout)
    assert s["controller"] == "computed-torque"
    assert s["param_err"]["initial"] == s["param_err"]["final"] > 0  # nothing is learnt
    res = run_cli("flops", EXAMPLES["planar3"], "--json")
    assert json.loads(res.stdout)["formulations"]["computed_torque"]["gamma"]["total"] == 0
