"""RobotSpec -> MuJoCo MJCF: the robot as a MuJoCo plant with a soft tool contact.

The MJCF reproduces the spec's rigid-body model exactly: one body per joint, nested in
the robot's joint order, with ``pos``/``quat`` = the joint's placement in its parent's
joint frame, one hinge/slide joint about the spec's axis at the body origin, and
``<inertial pos=com mass fullinertia>`` copied from the spec (inertia about the COM in
the joint frame).  Nothing else carries mass: no joint limits; armature, joint damping
and friction loss only from the spec's joint friction (zero unless robot.yaml or the URDF
give it); inertias are never taken from geoms (``inertiafromgeom="false"``).  So
MuJoCo's M(q) and bias forces equal Pinocchio's model of the same spec (checked in
tests/test_mujoco_model.py).

The only collision geoms are a small sphere (the tool, ``TOOL_GEOM``) centred at the
contact point in the contact body, and the surfaces in the worldbody (``surface0``,
``surface1``, ...).  By default each surface geom is shifted by the tool radius
(a plane along its normal, a sphere's radius shrunk), so the tool sphere *touches*
exactly when the contact point lies on phi = 0; with a static normal force f the point
then sits f / stiffness beyond the surface.

Contact softness
----------------
MuJoCo's soft constraint, per contact row, gives the force
``f = (aref - a1) / R`` with ``aref = -b v - k d r`` (r: signed distance, v: its rate,
a1: its acceleration), ``R = (1 - d) / d * A_hat`` and, for ``solref = "-ks -bs"``,
``k = ks / dmax^2``, ``b = bs / dmax``.  With a constant impedance ``d = dmin = dmax``
(``solimp = "d d width 0.5 2"``) this is

    f = -ks / ((1 - d) A_hat) * r  -  bs / ((1 - d) A_hat) * v  -  d / ((1 - d) A_hat) * a1,

a linear spring-damper with an added mass ``d / ((1-d) A_hat)``.  ``A_hat`` is MuJoCo's
constant approximation of the contact's inverse mass (``body_invweight0`` of the tool's
body, evaluated by the compiler at q = 0), so the builder compiles the model once to read
it and writes ``ks = K (1 - d) A_hat``, ``bs = B (1 - d) A_hat``: the stiffness is
exactly K [N/m] at every configuration.  B = 2 zeta sqrt(K m_eff), with m_eff the
effective mass at the contact (1 / A_hat, or that of a given reference configuration).
The small impedance d (default 0.01) keeps the added mass at about 1 % of the effective
mass.  With friction (condim 3, elliptic cones) the normal row keeps this law while the
contact sticks.

Stability of the explicit contact spring is the caller's choice of timestep:
omega dt = sqrt(K / m_eff) dt should stay well below 1 (the default 0.2 ms is fine up to
K of about 1e6 N/m on a ~1 kg effective mass).
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ahcgen.description.schema import PRISMATIC, REVOLUTE, RobotSpec

from .mujoco_surfaces import Plane, Sphere, Surface, surface_from_phi

#: names of the geoms the contact force is read between
TOOL_GEOM = "tool"
SURFACE_PREFIX = "surface"

INTEGRATORS = ("RK4", "implicitfast", "implicit", "Euler")


@dataclass(frozen=True)
class Contact:
    """Contact softness and friction.  ``stiffness`` [N/m], ``damping_ratio`` of the
    contact mode (tool effective mass on the spring); ``friction`` None = frictionless
    (condim 1), else the Coulomb coefficient mu (condim 3, elliptic cone);
    ``impedance``: MuJoCo's constant d (see the module docstring)."""

    stiffness: float = 1.0e5
    damping_ratio: float = 1.0
    friction: float | None = None
    impedance: float = 0.01

    def __post_init__(self):
        if not (self.stiffness > 0 and math.isfinite(self.stiffness)):
            raise ValueError("contact stiffness must be positive [N/m]")
        if not (self.damping_ratio >= 0 and math.isfinite(self.damping_ratio)):
            raise ValueError("contact damping_ratio must be >= 0")
        if self.friction is not None and not (self.friction > 0 and math.isfinite(self.friction)):
            raise ValueError("friction must be a positive coefficient (or None)")
        if not 1e-4 <= self.impedance <= 0.9999:
            raise ValueError("impedance d must be in [1e-4, 0.9999]")


