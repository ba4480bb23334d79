"""ahcgen.simulate.mujoco_model: the MJCF reproduces the spec's dynamics exactly, and the
soft tool contact has the stiffness it was built with."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")
pin = pytest.importorskip("pinocchio")

from helpers import EXAMPLES, ROOT, write_variant  # noqa: E402

from ahcgen.description.load import load_robot  # noqa: E402
from ahcgen.description.pinocchio_model import to_pinocchio  # noqa: E402
from ahcgen.simulate.mujoco_model import (Contact, Plane, Sphere, contact_force,  # noqa: E402
                                          full_mass_matrix, mjcf_from_spec, surface_from_phi,
                                          tool_penetration)

#: the joint-space examples whose MJCF is checked
MJCF_EXAMPLES = {name: EXAMPLES[name] for name in ("planar3", "scara4", "ur6")}
PANDA_URDF = ROOT / "examples" / "panda" / "panda.urdf"
PANDA_READY = np.array([0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4])


def panda_spec(tmp_path: Path):
    """The Panda URDF through the ordinary loader (an explicit placeholder constraint:
    the MJCF builder reads only the joints and gravity)."""
    joints = [f"panda_joint{i}" for i in range(1, 8)]
    doc = {"name": "panda", "kinematics": {"urdf": {"file": "panda.urdf", "root": "panda_link0", "tip": "tool"}},
           "constraint": {"dependent": ["panda_joint4"], "omega": {"panda_joint4": "-2.4 + 0*panda_joint1"}},
           "trajectory": {"q2d": {j: "0" for j in joints if j != "panda_joint4"},
                          "lambda_d": {"panda_joint4": "1"}, "duration": 1.0, "dt": 0.001},
           "friction": {"from_urdf": False}}  # the rigid model: no damping/friction loss from <dynamics>
    return load_robot(write_variant(tmp_path, doc, filename="panda_mj.yaml", base=PANDA_URDF.parent))


def panda_tool_point() -> tuple[int, np.ndarray]:
    """The URDF frame `tool` as (joint index, point in that joint's frame)."""
    model = pin.buildModelFromUrdf(str(PANDA_URDF))
    frame = model.frames[model.getFrameId("tool")]
    return frame.parentJoint - 1, np.array(frame.placement.translation)


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    out = {name: load_robot(path) for name, path in MJCF_EXAMPLES.items()}
    out["panda"] = panda_spec(tmp_path_factory.mktemp("panda"))
    return out


def compiled(spec, surfaces=(), contact=None, point=None, **kw):
    model = mujoco.MjModel.from_xml_string(mjcf_from_spec(spec, surfaces, contact, point, **kw))
    return model, mujoco.MjData(model)


@pytest.mark.parametrize("name", ["planar3", "scara4", "ur6", "panda"])
def test_mass_matrix_and_gravity_equal_pinocchio(specs, name):
    spec = specs[name]
    model, data = compiled(spec, [Plane((0, 0, 1), -10.0)], Contact(), (spec.n - 1, (0, 0, 0)))
    assert model.nq == model.nv == spec.n
    assert np.all(model.dof_armature == 0) and np.all(model.dof_damping == 0)
    pmodel = to_pinocchio(spec)
    pdata = pmodel.createData()
    rng = np.random.default_rng(12)
    for _ in range(10):
        q = rng.uniform(-math.pi, math.pi, spec.n)
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        m_mj = full_mass_matrix(model, data)
        m_pin = pin.crba(pmodel, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert np.abs(m_mj - m_pin).max() <= 1e-9 * np.abs(m_pin).max()
        g_pin = pin.computeGeneralizedGravity(pmodel, pdata, q)
        assert np.abs(data.qfrc_bias - g_pin).max() <= 1e-9 * max(np.abs(g_pin).max(), 1.0)


def test_contact_geometry_and_attributes(specs):
    spec = specs["planar3"]
    xml = mjcf_from_spec(spec, [Plane((-1, 0, 0), -0.95)], Contact(stiffness=2e4), (2, (0.3, 0, 0)))
    assert 'condim="1"' in xml and 'integrator="implicitfast"' in xml
    model = mujoco.MjModel.from_xml_string(xml)
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "tool")
    assert model.geom_bodyid[tool] == 3 and model.geom_size[tool, 0] == 0.005
    np.testing.assert_allclose(model.geom_pos[tool], [0.3, 0, 0])
    assert model.geom_solref[tool, 0] < 0 and model.geom_solref[tool, 1] < 0
    # only the tool and the surface collide
    assert model.ngeom == 2
    rk4 = mujoco.MjModel.from_xml_string(mjcf_from_spec(
        spec, [Plane((-1, 0, 0), -0.95)], Contact(friction=0.4), (2, (0.3, 0, 0)),
        integrator="RK4", timestep=1e-4))
    assert rk4.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and rk4.opt.timestep == 1e-4
    assert rk4.geom_condim[tool] == 3 and rk4.geom_friction[tool, 0] == pytest.approx(0.4)
    assert rk4.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def press(spec, surface, point, q0, f_d, contact, seconds=2.0, damping=2.0):
    """Hold the robot with gravity compensation and push the contact point along -n with
    f_d (joint damping takes out the motion); returns (model, data, point position)."""
    model, data = compiled(spec, [surface], contact, point)
    pmodel = to_pinocchio(spec)
    pdata = pmodel.createData()
    body, xyz = point[0] + 1, np.asarray(point[1], dtype=float)
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))

    def contact_point():
        return data.xpos[body] + data.xmat[body].reshape(3, 3) @ xyz

    for _ in range(int(round(seconds / model.opt.timestep))):
        p = contact_point()
        mujoco.mj_jac(model, data, jac, None, p, body)
        n = (np.asarray(surface.normal) if isinstance(surface, Plane)
             else (p - np.asarray(surface.centre)) / np.linalg.norm(p - np.asarray(surface.centre)))
        g = pin.computeGeneralizedGravity(pmodel, pdata, data.qpos.copy())
        data.ctrl[:] = g - jac.T @ n * f_d - damping * data.qvel
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return model, data, contact_point()


