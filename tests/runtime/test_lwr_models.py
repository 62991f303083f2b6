"""The LWR 4+ in its two forms (URDF for the compiler, MJCF for the simulator) and the plant.

References are independent of the code under test: Pinocchio on the URDF, a plain-NumPy
Denavit-Hartenberg product, and MuJoCo's own constraint forces.
"""

from __future__ import annotations

import logging
import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from runtime.models import build_lwr_mjcf
from runtime.plant import JOINT_NAMES, MODEL_PATH, LwrPlant
from tests.conftest import ROOT

URDF = ROOT / "itasc_spec" / "robots" / "lwr.urdf"

# Standard DH of the LWR 4+: T_{i-1,i} = Rz(q_i) Tz(d_i) Tx(a_i = 0) Rx(alpha_i)
DH_ALPHA = np.array([1, -1, -1, 1, 1, -1, 0]) * math.pi / 2
DH_D = np.array([0.3105, 0.0, 0.4, 0.0, 0.39, 0.0, 0.078])
Q_LIMIT = np.radians([170, 120, 170, 120, 170, 120, 170])
TAU_LIMIT = np.array([176, 176, 100, 100, 100, 38, 38], dtype=float)
QDOT_LIMIT = np.radians([110, 110, 128, 128, 204, 184, 184])
N_RANDOM = 25


def dh_flange(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for qi, alpha, d in zip(q, DH_ALPHA, DH_D, strict=True):
        c, s, ca, sa = math.cos(qi), math.sin(qi), math.cos(alpha), math.sin(alpha)
        T = T @ np.array(
            [[c, -s * ca, s * sa, 0.0], [s, c * ca, -c * sa, 0.0], [0.0, sa, ca, d], [0, 0, 0, 1]]
        )
    return T


def random_configurations(n: int, seed: int = 7) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-Q_LIMIT, Q_LIMIT, size=(n, 7))


def flange_down(x: float, z_flange: float) -> np.ndarray:
    """Planar (x-z) configuration with the flange at (x, 0, z_flange), pointing down (x < 0)."""
    a, b, c, shoulder = 0.4, 0.39, 0.078, 0.3105
    dx, dz = -x, z_flange + c - shoulder
    beta = math.acos((dx * dx + dz * dz - a * a - b * b) / (2 * a * b))
    phi1 = math.atan2(dx, dz) - math.atan2(b * math.sin(beta), a + b * math.cos(beta))
    phi2 = phi1 + beta  # tilt of the forearm from the vertical, towards -x
    return np.array([0.0, phi1, 0.0, phi1 - phi2, 0.0, math.pi - phi2, 0.0])


@pytest.fixture(scope="module")
def pin_model() -> pin.Model:
    return pin.buildModelFromUrdf(str(URDF))


@pytest.fixture(scope="module")
def mj_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(MODEL_PATH))


