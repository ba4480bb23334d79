"""The closed loop starts on the desired trajectory, on both plants, for surface robots whose
dependent joint is not the first joint (the generated X(q) stacks its rows as [q1; q2], while
q, dq, M(q) and MuJoCo's qpos/qvel are in robot order: docs/contact.md, "The start").

Expected values are computed here without the generated model or the simulator's X: the
contact point p(q) from Pinocchio's forward kinematics of the robot description, phi from
robot.yaml's expression, the constraint Jacobian A = d phi(p(q)) / dq by central finite
differences, M(q) from Pinocchio's crba.

- at zero initial error and exact parameters the joint rates at t = 0 are those that keep
  phi constant, dq2 = dq2d(0) and dq1 = -A1^-1 A2 dq2d(0) (2.2), read back from the plant
  (MuJoCo's qvel); dq2~ stays small, the contact is never lost and the force stays near
  f_d over the first 0.1 s (the ordering bug gave dq2~ of 0.1-0.6 rad/s at t = 0, lift-off
  and force peaks of several times f_d there);
- on MuJoCo the tool starts pressed: the spring k d carries f_d(0);
- V at t = 0 from an initial error: 1/2 s' X' M X s + 1/2 q2~' Kp q2~ with the robot-order
  M and X.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import sympy

from helpers import SURFACES

from ahcgen.description.pinocchio_model import to_pinocchio
from ahcgen.description.schema import X as SX, Y as SY, Z as SZ
from ahcgen.simulate import Options, simulate
from ahcgen.simulate.adapter import ControllerAdapter
from ahcgen.simulate.setup import prepare

#: surface robots whose dependent joint is not the first one: the Panda (joint 4 of 7), the
#: planar3 wall (the last joint), a planar 3R arm on a table (the middle joint)
ROBOTS = {"panda": SURFACES["panda"], "planar3_wall": SURFACES["planar3_wall"],
          "planar3_table": Path(__file__).parent / "data" / "planar3_table.yaml"}
#: every robot the fixture builds: those and the ur6 groove (two surface equations)
PATHS = {**ROBOTS, "ur6_groove": SURFACES["ur6_groove"]}
PLANTS = ("rigid", "mujoco")
#: long enough for the ordering bug's lift-off (it began at t = 0 and lasted 9-118 ms)
START_SECONDS = 0.1


@pytest.fixture(scope="module")
def packages():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = prepare(PATHS[name], backend="python")[:2]
        return cache[name]

    return get


def run(packages, name, plant, **kw):
    if plant == "mujoco":
        pytest.importorskip("mujoco")
    spec, pkg = packages(name)
    opts = Options(controller="lagrange", plant=plant, **kw)
    return spec, pkg, opts, simulate(spec, pkg, opts, progress=False, identifiable=False)


class Surface:
    """phi(p(q)) from Pinocchio and robot.yaml's phi, independent of the generated model."""

    def __init__(self, spec):
        surf = spec.constraint.surface
        self.model = to_pinocchio(spec)
        self.data = self.model.createData()
        self.jid = surf.joint + 1  # Pinocchio's joint 0 is the universe
        self.point = surf.point_in_joint_frame()
        self.phi_f = sympy.lambdify((SX, SY, SZ), list(surf.phi), modules="numpy")
        self.grad_f = sympy.lambdify((SX, SY, SZ), [[sympy.diff(p, v) for v in (SX, SY, SZ)] for p in surf.phi],
                                     modules="numpy")
        self.dep, self.ind = list(spec.constraint.dependent), list(spec.constraint.independent)

    def p(self, q):
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMi[self.jid].act(self.point)

    def phi(self, q):
        return np.array(self.phi_f(*self.p(q)), dtype=float).reshape(-1)

    def gradient(self, q):  # (nc, 3)
        return np.array(self.grad_f(*self.p(q)), dtype=float).reshape(-1, 3)

    def A(self, q, eps=1e-6):
        """d phi(p(q)) / dq, central differences (nc x n)."""
        cols = []
        for j in range(len(q)):
            e = np.zeros(len(q))
            e[j] = eps
            cols.append((self.phi(q + e) - self.phi(q - e)) / (2 * eps))
        return np.array(cols).T

    def X(self, q):
        """(2.2) in robot order: the independent rows I, the dependent ones -A1^-1 A2."""
        A = self.A(q)
        X = np.zeros((len(q), len(self.ind)))
        X[self.ind] = np.eye(len(self.ind))
        X[self.dep] = -np.linalg.solve(A[:, self.dep], A[:, self.ind])
        return X


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_start_moves_along_the_surface_and_keeps_the_contact(packages, name, plant):
    spec, pkg, _, r = run(packages, name, plant, initial_error=0.0, param_scale=1.0, duration=START_SECONDS)
    s, a = r.summary, r.series
    assert s["complete"]
    surface = Surface(spec)
    q0, dq0 = a["q"][0], a["dq"][0]  # the plant's state at t = 0 (MuJoCo: its qpos, qvel)
    _, dq2d, _, fd0 = pkg.model.desired(0.0)
    expected = surface.X(q0) @ dq2d
    assert np.abs(dq0 - expected).max() < 1e-6 * (1 + np.abs(expected).max()), (dq0, expected)
    assert np.abs(surface.A(q0) @ dq0).max() < 1e-6  # no velocity along the normal
    assert s["dq2_err"]["initial"] < 1e-9
    assert s["dq2_err"]["max"] < 0.02, s["dq2_err"]  # the bug: 0.1-0.6 rad/s at t = 0
    assert s["V"]["initial"] < 1e-12
    f, fd = a["lam"], a["lam_d"]
    assert np.all(np.abs(f - fd) < 0.25 * np.abs(fd)), (f.min(), f.max())  # the bug: from 0 to several times f_d
    assert s["contact_lost_s"] == 0.0
    if plant == "mujoco":
        assert s["mujoco"]["liftoff_ticks"] == 0, s["mujoco"]
        # pressed from the start: the contact spring k d carries f_d(0), d = -phi / |grad phi|
        g = np.linalg.norm(surface.gradient(q0), axis=1)
        depth = -surface.phi(q0) / g
        assert spec.contact.stiffness * depth * g == pytest.approx(fd0, rel=1e-6)
    else:
        assert np.abs(surface.phi(q0)).max() < 1e-10


