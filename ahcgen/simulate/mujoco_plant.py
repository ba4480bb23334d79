"""The MuJoCo plant (``ahcgen simulate --plant mujoco``): the same robot with a real, soft
contact instead of the paper's rigid one.

The model is built from the RobotSpec by :func:`ahcgen.simulate.mujoco_model.mjcf_from_spec`
(bodies, joints and inertias exactly those of the description; MuJoCo's M(q) equals the
generated model's M(q), tests/test_mujoco_plant.py), with

* the surface of ``constraint.surface`` as geoms: a plane for a linear phi, a sphere for
  |p - c| - r (or a*|p - c|^2 + b); any other phi is refused (InputError naming
  ``constraint.surface.phi[i]``), and so is an explicit ``omega`` constraint (no
  workspace surface to collide with);
* a small sphere (radius ``TOOL_RADIUS``) at the contact point, the surfaces shifted by
  that radius, so the sphere touches exactly where phi = 0;
* the contact's softness from robot.yaml ``contact`` (stiffness [N/m], damping ratio of the
  normal mode at the start configuration, Coulomb friction mu, 0 = frictionless).

The start (``start_state``) is on the desired trajectory: q2 = q2d(0) + the initial error, q1
on the surface and then pressed in until the contact spring carries f_d(0), dq = X dq2d(0)
with X in robot order (the generated ``X(q)`` stacks its rows as [q1; q2]; MuJoCo's qvel,
like M(q), is in robot order: ``ordering.robot_order_X``).

The closed loop on this plant is ahcgen/simulate/mujoco_run.py.
"""
from __future__ import annotations

import math

import numpy as np

from ahcgen.errors import InputError

from .ordering import robot_order_X

#: radius of the tool sphere at the contact point [m]
TOOL_RADIUS = 0.005
#: MuJoCo's constant impedance d of the soft contact (see mujoco_model's docstring)
IMPEDANCE = 0.01
INSTALL_HINT = "the MuJoCo plant needs the mujoco package: pip install 'ahcgen[mujoco]'"


def require_mujoco(source: str):
    """The mujoco module, or an InputError (exit 2) with the install line."""
    try:
        import mujoco
    except ImportError:
        raise InputError(source, "--plant mujoco", INSTALL_HINT) from None
    return mujoco


def surfaces_of(spec) -> list:
    """The MuJoCo surfaces (Plane / Sphere) of ``constraint.surface``; InputError for an
    explicit omega constraint or a phi that is neither a plane nor a sphere."""
    from .mujoco_model import Sphere, surface_from_phi

    c = spec.constraint
    if c.surface is None:
        raise InputError(spec.source, "constraint.omega",
                         "--plant mujoco needs a constraint.surface (phi(p(q)) = 0 in the workspace); "
                         "an explicit omega has no surface for MuJoCo to collide with")
    out = []
    for i, phi in enumerate(c.surface.phi):
        key = f"constraint.surface.phi[{i}]"
        try:
            s = surface_from_phi(phi, side=1.0)
        except ValueError as exc:
            raise InputError(spec.source, key, f"--plant mujoco builds planes (phi linear in x, y, z) and "
                                               f"spheres (|p - c| - r) only: {exc}") from None
        if isinstance(s, Sphere) and s.radius <= 2 * TOOL_RADIUS:
            raise InputError(spec.source, key, f"--plant mujoco: the sphere's radius {s.radius:g} m must exceed "
                                               f"twice the tool sphere's {TOOL_RADIUS:g} m")
        out.append(s)
    return out


def check_supported(spec) -> None:
    """Fail fast (before any build): mujoco installed, a plane/sphere surface."""
    require_mujoco(spec.source)
    surfaces_of(spec)


