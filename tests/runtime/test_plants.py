"""Plants for robots other than the LWR (issue 13, item 1): the Panda and the UR5 of
example-robot-data and a 6-DOF arm of capsules written by the test.

References share no code with the plant: Pinocchio on the URDF (every link frame at random
configurations, the tool Jacobian, the gravity torque), and MuJoCo's own constraint forces.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import itasc_spec
from itasc_spec.errors import SpecError
from itasc_spec.model import Model
from runtime.loop import joint_damping
from runtime.plant import Plant, make_plant
from runtime.plant_build import PlantWarning
from tests.conftest import ROOT
from tests.runtime import capsule_arm

EXAMPLES = ROOT / "specs" / "examples"
ROBOTS = ("panda_press", "ur5_surface", "capsule")


@pytest.fixture(scope="module")
def capsule_spec(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return capsule_arm.write_spec(tmp_path_factory.mktemp("capsule"))


def _model(name: str, capsule_spec: Path) -> Model:
    return itasc_spec.load(capsule_spec if name == "capsule" else EXAMPLES / f"{name}.yaml")


def _plant(model: Model, **kw: object) -> Plant:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlantWarning)
        return make_plant(model, **kw)  # type: ignore[arg-type]


def _pinocchio(model: Model) -> tuple[pin.Model, list[int]]:
    """Pinocchio's model of the URDF and, per spec joint, its index in Pinocchio's q (the
    joints off the chain, a gripper's, stay at 0, as the plant holds them)."""
    pm = pin.buildModelFromUrdf(model.spec.robot.urdf)
    idx = [pm.joints[pm.getJointId(j.name)].idx_q for j in model.spec.robot.joints]
    return pm, idx


def _pin_q(pm: pin.Model, idx: list[int], q: np.ndarray) -> np.ndarray:
    full = pin.neutral(pm)
    full[idx] = q
    return full


def _random_q(model: Model, rng: np.random.Generator) -> np.ndarray:
    joints = model.spec.robot.joints
    lo = np.array([max(j.lower, -np.pi) for j in joints])
    hi = np.array([min(j.upper, np.pi) for j in joints])
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("name", ROBOTS)
def test_every_link_frame_is_pinocchios(name: str, capsule_spec: Path) -> None:
    model = _model(name, capsule_spec)
    plant = _plant(model)
    pm, idx = _pinocchio(model)
    pd = pm.createData()
    base = model.spec.robot.base.matrix()
    links = [f.name for f in pm.frames if f.type == pin.FrameType.BODY]
    bodies = {plant.model.body(b).name for b in range(plant.model.nbody)}
    compared = [link for link in links if link in bodies]
    assert len(compared) >= plant.n + 1  # the base, every moving link, the tip
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(10):
        q = _random_q(model, rng)
        plant.reset(q)
        pin.framesForwardKinematics(pm, pd, _pin_q(pm, idx, q))
        for link in compared:
            ref = base @ pd.oMf[pm.getFrameId(link)].homogeneous
            b = plant.model.body(link).id
            worst = max(worst, np.abs(plant.data.xpos[b] - ref[:3, 3]).max())
            worst = max(worst, np.abs(plant.data.xmat[b].reshape(3, 3) - ref[:3, :3]).max())
    assert worst < 1e-9, worst


@pytest.mark.parametrize("name", ROBOTS)
def test_gravity_compensation_holds_the_pose(name: str, capsule_spec: Path) -> None:
    model = _model(name, capsule_spec)
    plant = _plant(model)
    pm, idx = _pinocchio(model)
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    K = np.array(model.spec.robot.joint_stiffness)
    plant.set_joint_impedance(K, joint_damping(plant, q0, K))
    for _ in range(round(1.0 / plant.dt)):
        plant.advance(q0)
    assert np.abs(plant.q - q0).max() < 1e-6
    np.testing.assert_allclose(plant.tau_ext_estimated(), 0.0, atol=1e-6)
    np.testing.assert_allclose(plant.tau_ext_true(), 0.0, atol=0)
    # the held torque is the URDF's gravity torque (Pinocchio), the limits its efforts
    pd = pm.createData()
    gravity = pin.computeGeneralizedGravity(pm, pd, _pin_q(pm, idx, plant.q))[idx]
    np.testing.assert_allclose(plant.tau_commanded(), gravity, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(plant.tau_limits, [j.effort for j in model.spec.robot.joints])


@pytest.mark.parametrize("name", ROBOTS)
def test_a_force_at_the_tool_is_sensed_as_its_joint_torques(name: str, capsule_spec: Path) -> None:
    model = _model(name, capsule_spec)
    pm, idx = _pinocchio(model)
    q0 = np.array(model.spec.robot.nominal_q)
    K = np.array(model.spec.robot.joint_stiffness)
    force = np.array([4.0, -3.0, 5.0])
    sensed = {}
    for sensing in ("true", "estimated"):
        plant = _plant(model, sensing=sensing)
        plant.reset(q0)
        plant.set_joint_impedance(K, joint_damping(plant, q0, K))
        plant.set_external_force(force)
        for _ in range(round(3.0 / plant.dt)):
            plant.advance(q0)
        assert np.abs(plant.qdot).max() < 1e-6  # at rest
        sensed[sensing] = plant.sense(None)
    # τ = J_pᵀ f, J_p of the tool point (the tip's Jacobian moved to it), Pinocchio
    pd = pm.createData()
    full = _pin_q(pm, idx, plant.q)
    tip = pm.getFrameId(model.spec.robot.tip)
    pin.framesForwardKinematics(pm, pd, full)
    J = pin.computeFrameJacobian(pm, pd, full, tip, pin.LOCAL_WORLD_ALIGNED)[:, idx]
    tool = pd.oMf[tip].homogeneous @ model.spec.robot.tool.matrix()  # type: ignore[union-attr]
    r = tool[:3, 3] - pd.oMf[tip].translation
    J_tool = J[:3] - pin.skew(r) @ J[3:]
    R = model.spec.robot.base.matrix()[:3, :3]
    expected = J_tool.T @ (R.T @ force)  # Pinocchio's world is the URDF root's
    np.testing.assert_allclose(sensed["true"], expected, rtol=0, atol=1e-6)
    np.testing.assert_allclose(sensed["estimated"], expected, rtol=0, atol=1e-5)
    # and the joints gave way by K⁻¹ τ (eq. 13): K (q0 − q) = −τ
    np.testing.assert_allclose(K * (q0 - plant.q), -expected, rtol=0, atol=1e-4)


def test_the_base_pose_moves_the_whole_robot(tmp_path: Path) -> None:
    spec = capsule_arm.write_spec(
        tmp_path, meshes=False, base="{xyz: [0.3, -0.2, 0.1], rpy: [0, 0, 0.7]}"
    )
    model = itasc_spec.load(spec)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlantWarning)  # cylinders: nothing made up
        plant = make_plant(model)
    pm, idx = _pinocchio(model)
    pd = pm.createData()
    q = np.array([0.3, -0.4, 0.9, 0.2, -0.5, 0.8])
    pin.framesForwardKinematics(pm, pd, _pin_q(pm, idx, q))
    expected = model.spec.robot.base.matrix() @ pd.oMf[pm.getFrameId("link6")].homogeneous
    np.testing.assert_allclose(plant.tip_pose(q), expected, rtol=0, atol=1e-12)
    geoms = [plant.model.geom(g).name for g in range(plant.model.ngeom)]
    assert not any("capsule" in g for g in geoms)  # the URDF's cylinders


def test_missing_meshes_fall_back_to_capsules_with_a_warning(tmp_path: Path) -> None:
    model = itasc_spec.load(capsule_arm.write_spec(tmp_path, meshes=True))
    with pytest.warns(PlantWarning, match=r"7 mesh file\(s\) cannot be found.*link1, link2") as w:
        plant = make_plant(model)
    assert len(w) == 1 and "\n" not in str(w[0].message)
    assert plant.warnings == [str(w[0].message)]
    m = plant.model
    capsules = [g for g in range(m.ngeom) if m.geom(g).name.endswith("_capsule0")]
    assert len(capsules) == 6  # base, link1 .. link5 (link6 is the flange: the tool's stylus)
    for g in capsules:
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
        assert m.geom_contype[g] == 1 and m.geom_conaffinity[g] == 0  # touches the world only


def test_panda_meshes_are_found_and_its_fingers_held() -> None:
    model = itasc_spec.load(EXAMPLES / "panda_press.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlantWarning)
        plant = make_plant(model)
    m = plant.model
    assert m.nmesh >= 9  # the collision STLs of example-robot-data
    assert m.njnt == 7 and plant.n == 7  # the fingers are fixed: only the chain moves
    assert plant.dt == pytest.approx(model.spec.control.period)


def test_ur5_runs_at_its_period() -> None:
    model = itasc_spec.load(EXAMPLES / "ur5_surface.yaml")
    plant = _plant(model)
    assert plant.dt == pytest.approx(0.002) and plant.substeps == 1
    assert plant.joint_names == tuple(j.name for j in model.spec.robot.joints)


# ------------------------------------------------------------------- a user's MJCF
def _write_mjcf(folder: Path, urdf: Path, edit: str = "") -> Path:
    """An MJCF of the capsule arm, as a user might bring: MuJoCo's reading of its URDF with a
    position actuator and a keyframe of its own (both replaced by the plant's)."""
    spec = mujoco.MjSpec.from_file(str(urdf))
    act = spec.add_actuator()
    act.name, act.target, act.trntype = "user_servo", "joint2", mujoco.mjtTrn.mjTRN_JOINT
    act.set_to_position(kp=100.0)
    key = spec.add_key()
    key.name, key.qpos, key.ctrl = "home", [0.0] * 6, [0.0]
    text = spec.to_xml()
    if edit:
        old, new = edit.split("->")
        text = text.replace(old, new)
    path = folder / "arm.xml"
    path.write_text(text, encoding="utf-8")
    return path


def test_a_user_mjcf_is_simulated_with_the_specs_joints(tmp_path: Path) -> None:
    urdf = capsule_arm.write_urdf(tmp_path, meshes=False)
    mjcf = _write_mjcf(tmp_path, urdf)
    spec = capsule_arm.write_spec(tmp_path, meshes=False, extra=f"runtime: {{mjcf: {mjcf.name}}}\n")
    model = itasc_spec.load(spec)
    assert model.spec.runtime.mjcf == str(mjcf)
    plant = make_plant(model)
    names = [plant.model.actuator(a).name for a in range(plant.model.nu)]
    assert names == [f"motor_joint{i}" for i in range(1, 7)]  # the user's servo replaced
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    K = np.array(model.spec.robot.joint_stiffness)
    plant.set_joint_impedance(K, joint_damping(plant, q0, K))
    for _ in range(500):
        plant.advance(q0)
    assert np.abs(plant.q - q0).max() < 1e-6


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ('name="joint4"->name="wrist_roll"', "has no joint 'joint4' of the spec's chain"),
        ("<mujoco->mujoco", "MuJoCo cannot load it"),
        ('pos="0 0 0.4"->pos="0 0 0.45"', "from the URDF's"),  # another robot: the frames
    ],
)
def test_a_bad_mjcf_is_one_located_line(tmp_path: Path, edit: str, message: str) -> None:
    urdf = capsule_arm.write_urdf(tmp_path, meshes=False)
    mjcf = _write_mjcf(tmp_path, urdf, edit)
    spec = capsule_arm.write_spec(tmp_path, meshes=False, extra=f"runtime:\n  mjcf: {mjcf.name}\n")
    model = itasc_spec.load(spec)
    with pytest.raises(SpecError, match=message) as info:
        make_plant(model)
    line = str(info.value)
    assert "\n" not in line and line.startswith(f"{spec}:") and "runtime.mjcf" in line
    # the command line: that line, exit status 2, no traceback
    out = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "plant", str(spec)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip() == f"error: {line}"


def test_a_missing_mjcf_is_the_specs_error(tmp_path: Path) -> None:
    spec = capsule_arm.write_spec(tmp_path, extra="runtime: {mjcf: nowhere.xml}\n")
    with pytest.raises(SpecError, match=r"runtime.mjcf: no such file 'nowhere.xml'"):
        itasc_spec.load(spec)