def flange_jacobian(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """6×7 Jacobian of the flange, linear part = velocity of the flange point, world axes."""
    data = model.createData()
    return pin.computeFrameJacobian(
        model, data, q, model.getFrameId("lwr_link_ee"), pin.LOCAL_WORLD_ALIGNED
    )


# ----------------------------------------------------------------------------- (a) the URDF
def test_urdf_loads_in_pinocchio(pin_model: pin.Model) -> None:
    assert pin_model.nq == pin_model.nv == 7
    assert list(pin_model.names)[1:] == list(JOINT_NAMES)
    assert pin_model.existFrame("lwr_base_link") and pin_model.existFrame("lwr_link_ee")
    np.testing.assert_allclose(pin_model.lowerPositionLimit, -Q_LIMIT, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pin_model.upperPositionLimit, Q_LIMIT, rtol=0, atol=1e-15)
    np.testing.assert_allclose(pin_model.effortLimit, TAU_LIMIT, rtol=0, atol=0)
    np.testing.assert_allclose(pin_model.velocityLimit, QDOT_LIMIT, rtol=0, atol=1e-15)


def test_spec_joints_carry_the_datasheet_velocity_limits() -> None:
    """What the generated controllers flag (VELOCITY_LIMIT) is the datasheet's 110…184 deg/s."""
    import itasc_spec
    from tests.conftest import CYLINDER_SPEC

    joints = itasc_spec.load(CYLINDER_SPEC).spec.robot.joints
    np.testing.assert_allclose([j.velocity for j in joints], QDOT_LIMIT, rtol=0, atol=1e-15)


def test_urdf_loads_in_yourdfpy() -> None:
    logging.getLogger("yourdfpy").setLevel(logging.ERROR)
    urdf = yourdfpy.URDF.load(str(URDF))
    assert urdf.base_link == "lwr_base_link"
    revolute = [j for j in urdf.robot.joints if j.type == "revolute"]
    assert [j.name for j in revolute] == list(JOINT_NAMES)
    for j, q_lim, tau_lim, v_lim in zip(revolute, Q_LIMIT, TAU_LIMIT, QDOT_LIMIT, strict=True):
        assert j.limit is not None
        assert j.limit.lower == pytest.approx(-q_lim, abs=1e-15)
        assert j.limit.upper == pytest.approx(q_lim, abs=1e-15)
        assert j.limit.effort == tau_lim
        assert j.limit.velocity == pytest.approx(v_lim, abs=1e-15)
    assert urdf.get_transform("lwr_link_ee", "lwr_base_link")[2, 3] == pytest.approx(1.1785)


def test_urdf_origins_are_exact_for_symbolic_code() -> None:
    """Axes are "0 0 1" and every rpy is 0 or ±pi/2 written to full double precision."""
    for joint in ET.parse(URDF).getroot().iter("joint"):
        origin = joint.find("origin")
        assert origin is not None
        for value in origin.get("rpy", "0 0 0").split():
            assert value in ("0", "1.5707963267948966", "-1.5707963267948966"), joint.get("name")
        if joint.get("type") == "revolute":
            axis = joint.find("axis")
            assert axis is not None and axis.get("xyz") == "0 0 1"


# ----------------------------------------------------------------------- (b) the kinematics
def test_flange_at_zero_is_straight_up(pin_model: pin.Model) -> None:
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, np.zeros(7))
    T = data.oMf[pin_model.getFrameId("lwr_link_ee")]
    np.testing.assert_allclose(T.translation, [0.0, 0.0, 1.1785], rtol=0, atol=1e-12)
    np.testing.assert_allclose(T.rotation, np.eye(3), rtol=0, atol=1e-12)


def test_urdf_matches_dh_table(pin_model: pin.Model) -> None:
    data = pin_model.createData()
    fid = pin_model.getFrameId("lwr_link_ee")
    for q in random_configurations(N_RANDOM):
        pin.framesForwardKinematics(pin_model, data, q)
        np.testing.assert_allclose(data.oMf[fid].homogeneous, dh_flange(q), rtol=0, atol=1e-12)


def test_joint_axes_at_zero_match_public_lwr_urdfs(pin_model: pin.Model) -> None:
    """+z, -y, +z, +y, +z, -y, +z in the base frame (CentroEPiaggio / ISIR kuka-lwr URDFs)."""
    data = pin_model.createData()
    pin.forwardKinematics(pin_model, data, np.zeros(7))
    axes = np.array([data.oMi[i].rotation[:, 2] for i in range(1, 8)])
    expected = [[0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1]]
    np.testing.assert_allclose(axes, expected, rtol=0, atol=1e-15)


# ------------------------------------------------------------------ (c) URDF versus MJCF
def test_mjcf_is_generated_from_urdf() -> None:
    assert build_lwr_mjcf.render(URDF) == MODEL_PATH.read_text(encoding="utf-8"), (
        "runtime/models/lwr.xml is stale: run python runtime/models/build_lwr_mjcf.py"
    )


def test_mjcf_and_urdf_poses_agree(pin_model: pin.Model, mj_model: mujoco.MjModel) -> None:
    pdata, mdata = pin_model.createData(), mujoco.MjData(mj_model)
    site = mj_model.site("ee_site").id
    fid = pin_model.getFrameId("lwr_link_ee")
    for q in random_configurations(N_RANDOM, seed=11):
        pin.framesForwardKinematics(pin_model, pdata, q)
        mdata.qpos[:] = q
        mujoco.mj_kinematics(mj_model, mdata)
        T = pdata.oMf[fid]
        np.testing.assert_allclose(mdata.site_xpos[site], T.translation, rtol=0, atol=1e-9)
        np.testing.assert_allclose(
            mdata.site_xmat[site].reshape(3, 3), T.rotation, rtol=0, atol=1e-9
        )
        for i, name in enumerate(JOINT_NAMES, start=1):  # every link frame, not only the tip
            body = mj_model.joint(name).bodyid[0]
            np.testing.assert_allclose(mdata.xpos[body], pdata.oMi[i].translation, atol=1e-9)
            np.testing.assert_allclose(
                mdata.xmat[body].reshape(3, 3), pdata.oMi[i].rotation, atol=1e-9
            )