def planar3_on_wall() -> np.ndarray:
    q1, q2 = 0.6, -0.9
    q3 = math.acos((0.95 - 0.5 * math.cos(q1) - 0.4 * math.cos(q1 + q2)) / 0.3) - q1 - q2
    return np.array([q1, q2, q3])


@pytest.mark.parametrize("stiffness", [2e4, 1e5])
def test_planar3_presses_wall_with_the_commanded_force(specs, stiffness):
    wall = surface_from_phi("x - 0.95", side=-1)
    model, data, p = press(specs["planar3"], wall, (2, (0.3, 0, 0)), planar3_on_wall(), 5.0,
                           Contact(stiffness=stiffness))
    f = contact_force(model, data)
    assert f == pytest.approx(5.0, rel=0.02)
    assert np.abs(data.qvel).max() < 1e-4
    # the point sits f / K beyond the wall (the surface geom is offset by the radius)
    assert p[0] - 0.95 == pytest.approx(f / stiffness, rel=0.02)
    assert tool_penetration(model, data) == pytest.approx(f / stiffness, rel=0.02)


def test_planar3_with_friction_keeps_the_normal_force(specs):
    wall = surface_from_phi("0.95 - x")
    model, data, _ = press(specs["planar3"], wall, (2, (0.3, 0, 0)), planar3_on_wall(), 5.0,
                           Contact(stiffness=5e4, friction=0.5))
    assert contact_force(model, data) == pytest.approx(5.0, rel=0.02)


def test_panda_presses_table(specs):
    spec = specs["panda"]
    body, xyz = panda_tool_point()
    assert body == 6 and xyz[2] == pytest.approx(0.107 + 0.1034)
    pmodel = to_pinocchio(spec)
    pdata = pmodel.createData()
    pin.forwardKinematics(pmodel, pdata, PANDA_READY)
    tip = pdata.oMi[body + 1].act(xyz)
    assert tip[2] == pytest.approx(0.4869, abs=1e-3)
    k = 1e5
    table = surface_from_phi(f"z - {float(tip[2])!r}")
    model, data, p = press(spec, table, (body, xyz), PANDA_READY, 10.0, Contact(stiffness=k),
                           seconds=1.5, damping=5.0)
    f = contact_force(model, data)
    assert f == pytest.approx(10.0, rel=0.02)
    assert tip[2] - p[2] == pytest.approx(f / k, rel=0.03)


def slider_spec(specs, mass=2.0):
    """A single vertical prismatic joint carrying a point-like mass (from planar3's spec
    object, replacing its joints)."""
    import dataclasses

    from ahcgen.description.schema import Inertia, Joint, PRISMATIC

    joint = Joint(name="z", kind=PRISMATIC, axis=(0.0, 0.0, 1.0),
                  rotation=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)),
                  translation=(0.0, 0.0, 0.0),
                  inertia=Inertia(mass=mass, com=(0.0, 0.0, 0.0),
                                  inertia_com=((1e-3, 0, 0), (0, 1e-3, 0), (0, 0, 1e-3))))
    return dataclasses.replace(specs["planar3"], name="slider", joints=(joint,),
                               gravity=(0.0, 0.0, -9.81))


@pytest.mark.parametrize("surface", [Plane((0, 0, 1), 0.0), Sphere((0.0, 0.0, -0.5), 0.5)],
                         ids=["plane", "sphere"])