def mjcf_from_spec(spec: RobotSpec, surfaces: Sequence[Surface] = (),
                   contact: Contact | None = None, point=None, *,
                   timestep: float = 2e-4, integrator: str = "implicitfast",
                   tool_radius: float = 0.005, offset_surfaces: bool = True,
                   reference_q=None) -> str:
    """MJCF XML text of ``spec`` with the tool sphere and the surfaces.

    ``point``: ``(body, xyz)``: the contact body as a joint index (robot order) or a
    joint name, and the contact point in that joint's frame (for DH robots the joint
    frame of a modified-DH table is the link frame; URDF fixed frames: the frame's
    placement in its parent joint's frame).  Default: the last joint's origin.
    ``reference_q``: configuration whose effective contact mass sets the damping
    (default: q = 0, MuJoCo's own reference).
    Bodies are named after the joints (``body_<joint>``), joints keep their names."""
    import mujoco

    contact = contact or Contact()
    body, xyz = _contact_body(spec, point)
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}")
    if not timestep > 0:
        raise ValueError("timestep must be positive")
    if not tool_radius > 0:
        raise ValueError("tool_radius must be positive")
    for joint in spec.joints:
        _check_inertia(joint)
    surfaces = tuple(surfaces)
    for s in surfaces:
        if not isinstance(s, (Plane, Sphere)):
            raise ValueError(f"unsupported surface {s!r} (Plane or Sphere)")
        if isinstance(s, Sphere) and offset_surfaces and s.radius <= tool_radius:
            raise ValueError("sphere radius must exceed the tool radius")

    def build(solref: str) -> str:
        return _xml(spec, surfaces, contact, body, xyz, timestep, integrator, tool_radius,
                    offset_surfaces, solref)

    # first pass: MuJoCo's inverse-mass approximation A_hat of the tool body
    probe = mujoco.MjModel.from_xml_string(build("0.02 1"))
    bid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_BODY, _body_name(spec, body))
    a_hat = float(probe.body_invweight0[bid, 0])
    if not a_hat > 0:
        raise ValueError("the contact body has no translational mobility (A_hat = 0)")
    m_eff = 1.0 / a_hat
    if reference_q is not None:
        m_eff = _effective_mass(probe, bid, xyz, reference_q, surfaces)
    d = contact.impedance
    k = contact.stiffness
    b = 2.0 * contact.damping_ratio * math.sqrt(k * m_eff)
    ks, bs = k * (1.0 - d) * a_hat, b * (1.0 - d) * a_hat
    return build(f"{-ks!r} {-bs!r}")


def contact_force(model, data) -> float:
    """The normal force [N] between the tool sphere and the surfaces (0 without contact),
    summed over their contacts, from ``mj_contactForce`` (call after mj_forward/mj_step)."""
    import mujoco

    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TOOL_GEOM)
    total = 0.0
    wrench = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if tool not in (c.geom1, c.geom2) or c.efc_address < 0:
            continue
        other = c.geom2 if c.geom1 == tool else c.geom1
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, other) or ""
        if not name.startswith(SURFACE_PREFIX):
            continue
        mujoco.mj_contactForce(model, data, i, wrench)
        total += float(wrench[0])
    return total


def full_mass_matrix(model, data) -> np.ndarray:
    """Dense M(q) of the last mj_forward (MuJoCo 3: ``mj_fullM(m, dst, d.qM)``;
    MuJoCo 4: ``mj_fullM(m, d, dst)``)."""
    import mujoco

    dense = np.zeros((model.nv, model.nv))
    if hasattr(data, "qM"):
        mujoco.mj_fullM(model, dense, data.qM)
    else:
        mujoco.mj_fullM(model, data, dense)
    return dense


def tool_penetration(model, data) -> float:
    """Deepest penetration [m] of the tool sphere into a surface (>= 0)."""
    import mujoco

    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, TOOL_GEOM)
    depth = 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        if tool in (c.geom1, c.geom2):
            depth = max(depth, -float(c.dist))
    return depth


# ---------------------------------------------------------------------------------------


def _xml(spec, surfaces, contact, body, xyz, timestep, integrator, tool_radius,
         offset_surfaces, solref) -> str:
    root = ET.Element("mujoco", model=spec.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false",
                  boundmass="0", boundinertia="0", balanceinertia="false",
                  autolimits="true")
    option = ET.SubElement(root, "option", timestep=_num(timestep), integrator=integrator,
                           gravity=_vec(spec.gravity))
    if contact.friction is not None:
        option.set("cone", "elliptic")
    d = contact.impedance
    solimp = f"{d!r} {d!r} 0.001 0.5 2"
    condim = "1" if contact.friction is None else "3"
    mu = "0" if contact.friction is None else _num(contact.friction)
    geom_attrs = dict(condim=condim, friction=f"{mu} 0 0", solref=solref, solimp=solimp,
                      margin="0", gap="0")
    world = ET.SubElement(root, "worldbody")
    for i, s in enumerate(surfaces):
        name = f"{SURFACE_PREFIX}{i}"
        shift = tool_radius if offset_surfaces else 0.0
        if isinstance(s, Plane):
            n = np.asarray(s.normal)
            ET.SubElement(world, "geom", name=name, type="plane", size="0 0 1",
                          pos=_vec(n * (s.offset - shift)), quat=_vec(_quat_z_to(n)),
                          contype="1", conaffinity="1", **geom_attrs)
        else:
            ET.SubElement(world, "geom", name=name, type="sphere",
                          size=_num(s.radius - shift), pos=_vec(s.centre),
                          contype="1", conaffinity="1", **geom_attrs)
    parent = world
    for i, joint in enumerate(spec.joints):
        el = ET.SubElement(parent, "body", name=_body_name(spec, i),
                           pos=_vec(joint.translation),
                           quat=_vec(_mat_to_quat(np.asarray(joint.rotation, dtype=float))))
        inertia = joint.inertia
        ic = np.asarray(inertia.inertia_com, dtype=float)
        ET.SubElement(el, "inertial", pos=_vec(inertia.com), mass=_num(inertia.mass),
                      fullinertia=_vec([ic[0, 0], ic[1, 1], ic[2, 2],
                                        ic[0, 1], ic[0, 2], ic[1, 2]]))
        kind = {REVOLUTE: "hinge", PRISMATIC: "slide"}[joint.kind]
        ET.SubElement(el, "joint", name=joint.name, type=kind, pos="0 0 0",
                      # joint friction and rotor inertia (docs/theory.md section 10): MuJoCo's armature,
                      # viscous damping and dry friction loss (a constraint, not a smoothed sign)
                      axis=_vec(joint.axis), **_joint_friction(joint), limited="false")
        if i == body:
            ET.SubElement(el, "geom", name=TOOL_GEOM, type="sphere", size=_num(tool_radius),
                          pos=_vec(xyz), contype="1", conaffinity="1", **geom_attrs)
        parent = el
    actuator = ET.SubElement(root, "actuator")
    for joint in spec.joints:
        ET.SubElement(actuator, "motor", name=joint.name, joint=joint.name, gear="1")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def _joint_friction(joint) -> dict:
    """armature, damping, frictionloss attributes: "0" for a rigid joint (as before)."""
    return {key: (_num(x) if x else "0") for key, x in
            (("armature", joint.armature), ("damping", joint.viscous), ("frictionloss", joint.coulomb))}