def test_mjcf_and_urdf_inertias_agree(pin_model: pin.Model, mj_model: mujoco.MjModel) -> None:
    total = 0.0
    for i, name in enumerate(JOINT_NAMES, start=1):
        body = mj_model.joint(name).bodyid[0]
        inertia = pin_model.inertias[i]
        flat = np.zeros(9)
        mujoco.mju_quat2Mat(flat, mj_model.body_iquat[body])
        rot = flat.reshape(3, 3)
        mj_inertia = rot @ np.diag(mj_model.body_inertia[body]) @ rot.T  # about CoM, body axes
        assert mj_model.body_mass[body] == pytest.approx(inertia.mass, abs=1e-12)
        np.testing.assert_allclose(mj_model.body_ipos[body], inertia.lever, rtol=0, atol=1e-12)
        np.testing.assert_allclose(mj_inertia, inertia.inertia, rtol=0, atol=1e-12)
        total += inertia.mass
    assert total == pytest.approx(14.4)  # + 2.0 kg base = 16.4 kg, datasheet: ~16 kg
    assert mj_model.body("lwr_link_ee").mass[0] == 0.0


def test_mjcf_dynamics_are_urdf_dynamics_plus_armature(
    pin_model: pin.Model, mj_model: mujoco.MjModel
) -> None:
    """M_mujoco(q) = M_pinocchio(q) + diag(rotor inertia); g(q) identical."""
    pdata, mdata = pin_model.createData(), mujoco.MjData(mj_model)
    armature = mj_model.dof_armature
    assert np.all(armature > 0)
    for q in random_configurations(5, seed=3):
        mdata.qpos[:] = q
        mdata.qvel[:] = 0.0
        mujoco.mj_forward(mj_model, mdata)
        M = np.zeros((7, 7))
        mujoco.mj_fullM(mj_model, mdata, M)
        M_pin = pin.crba(pin_model, pdata, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(M, M_pin + np.diag(armature), rtol=0, atol=1e-12)
        g_pin = pin.computeGeneralizedGravity(pin_model, pdata, q)
        np.testing.assert_allclose(mdata.qfrc_bias, g_pin, rtol=0, atol=1e-11)


def test_mjcf_actuators_and_table(mj_model: mujoco.MjModel) -> None:
    assert mj_model.opt.timestep == 0.001
    np.testing.assert_allclose(mj_model.opt.gravity, [0, 0, -9.81])
    np.testing.assert_array_equal(mj_model.actuator_ctrlrange[:, 1], TAU_LIMIT)
    np.testing.assert_array_equal(mj_model.actuator_ctrlrange[:, 0], -TAU_LIMIT)
    np.testing.assert_allclose(mj_model.jnt_range[:, 1], Q_LIMIT, rtol=0, atol=1e-15)
    table = mj_model.geom("table")
    assert table.pos[2] + table.size[2] == pytest.approx(build_lwr_mjcf.TABLE_TOP_Z)
    assert table.pos[0] - table.size[0] == pytest.approx(-1.4)
    assert table.pos[0] + table.size[0] == pytest.approx(-0.3)
    assert table.size[1] == pytest.approx(0.6)


# --------------------------------------------------------------------------- (d) the plant
K_Q = np.full(7, 1000.0)  # [N m/rad]
D_Q = np.full(7, 50.0)  # [N m s/rad]
Q0 = np.array([0.3, 0.6, -0.4, -1.2, 0.5, 0.8, -0.3])


def test_plant_holds_under_gravity() -> None:
    plant = LwrPlant()
    plant.reset(Q0)
    while plant.time < 1.0 - 1e-9:
        plant.step(Q0, K_Q, D_Q)
    assert plant.time == pytest.approx(1.0)
    assert np.abs(plant.q - Q0).max() < 1e-3
    np.testing.assert_allclose(plant.tau_ext_estimated(), 0.0, atol=1e-9)
    np.testing.assert_allclose(plant.tau_commanded(), plant.gravity_torque(), atol=1e-6)


def test_plant_tip_pose_is_urdf_flange(pin_model: pin.Model) -> None:
    plant = LwrPlant()
    plant.reset(Q0)
    data = pin_model.createData()
    pin.framesForwardKinematics(pin_model, data, Q0)
    T = data.oMf[pin_model.getFrameId("lwr_link_ee")].homogeneous
    np.testing.assert_allclose(plant.tip_pose(), T, rtol=0, atol=1e-9)


def test_external_force_at_flange(pin_model: pin.Model) -> None:
    plant = LwrPlant()
    plant.reset(Q0)
    force = np.array([0.0, 0.0, -10.0])
    plant.set_external_wrench(force)
    plant.step(Q0, K_Q, D_Q)
    # right after the push, the estimate also sees the arm's inertia (the paper's remark)
    transient_error = np.abs(plant.tau_ext_estimated() - plant.tau_ext_true()).max()
    while plant.time < 3.0:
        plant.step(Q0, K_Q, D_Q)
    q = plant.q
    tau_f = flange_jacobian(pin_model, q)[:3].T @ force
    assert np.abs(plant.qdot).max() < 1e-7
    np.testing.assert_allclose(plant.tau_ext_true(), tau_f, rtol=0, atol=1e-6)
    np.testing.assert_allclose(plant.tau_ext_estimated(), tau_f, rtol=0, atol=1e-5)
    # the force acts at the flange point: the joint springs balance exactly J^T f
    np.testing.assert_allclose(K_Q * (Q0 - q), -tau_f, rtol=0, atol=1e-5)
    assert transient_error > 1.0


def test_external_wrench_with_torque(pin_model: pin.Model) -> None:
    plant = LwrPlant()
    plant.reset(Q0)
    force, torque = np.array([3.0, -2.0, 1.0]), np.array([0.2, 0.1, -0.3])
    plant.set_external_wrench(force, torque)
    for _ in range(3000):
        plant.step(Q0, K_Q, D_Q)
    J = flange_jacobian(pin_model, plant.q)
    expected = J.T @ np.concatenate([force, torque])
    np.testing.assert_allclose(plant.tau_ext_true(), expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(K_Q * (Q0 - plant.q), -expected, rtol=0, atol=1e-5)


def test_pressing_on_the_table(pin_model: pin.Model) -> None:
    """Flange pointing down on the table, pushed by 20 N: contact torques are Jᵀ f_contact."""
    plant = LwrPlant()
    top = plant.table_top_z
    assert top == pytest.approx(0.3)
    q0 = flange_down(-0.6, top + 0.002)
    np.testing.assert_allclose(plant.tip_pose(q0)[:3, 3], [-0.6, 0.0, top + 0.002], atol=1e-12)
    plant.reset(q0)
    plant.set_external_wrench([0.0, 0.0, -20.0])
    for _ in range(3000):
        plant.step(q0, K_Q, D_Q)
    assert plant.data.ncon >= 1
    contact = plant.contact_force_world()
    # the table carries the push, less what the joint springs (set 2 mm higher) lift
    assert 5.0 < contact[2] < 20.0
    assert abs(plant.tip_pose()[2, 3] - top) < 1e-4
    # no joint limit is active, so MuJoCo's constraint torque is the contact torque
    np.testing.assert_allclose(
        plant.tau_ext_true(),
        plant.data.qfrc_constraint + flange_jacobian(pin_model, plant.q)[:3].T @ [0, 0, -20.0],
        rtol=0,
        atol=1e-6,
    )
    np.testing.assert_allclose(plant.tau_ext_estimated(), plant.tau_ext_true(), atol=1e-3)


def test_torque_saturates_at_limits() -> None:
    plant = LwrPlant()
    plant.reset(np.zeros(7))
    plant.step(np.full(7, 1.0), 1e5, 0.0)
    np.testing.assert_allclose(plant.tau_commanded(), TAU_LIMIT)


def test_plant_rejects_bad_shapes() -> None:
    plant = LwrPlant()
    with pytest.raises(ValueError, match=r"q_cmd must have shape \(7,\)"):
        plant.step(np.zeros(6), K_Q, D_Q)
    with pytest.raises(ValueError, match="K_q must be"):
        plant.step(np.zeros(7), np.ones(3), D_Q)


def test_torque_sensor_is_link_side_rnea(pin_model: pin.Model) -> None:
    """In motion the sensor reads the URDF's link dynamics (no rotor inertia): RNEA(q, q̇, q̈)."""
    plant = LwrPlant()
    data = pin_model.createData()
    plant.reset(Q0, qdot0=np.full(7, 0.8))
    worst_leak = 0.0
    for k in range(200):
        q, qdot = plant.q, plant.qdot
        plant.step(Q0 + 0.3 * math.sin(0.01 * k), 300.0, 5.0)
        qddot = (plant.qdot - qdot) / plant.dt
        tau_link = pin.rnea(pin_model, data, q, qdot, qddot)
        np.testing.assert_allclose(plant.tau_measured(), tau_link, rtol=0, atol=1e-9)
        np.testing.assert_allclose(plant.tau_ext_true(), 0.0, atol=0)
        worst_leak = max(worst_leak, np.abs(plant.tau_ext_estimated()).max())
    assert worst_leak > 1.0  # no external force, yet the estimate sees the arm's inertia