@pytest.mark.parametrize("plant", PLANTS)
@pytest.mark.parametrize("name", ["panda", "planar3_table"])
def test_lyapunov_function_at_the_start_in_robot_order(packages, name, plant):
    spec, pkg, opts, r = run(packages, name, plant, initial_error=0.05, param_scale=1.0, duration=0.001)
    a = r.series
    q0 = a["q"][0]
    surface = Surface(spec)
    X = surface.X(q0)
    M = pin.crba(surface.model, surface.data, q0)
    M = np.triu(M) + np.triu(M, 1).T
    Mbar = X.T @ M @ X  # (2.6)
    gains = ControllerAdapter(pkg, opts)
    q2t = a["q2t"][0]
    assert np.allclose(q2t, 0.05)
    s = a["dq2t"][0] + gains.kr * q2t  # s = dq2~ + kr q2~
    expected = 0.5 * s @ Mbar @ s + 0.5 * q2t @ gains.Kp @ q2t
    assert a["V"][0] == pytest.approx(expected, rel=1e-6)


def test_the_start_presses_every_surface_of_a_groove(packages):
    """Two surface equations (the ur6 groove): each contact spring carries its own f_d(0),
    q2 stays at q2d(0), and the joint rates move along both surfaces (no MuJoCo needed)."""
    from ahcgen.simulate.mujoco_plant import start_state

    spec, pkg = packages("ur6_groove")
    md = pkg.model
    des = md.desired(0.0)
    k = 1e5
    q0, dq0 = start_state(md, des, 0.0, stiffness=k)
    surface = Surface(spec)
    g2 = np.sum(surface.gradient(q0) ** 2, axis=1)
    np.testing.assert_allclose(surface.phi(q0), -g2 * np.asarray(des[3]) / k, rtol=1e-6, atol=1e-13)
    np.testing.assert_array_equal(q0[surface.ind], des[0])
    expected = surface.X(q0) @ des[1]
    assert np.abs(dq0 - expected).max() < 1e-6 * (1 + np.abs(expected).max())