class MujocoPlant:
    """The robot in MuJoCo with its surface; ``reset``, ``sense`` (force at the tick under
    the held torque), ``advance`` (the held torque over one control period).  ``md``, the
    generated model, is kept for the caller; the plant itself reads only the spec."""

    def __init__(self, spec, md, dt: float, substeps: int, reference_q):
        mujoco = require_mujoco(spec.source)
        import sympy

        from ahcgen.description.schema import X, Y, Z

        from .mujoco_model import SURFACE_PREFIX, TOOL_GEOM, Contact, mjcf_from_spec

        self.mj, self.md, self.spec = mujoco, md, spec
        surf = spec.constraint.surface
        self.surfaces = surfaces_of(spec)
        c = spec.contact
        self.contact = Contact(stiffness=float(c.stiffness), damping_ratio=float(c.damping_ratio),
                               friction=float(c.friction) if c.friction > 0 else None, impedance=IMPEDANCE)
        self.substeps = int(substeps)
        self.timestep = float(dt) / self.substeps
        self.xml = mjcf_from_spec(spec, self.surfaces, self.contact, (surf.joint, tuple(surf.point_in_joint_frame())),
                                  timestep=self.timestep, integrator="implicitfast", tool_radius=TOOL_RADIUS,
                                  reference_q=np.asarray(reference_q, dtype=float))
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        self.tool = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, TOOL_GEOM)
        self.geom_index = {mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"{SURFACE_PREFIX}{i}"): i
                           for i in range(len(self.surfaces))}
        grads = [[sympy.diff(phi, v) for v in (X, Y, Z)] for phi in surf.phi]
        self._grad = sympy.lambdify((X, Y, Z), grads, modules="numpy")
        self._wrench = np.zeros(6)
        self.nc = len(self.surfaces)
        self.messages: list[str] = []  # MuJoCo's warnings while ``capture_warnings`` is on

    def capture_warnings(self, on: bool) -> None:
        """Collect MuJoCo's warnings in ``messages`` instead of letting it print them and
        append to MUJOCO_LOG.TXT in the working directory (off: restore the previous
        handler)."""
        if on:
            self._previous_warning = self.mj.get_mju_user_warning()
            self.mj.set_mju_user_warning(self.messages.append)
        else:
            self.mj.set_mju_user_warning(getattr(self, "_previous_warning", None))

    def reset(self, q, dq) -> None:
        self.mj.mj_resetData(self.model, self.data)
        self.data.qpos[:] = q
        self.data.qvel[:] = dq
        self.data.ctrl[:] = 0.0

    def state(self):
        return self.data.qpos.copy(), self.data.qvel.copy()

    def sense(self, tau_held):
        """mj_forward at the current state under ``tau_held``; (f, touching, M)."""
        d = self.data
        d.ctrl[:] = tau_held
        self.mj.mj_forward(self.model, d)
        normal = np.zeros(self.nc)
        touching = False
        for i in range(d.ncon):
            con = d.contact[i]
            if con.efc_address < 0 or self.tool not in (con.geom1, con.geom2):
                continue
            other = con.geom2 if con.geom1 == self.tool else con.geom1
            j = self.geom_index.get(other)
            if j is None:
                continue
            self.mj.mj_contactForce(self.model, d, i, self._wrench)
            normal[j] += float(self._wrench[0])
            touching = touching or self._wrench[0] > 0
        from .mujoco_model import full_mass_matrix

        M = full_mass_matrix(self.model, d)
        if not touching:
            return np.zeros(self.nc), False, M
        p = d.geom_xpos[self.tool]  # the tool sphere's centre: the contact point
        N = np.array(self._grad(*p), dtype=float).reshape(self.nc, 3).T  # columns grad phi_i
        units = N / np.linalg.norm(N, axis=0)
        F = units @ normal  # the normal contact force on the tool, base axes
        return np.linalg.solve(N.T @ N, N.T @ F), True, M

    def advance(self, tau) -> str | None:
        """``substeps`` steps with ``tau`` held; a reason string when MuJoCo went unstable."""
        d = self.data
        d.ctrl[:] = tau
        bad = self.mj.mjtWarning.mjWARN_BADQACC
        before = int(d.warning[bad].number)
        for _ in range(self.substeps):
            self.mj.mj_step(self.model, d)
        if int(d.warning[bad].number) > before:
            said = f": {self.messages[-1].strip()}" if self.messages else ""
            return f"MuJoCo's acceleration became unstable (mjWARN_BADQACC{said})"
        if not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            return "the MuJoCo state is not a number"
        return None


def start_state(md, des0, initial_error, stiffness: float | None = None):
    """The start on the desired trajectory at t = 0: q2 = q2d(0) + the initial error, q1
    solved on the surface (projected from robot.yaml's guess); with ``stiffness`` (the soft
    contact's k) the contact point then sinks in until the spring carries f_d(0)
    (``press``); dq0 = X(q0) dq2d(0) (2.2), X in robot order like MuJoCo's qvel, so the
    start moves along the surface."""
    dep, ind = list(md.DEPENDENT), list(md.INDEPENDENT)
    q = np.zeros(md.N_JOINTS)
    q[ind] = des0[0]
    q[dep] = md.GUESS
    q = md.project(q)
    q[ind] = np.asarray(des0[0], dtype=float) + initial_error
    q = md.project(q)
    if stiffness is not None:
        q = press(md, q, np.asarray(des0[3], dtype=float), float(stiffness))
    dq = robot_order_X(md, q) @ np.asarray(des0[1], dtype=float)
    return q, dq


def press(md, q, f, stiffness: float, tol: float = 1e-12, max_iter: int = 20):
    """q with q1 moved (q2 kept) so that a contact spring of stiffness k carries the force
    f >= 0: the contact point sits |grad phi_i| f_i / k beyond surface i, i.e. phi_i(q) =
    -|grad phi_i|^2 f_i / k (f is the multiplier of phi, the normal force |grad phi_i| f_i).
    Newton on q1 with J1 = d phi / d q1; ValueError when it does not converge."""
    dep = list(md.DEPENDENT)
    q = np.array(q, dtype=float)
    f = np.maximum(np.asarray(f, dtype=float).reshape(-1), 0.0)  # a pull (f_d < 0) does not press
    for _ in range(max_iter):
        N = np.asarray(md.surface_frames(q)[0], dtype=float).reshape(3, -1)
        r = np.asarray(md.phi(q), dtype=float).reshape(-1) + np.sum(N * N, axis=0) * f / stiffness
        if np.abs(r).max() <= tol:
            return q
        q[dep] -= np.linalg.solve(np.atleast_2d(np.asarray(md.J1(q), dtype=float)), r)
    raise ValueError(f"no configuration presses the surface with f_d = {f.tolist()} N near q "
                     f"(|phi - target| = {np.abs(r).max():.3g} after {max_iter} Newton steps)")


__all__ = ["MujocoPlant", "surfaces_of", "check_supported", "require_mujoco", "start_state",
           "TOOL_RADIUS", "INSTALL_HINT"]
