"""The environment from the spec's objects (issue 13, item 2): contact surfaces whose measured
static stiffness is the spec's compliance (times the scenario's scale), with their friction,
and the closed loop of a robot the project has never seen pressing on one.

The stiffness is measured as the robot feels it: the contact force MuJoCo computes over the
tool point's penetration into the undeformed surface, at rest.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model
from itasc_spec.spec.schema import Pose
from runtime.backends import make_controller
from runtime.environment import Surface
from runtime.loop import joint_damping, run
from runtime.plant import Plant, make_plant
from runtime.plant_build import PlantWarning
from runtime.scenario import Profile, Ref, Scenario, Segment
from tests.conftest import ROOT
from tests.runtime import capsule_arm

GAP = 0.001  # [m] the tool above the table at nominal_q


def _capsule(folder: Path, compliance: str = "[1.0e-5, 2.0e-5, 2.0e-4, 0, 0, 0]") -> Model:
    spec = capsule_arm.write_spec(folder, meshes=False, gap=GAP, compliance=compliance)
    return itasc_spec.load(spec)


def _held(model: Model, surfaces: list[Surface]) -> Plant:
    plant = make_plant(model, surfaces)
    q0 = np.array(model.spec.robot.nominal_q)
    plant.q_nominal = q0  # type: ignore[attr-defined]
    plant.reset(q0)
    K = np.array(model.spec.robot.joint_stiffness)
    plant.set_joint_impedance(K, joint_damping(plant, q0, K))
    return plant


def _settle(plant: Plant, force: np.ndarray, seconds: float = 2.0) -> None:
    """Hold ``nominal_q`` (the joint impedance's set-point) under ``force`` at the tool."""
    plant.set_external_force(force)
    for _ in range(round(seconds / plant.dt)):
        plant.advance(plant.q_nominal)  # type: ignore[attr-defined]
    assert np.abs(plant.qdot).max() < 1e-5  # at rest


def _normal_stiffness(plant: Plant, surface_z: float, loads: tuple[float, ...]) -> list[float]:
    out = []
    for load in loads:
        _settle(plant, np.array([0.0, 0.0, -load]))
        assert plant.data.ncon == 1  # the tool's end, nothing else
        force = plant.contact_force_world()[2]  # on the arm, up
        out.append(force / (surface_z - plant.tool_position()[2]))
    return out


@pytest.mark.parametrize("scale", [1.0, 3.0])
def test_the_normal_stiffness_is_the_specs(tmp_path: Path, scale: float) -> None:
    model = _capsule(tmp_path)
    plant = _held(model, [Surface("table", "plane", (0.2, 0.2), compliance_scale=scale)])
    surface_z = model.spec.objects[0].pose.xyz[2]
    measured = _normal_stiffness(plant, surface_z, (20.0, 40.0, 80.0))
    target = 1.0 / (scale * 2.0e-4)  # eq. 15's compliance along the table's z, scaled
    np.testing.assert_allclose(measured, target, rtol=0.01)


def test_the_tangential_stiffness_is_the_specs_until_it_slides(tmp_path: Path) -> None:
    model = _capsule(tmp_path)
    plant = _held(model, [Surface("table", "plane", (0.2, 0.2), friction=0.5)])
    _settle(plant, np.array([0.0, 0.0, -60.0]))
    x0, f0 = plant.tool_position().copy(), plant.contact_force_world().copy()
    normal = f0[2]
    for push, axis, stiffness in ((6.0, 0, 1e5), (6.0, 1, 5e4)):
        force = np.array([0.0, 0.0, -60.0])
        force[axis] = push
        _settle(plant, force)
        moved = plant.tool_position()[axis] - x0[axis]
        friction = plant.contact_force_world()[axis] - f0[axis]
        assert abs(friction) < 0.5 * normal  # inside the cone: it sticks
        assert -friction / moved == pytest.approx(stiffness, rel=0.01)
        _settle(plant, np.array([0.0, 0.0, -60.0]))
    # beyond μ·N the tool slides along the table
    plant.set_external_force(np.array([0.6 * 60.0 + 30.0, 0.0, -60.0]))
    start = plant.tool_position()[0]
    for _ in range(300):
        plant.advance(plant.q_nominal)  # type: ignore[attr-defined]
    assert plant.tool_position()[0] - start > 5e-3
    f = plant.contact_force_world()
    assert abs(f[0]) <= 0.5 * f[2] * 1.01  # Coulomb: |f_t| <= μ f_n


def test_a_curved_surface_the_ur5_pipe() -> None:
    model = itasc_spec.load(ROOT / "specs" / "examples" / "ur5_surface.yaml")
    # the pipe's axis is the object's x: a cylinder turned onto it, 0.15 to 0.85 m along it
    pipe = Surface("pipe", "cylinder", (0.09, 0.35), Pose((0.5, 0.0, 0.0), (0.0, math.pi / 2, 0.0)))
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlantWarning)
        plant = _held(model, [pipe])
    top = model.spec.objects[0].pose.xyz[2] + 0.09
    measured = _normal_stiffness(plant, top, (50.0, 150.0))
    np.testing.assert_allclose(measured, 1.0 / 1.0e-5, rtol=0.01)