def _check_inertia(joint) -> None:
    """MuJoCo refuses moving bodies without mass or with a singular / non-physical
    inertia (it cannot be padded without changing M(q)): say which joint."""
    inertia = joint.inertia
    ic = np.asarray(inertia.inertia_com, dtype=float)
    eig = np.linalg.eigvalsh(0.5 * (ic + ic.T))
    if not inertia.mass > 1e-12 or not eig[0] > 1e-12:
        raise ValueError(f"the body of joint {joint.name!r} has no positive mass and "
                         "inertia; MuJoCo needs both on every moving body")
    if eig[0] + eig[1] < eig[2] * (1.0 - 1e-9):
        raise ValueError(f"the inertia of joint {joint.name!r}'s body violates the "
                         "triangle inequality (MuJoCo refuses it)")


def _contact_body(spec: RobotSpec, point) -> tuple[int, tuple[float, float, float]]:
    if point is None:
        return spec.n - 1, (0.0, 0.0, 0.0)
    try:
        body, xyz = point
    except (TypeError, ValueError):
        raise ValueError("point must be a pair (joint index or name, [x, y, z])") from None
    if isinstance(body, str):
        if body not in spec.joint_names:
            raise ValueError(f"no joint named {body!r}")
        body = spec.joint_names.index(body)
    if isinstance(body, bool) or not isinstance(body, (int, np.integer)) \
            or not 0 <= body < spec.n:
        raise ValueError(f"contact body index must be in 0..{spec.n - 1}")
    p = np.asarray(xyz, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise ValueError("contact point must be a finite 3-vector")
    return int(body), tuple(float(v) for v in p)


def _effective_mass(model, bid, xyz, q, surfaces) -> float:
    """1 / (n' J M^-1 J' n) at q for the first surface's normal there (the mean over
    three directions when there is no surface)."""
    import mujoco

    data = mujoco.MjData(model)
    q = np.asarray(q, dtype=float)
    if q.shape != (model.nq,):
        raise ValueError(f"reference_q must have {model.nq} entries")
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    point = data.xpos[bid] + data.xmat[bid].reshape(3, 3) @ np.asarray(xyz)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jac(model, data, jac, None, point, bid)
    m_full = full_mass_matrix(model, data)
    a = jac @ np.linalg.solve(m_full, jac.T)
    if surfaces:
        s = surfaces[0]
        n = (np.asarray(s.normal) if isinstance(s, Plane)
             else (point - np.asarray(s.centre)) / np.linalg.norm(point - np.asarray(s.centre)))
        inv = float(n @ a @ n)
    else:
        inv = float(np.trace(a)) / 3.0
    if not inv > 0:
        raise ValueError("the contact point cannot move along the normal at reference_q")
    return 1.0 / inv


def _body_name(spec: RobotSpec, index: int) -> str:
    return f"body_{spec.joints[index].name}"


def _mat_to_quat(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(r)
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def _quat_z_to(n: np.ndarray) -> np.ndarray:
    """A quaternion rotating +z onto the unit vector n."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ n)
    if c < -1.0 + 1e-12:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, n)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v) -> str:
    return " ".join(repr(float(x)) for x in np.asarray(v, dtype=float).ravel())


__all__ = ["Plane", "Sphere", "Contact", "Surface", "surface_from_phi", "mjcf_from_spec",
           "contact_force", "full_mass_matrix", "tool_penetration", "TOOL_GEOM", "SURFACE_PREFIX"]