def test_dropped_mass_rests_with_its_weight(specs, surface):
    spec = slider_spec(specs)
    k = 5e4
    model, data = compiled(spec, [surface], Contact(stiffness=k, damping_ratio=0.7), (0, (0, 0, 0)))
    data.qpos[:] = 0.01  # 1 cm above the surface
    for _ in range(int(1.5 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    weight = 2.0 * 9.81
    assert contact_force(model, data) == pytest.approx(weight, rel=1e-3)
    assert -data.qpos[0] == pytest.approx(weight / k, rel=0.02)
    assert abs(data.qvel[0]) < 1e-6


def test_contact_mode_has_the_built_stiffness_and_damping(specs):
    """Small oscillation of the slider about its resting point: the period is that of
    K on the mass (plus MuJoCo's ~1 % added mass d/(1-d) and the damping), and the
    logarithmic decrement gives back the damping ratio."""
    spec = slider_spec(specs)
    k, zeta, mass = 5e4, 0.05, 2.0
    model, data = compiled(spec, [Plane((0, 0, 1), 0.0)], Contact(stiffness=k, damping_ratio=zeta),
                           (0, (0, 0, 0)), timestep=1e-4, reference_q=[0.0])
    rest = -mass * 9.81 / k
    data.qpos[:] = rest - 2e-4
    z = np.empty(int(0.5 / model.opt.timestep))
    for i in range(z.size):
        mujoco.mj_step(model, data)
        z[i] = data.qpos[0] - rest
    assert z.max() + rest < 0  # never lifts off
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0)) * model.opt.timestep
    added = 1.0 + 0.01 / 0.99
    expected = 2 * math.pi * math.sqrt(mass * added / k) / math.sqrt(1 - zeta ** 2)
    assert np.diff(up).mean() == pytest.approx(expected, rel=5e-3)
    peaks = [z[i] for i in range(1, z.size - 1) if z[i - 1] < z[i] >= z[i + 1]]
    dec = math.log(peaks[0] / peaks[1])
    assert dec / math.sqrt(4 * math.pi ** 2 + dec ** 2) == pytest.approx(zeta, rel=0.05)


def test_massless_body_is_refused(specs):
    import dataclasses

    spec = specs["planar3"]
    joint = spec.joints[1]
    hollow = dataclasses.replace(joint, inertia=dataclasses.replace(
        joint.inertia, mass=0.0, inertia_com=((0, 0, 0), (0, 0, 0), (0, 0, 0))))
    bad = dataclasses.replace(spec, joints=(spec.joints[0], hollow, spec.joints[2]))
    with pytest.raises(ValueError, match="'q2'"):
        mjcf_from_spec(bad, [], Contact(), None)


def test_no_contact_gives_zero_force(specs):
    spec = slider_spec(specs)
    model, data = compiled(spec, [Plane((0, 0, 1), -1.0)], Contact(), (0, (0, 0, 0)))
    mujoco.mj_forward(model, data)
    assert data.ncon == 0 and contact_force(model, data) == 0.0


def test_point_by_joint_name_and_errors(specs):
    spec = specs["planar3"]
    a = mjcf_from_spec(spec, [], Contact(), ("q3", (0.3, 0, 0)))
    b = mjcf_from_spec(spec, [], Contact(), (2, (0.3, 0, 0)))
    assert a == b
    with pytest.raises(ValueError, match="no joint"):
        mjcf_from_spec(spec, [], Contact(), ("nope", (0, 0, 0)))
    with pytest.raises(ValueError, match="index"):
        mjcf_from_spec(spec, [], Contact(), (3, (0, 0, 0)))
    with pytest.raises(ValueError):
        Contact(stiffness=-1.0)
    with pytest.raises(ValueError, match="integrator"):
        mjcf_from_spec(spec, [], Contact(), None, integrator="verlet")


def test_surface_from_phi():
    plane = surface_from_phi("0.15*x - 0.1*y + 0.98*z - 0.33")
    n = np.array([0.15, -0.1, 0.98])
    np.testing.assert_allclose(plane.normal, n / np.linalg.norm(n))
    assert plane.offset == pytest.approx(0.33 / np.linalg.norm(n))
    flipped = surface_from_phi("x - 0.95", side=-1)
    assert flipped.normal == (-1.0, 0.0, 0.0) and flipped.offset == pytest.approx(-0.95)
    for phi in ["sqrt((x - 0.5)**2 + y**2 + (z - 0.2)**2) - 0.3",
                "(x - 0.5)**2 + y**2 + (z - 0.2)**2 - 0.09",
                "2*((x - 0.5)**2 + y**2 + (z - 0.2)**2) - 0.18"]:
        ball = surface_from_phi(phi)
        assert isinstance(ball, Sphere)
        np.testing.assert_allclose(ball.centre, [0.5, 0, 0.2], atol=1e-12)
        assert ball.radius == pytest.approx(0.3)
    for bad in ["x**2 + 2*y**2 - 1", "sin(x) - z", "x*y - 1", "3"]:
        with pytest.raises(ValueError):
            surface_from_phi(bad)