def test_the_mount_is_the_specs_compliance_matrix(tmp_path: Path) -> None:
    """A full (rotated) compliance, translations and rotations: a wrench at the object's origin
    displaces it by C w."""
    rot = np.array([[0.8, -0.6, 0.0], [0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    c = np.zeros((6, 6))
    c[:3, :3] = rot @ np.diag([2e-4, 5e-5, 1e-4]) @ rot.T
    c[3:, 3:] = rot.T @ np.diag([1e-2, 2e-2, 0.0]) @ rot  # rigid about one axis
    rows = ", ".join("[" + ", ".join(f"{v:.12g}" for v in row) + "]" for row in c)
    model = _capsule(tmp_path, compliance=f"[{rows}]")
    plant = _held(model, [Surface("table", "box", (0.2, 0.2, 0.05), friction=0.3)])
    m, d = plant.model, plant.data
    body = m.body("surface_table").id
    assert m.nv == plant.n + 5  # three slides, two hinges
    wrench = np.array([3.0, -2.0, 4.0, 0.05, -0.02, 0.03])  # in the object frame
    R = model.spec.objects[0].pose.matrix()[:3, :3]
    d.xfrc_applied[body, :3], d.xfrc_applied[body, 3:] = R @ wrench[:3], R @ wrench[3:]
    plant.reset(np.array(model.spec.robot.nominal_q))  # clears the arm's wrench, not this
    d.xfrc_applied[body, :3], d.xfrc_applied[body, 3:] = R @ wrench[:3], R @ wrench[3:]
    for _ in range(3000):
        plant.advance(np.array(model.spec.robot.nominal_q))
    origin = model.spec.objects[0].pose.matrix()
    moved = R.T @ (d.xpos[body] - origin[:3, 3])
    turned = d.xmat[body].reshape(3, 3) @ R.T
    angle = 0.5 * np.array(
        [turned[2, 1] - turned[1, 2], turned[0, 2] - turned[2, 0], turned[1, 0] - turned[0, 1]]
    )
    np.testing.assert_allclose(
        moved, c[:3, :3] @ wrench[:3], rtol=0, atol=2e-3 * np.abs(moved).max()
    )
    np.testing.assert_allclose(
        R.T @ angle, c[3:, 3:] @ wrench[3:], rtol=0, atol=2e-3 * np.abs(angle).max()
    )


def test_a_compliant_surface_rests_at_the_objects_pose(tmp_path: Path) -> None:
    model = _capsule(tmp_path)
    plant = make_plant(model, [Surface("table", "box", (0.2, 0.2, 0.05))])
    plant.reset(np.array(model.spec.robot.nominal_q))
    plant.set_joint_impedance(0.0, 0.0)
    for _ in range(1000):  # the arm falls (no stiffness); the table stays
        plant.advance(np.zeros(plant.n))
    assert np.abs(plant.data.qpos[plant.n :]).max() < 1e-9


def test_a_rigid_object_is_a_static_surface(tmp_path: Path) -> None:
    model = _capsule(tmp_path, compliance="[0, 0, 0, 0, 0, 0]")
    plant = make_plant(model, [Surface("table")])
    assert plant.model.nv == plant.n  # no mount
    assert plant.model.geom("surface_table_geom").type == 0  # a plane


@pytest.mark.parametrize(
    ("surface", "key", "message"),
    [
        (Surface("desk"), "object", "the spec has no object 'desk'; valid: table"),
        (Surface("table", "cone"), "shape", "unknown shape 'cone'"),
        (Surface("table", "box", (0.1, 0.2)), "size", "is not a size of a box"),
        (Surface("table", friction=-1.0), "friction", "not a friction coefficient"),
        (Surface("table", compliance_scale=0.0), "compliance_scale", "is not a scale"),
    ],
)
def test_a_bad_surface_is_one_located_line(
    tmp_path: Path, surface: Surface, key: str, message: str
) -> None:
    model = _capsule(tmp_path)
    from dataclasses import replace

    where = Location("scenario.yaml", 7, 5)
    with pytest.raises(SpecError, match=message) as info:
        make_plant(model, [replace(surface, loc=where, key="surfaces[0]")])
    assert str(info.value).startswith(f"scenario.yaml:7:5: surfaces[0].{key}: ")


def test_a_coupled_compliance_is_refused(tmp_path: Path) -> None:
    c = np.diag([1e-4, 1e-4, 1e-4, 1e-2, 1e-2, 1e-2])
    c[0, 4] = c[4, 0] = 1e-4
    rows = ", ".join("[" + ", ".join(f"{v:g}" for v in row) + "]" for row in c)
    model = _capsule(tmp_path, compliance=f"[{rows}]")
    with pytest.raises(SpecError, match="couples translations and rotations"):
        make_plant(model, [Surface("table")])


def test_a_new_robot_presses_on_its_table(tmp_path: Path) -> None:
    """The new user's path: a URDF the project has never seen (written here), its spec, the
    environment, the generated controller in the loop: 10 N on the table within 0.5 N."""
    spec = capsule_arm.write_spec(tmp_path, meshes=True, gap=0.005)
    model = itasc_spec.load(spec)
    # a slippery table (μ = 0.1): a tangential force on the tool, held by friction on the
    # position-controlled x, enters the force loop through 𝔆_y's x-z coupling (eq. 25
    # regulates row z of 𝔆_y (τ_d − τ), not τ_z alone): with μ = 1 the press settles ~1 N low
    table = Surface("table", "box", (0.2, 0.2, 0.05), friction=0.1)
    with pytest.warns(PlantWarning, match="capsules along the link"):
        plant = make_plant(model, [table])
    scenario = Scenario(
        title="press",
        spec=spec,
        duration=3.0,
        # press down: the force on the table along its -z
        forces=(Profile(Ref("z"), (Segment("hold", 0.0, -10.0),)),),
    )
    controller = make_controller(model, "casadi", tmp_path / "build")
    log = run(model, scenario, controller, plant)
    late = log.t > 2.0
    contact = log.f_contact[late, 2]  # on the arm, up
    assert np.abs(contact - 10.0).max() < 0.5
    z = model.rows[[r.name for r in model.rows].index("z")].index
    assert np.abs(log.tau_y[late, z] + 10.0).max() < 0.5  # what the controller sees
    assert not log.status[late].any()


def test_a_scenario_writes_its_surfaces_as_yaml(tmp_path: Path) -> None:
    from itasc_spec.spec.yaml_source import read_yaml
    from runtime.environment import read_surface

    model = _capsule(tmp_path)
    path = tmp_path / "scenario.yaml"
    path.write_text(
        "surfaces:\n"
        "  - object: table\n"
        "    shape: box\n"
        "    size: [0.2, 0.2, 0.05]\n"
        "    offset: {xyz: [0, 0, 0]}\n"
        "    friction: 0.4\n"
        "    compliance_scale: [1, 1, 3, 1, 1, 1]\n"
        "  - {object: table, shape: cone}\n",
        encoding="utf-8",
    )
    root, _ = read_yaml(path)
    good, bad = (
        read_surface(n, f"surfaces[{i}]") for i, n in enumerate(root.value["surfaces"].value)
    )
    assert good == Surface("table", "box", (0.2, 0.2, 0.05), Pose(), 0.4, (1, 1, 3, 1, 1, 1))
    plant = make_plant(model, [good])
    assert plant.model.geom("surface_table_geom").friction[0] == pytest.approx(0.4)
    with pytest.raises(SpecError) as info:
        make_plant(model, [bad])
    assert str(info.value).startswith(f"{path}:8:28: surfaces[1].shape: unknown shape 'cone'")


def test_the_lwr_keeps_its_model_and_takes_surfaces() -> None:
    model = itasc_spec.load(ROOT / "specs" / "cylinder_lwr.yaml")
    bare, with_ball = make_plant(model), make_plant(model, [Surface("cylinder", "sphere", (0.05,))])
    assert bare.model.nv == with_ball.model.nv == 7  # a rigid object: a static geometry
    assert with_ball.model.ngeom == bare.model.ngeom + 1
    with pytest.raises(ValueError, match="sensing must be one of estimated, true"):
        make_plant(model, sensing="measured")
