"""A MuJoCo model of any serial arm, built from the spec's URDF (MuJoCo reads URDF itself).

What is done to the URDF before MuJoCo reads it:

* joints that are not on the spec's chain (a gripper's fingers) become fixed: the plant drives
  the chain's joints only;
* every mesh is resolved (``package://NAME/...`` through example-robot-data, the folders above
  the URDF and ``ROS_PACKAGE_PATH``; ``file://``; paths relative to the URDF). A link whose
  collision meshes cannot be found or read (MuJoCo reads STL, OBJ and MSH) keeps its collision
  primitives, else takes its visual geometry if that can be read, else **capsules along the
  link** (from its origin to each child joint); links on the chain with no geometry at all get
  the capsules too. Each such fallback is one warning line naming the links and a file;
* MuJoCo is told to keep every link as a body (``fusestatic="false"``: the tip, ``tool0`` and
  other frames stay), to take the URDF's inertias as written (``inertiafromgeom="false"``) and
  to drop visuals (collision geometry is drawn).

What is added to MuJoCo's model (what a URDF cannot say): the base at the spec's
``robot.base``, the reflected rotor inertia (armature) and viscous friction of every chain
joint (those of the LWR's model, ``build_lwr_mjcf.py``; a URDF's ``<dynamics damping>`` is
kept), one motor per chain joint limited to the URDF's ``effort`` (eq. 12 is built into it by
:func:`runtime.plant_model.compile_plant`), a site at the tip frame, a floor at z = 0 and a light.
Robot geometry touches the environment, never itself.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
from lxml import etree

from itasc_spec.robots.urdf_chain import EXAMPLE_ROBOT_DATA, UrdfNotFound, example_robot_data_root
from itasc_spec.spec.schema import RobotSpec
from runtime.models.build_lwr_mjcf import (
    CONTACT_FRICTION,
    CONTACT_SOLIMP,
    CONTACT_SOLREF,
    JOINT_ARMATURE,
    JOINT_DAMPING,
)
from runtime.plant_model import Arm

FLANGE_SITE = "flange_site"  # at the spec's tip frame
READABLE_MESHES = (".stl", ".obj", ".msh")  # what MuJoCo decodes itself
ROBOT_RGBA = (0.75, 0.75, 0.78, 1.0)
CAPSULE_RGBA = (1.0, 0.49, 0.0, 1.0)
MIN_SEGMENT = 0.01  # [m] shorter link segments get no capsule


class ModelError(ValueError):
    """MuJoCo cannot read a robot model: one line."""


@dataclass
class BuiltArm:
    """A robot's MjSpec (not yet compiled) with the arm's parts and what had to be made up."""

    spec: mujoco.MjSpec
    arm: Arm
    warnings: list[str] = field(default_factory=list)


def resolve_mesh(filename: str, urdf: Path) -> Path:
    """Where a URDF's ``<mesh filename>`` is (the path may not exist)."""
    if filename.startswith("file://"):
        return Path(filename[len("file://") :])
    if not filename.startswith("package://"):
        path = Path(filename)
        return path if path.is_absolute() else urdf.parent / path
    package, _, rest = filename[len("package://") :].partition("/")
    candidates: list[Path] = []
    try:
        robots = example_robot_data_root()
        if package == EXAMPLE_ROBOT_DATA.rstrip(":"):
            candidates.append(robots.parent / rest)
        candidates.append(robots / package / rest)
    except UrdfNotFound:
        pass
    for folder in urdf.parents:
        candidates += [folder / rest] if folder.name == package else []
        candidates.append(folder / package / rest)
    for entry in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep):
        if entry:
            candidates.append(Path(entry) / package / rest)
    for path in candidates:
        if path.is_file():
            return path
    return candidates[0] if candidates else Path(rest)


def _usable(element: etree._Element, urdf: Path, missing: list[str]) -> bool:
    """Whether a ``<collision>`` or ``<visual>`` can be given to MuJoCo; a mesh's filename is
    made absolute on the way."""
    geometry = element.find("geometry")
    if geometry is None or len(geometry) == 0:
        return False
    mesh = geometry.find("mesh")
    if mesh is None:
        return geometry[0].tag in ("box", "cylinder", "sphere", "capsule")
    name = mesh.get("filename", "")
    path = resolve_mesh(name, urdf)
    if not path.is_file() or path.suffix.lower() not in READABLE_MESHES:
        missing.append(name)
        return False
    mesh.set("filename", str(path.resolve()))
    return True


def _geometry(
    root: etree._Element, urdf: Path, moving: set[str]
) -> tuple[list[str], list[str], list[str]]:
    """Keep each link's usable geometry as ``<collision>`` elements (see the module's rules);
    returns the links that need capsules, the mesh files that could not be used and the links
    that lost geometry for them."""
    capsules: list[str] = []
    missing: list[str] = []
    fallback: list[str] = []
    for link in root.findall("link"):
        collisions, visuals = link.findall("collision"), link.findall("visual")
        for v in visuals:
            link.remove(v)
        lost = len(missing)
        keep = [c for c in collisions if _usable(c, urdf, missing)]
        for c in collisions:
            if c not in keep:
                link.remove(c)
        if not keep and (len(missing) > lost or not collisions):
            keep = [v for v in visuals if _usable(v, urdf, missing)]
            for v in keep:
                v.tag = "collision"
                link.append(v)
        if len(missing) > lost:
            fallback.append(link.get("name", ""))
        if not keep and (len(missing) > lost or link.get("name") in moving):
            capsules.append(link.get("name", ""))
    return capsules, missing, fallback


def _capsules(spec: mujoco.MjSpec, links: list[str]) -> list[str]:
    """Capsules from each link's origin to its children's origins; the links that got any."""
    done = []
    for name in links:
        body = spec.body(name)
        ends = [np.array(child.pos, dtype=float) for child in body.bodies]
        ends = [e for e in ends if np.linalg.norm(e) >= MIN_SEGMENT]
        if not ends:
            continue
        radius = float(np.clip(0.12 * max(np.linalg.norm(e) for e in ends), 0.015, 0.05))
        for i, end in enumerate(ends):
            geom = body.add_geom()
            geom.name = f"{name}_capsule{i}"
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.size = [radius, 0.0, 0.0]
            geom.fromto = [0.0, 0.0, 0.0, *end]
            geom.rgba = list(CAPSULE_RGBA)
        done.append(name)
    return done


def _urdf_text(
    robot: RobotSpec, chain: set[str], moving: set[str]
) -> tuple[str, list[str], list[str], list[str]]:
    """The URDF, edited for MuJoCo (module docstring), its warnings, the links that need
    capsules and those that lost geometry for a mesh."""
    urdf = Path(robot.urdf)
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=True)
    root = etree.parse(str(urdf), parser).getroot()
    for joint in root.findall("joint"):
        if joint.get("type") != "fixed" and joint.get("name") not in chain:
            joint.set("type", "fixed")
    for old in root.findall("mujoco"):
        root.remove(old)
    capsules, missing, fallback = _geometry(root, urdf, moving)
    ext = etree.SubElement(root, "mujoco")
    etree.SubElement(
        ext,
        "compiler",
        fusestatic="false",
        discardvisual="true",
        strippath="false",
        inertiafromgeom="false",
        autolimits="true",
    )
    warnings = []
    if missing:
        warnings.append(
            f"{urdf}: {len(set(missing))} mesh file(s) cannot be found or read (MuJoCo reads "
            f"{', '.join(READABLE_MESHES)}), e.g. '{missing[0]}': link(s) "
            f"{', '.join(fallback)} use their other geometry or capsules along the link"
        )
    return etree.tostring(root, encoding="unicode"), warnings, capsules, fallback


def _compose(base: np.ndarray, element: mujoco.MjsBody | mujoco.MjsGeom | mujoco.MjsSite) -> None:
    """Put a top-level element of the worldbody in the frame ``base`` (4×4)."""
    pos, quat = np.array(element.pos, dtype=float), np.array(element.quat, dtype=float)
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, quat / np.linalg.norm(quat))
    new_rot = base[:3, :3] @ rot.reshape(3, 3)
    new_quat = np.zeros(4)
    mujoco.mju_mat2Quat(new_quat, new_rot.ravel())
    element.pos = list(base[:3, :3] @ pos + base[:3, 3])
    element.quat = list(new_quat)


def build_arm(robot: RobotSpec, timestep: float) -> BuiltArm:
    """The MjSpec of ``robot`` (its URDF) with a physics step of ``timestep`` [s]; raises
    :class:`ModelError` (one line) if MuJoCo cannot read the edited URDF."""
    chain = [j.name for j in robot.joints]
    from itasc_spec.robots import read_urdf

    urdf = read_urdf(Path(robot.urdf))
    moving = set(urdf.links_on(robot.tip))
    text, warnings, capsules, fallback = _urdf_text(robot, set(chain), moving)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot read it: {one_line(exc)}") from None
    capsule_links = _capsules(spec, capsules)
    bare = [link for link in capsule_links if link not in fallback]
    if bare:  # links without any geometry in the URDF (not for want of a mesh)
        warnings.append(
            f"{robot.urdf}: link(s) {', '.join(bare)} have no geometry: capsules along the links"
        )
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = [0.0, 0.0, -9.81]
    base = robot.base.matrix()
    if not np.array_equal(base, np.eye(4)):
        world = spec.worldbody
        for element in [*world.bodies, *world.geoms, *world.sites]:
            _compose(base, element)
    for geom in spec.geoms:  # the robot's: touch the environment only, never each other
        geom.contype, geom.conaffinity, geom.group = 1, 0, 1
        if geom.type == mujoco.mjtGeom.mjGEOM_MESH or tuple(geom.rgba) == (0.5, 0.5, 0.5, 1.0):
            geom.rgba = list(ROBOT_RGBA)
    for info in robot.joints:
        joint = spec.joint(info.name)
        joint.armature = JOINT_ARMATURE
        if joint.damping[0] <= 0:  # (MuJoCo 3.3+: a vector, its first entry is viscous)
            joint.damping = [JOINT_DAMPING, *list(joint.damping)[1:]]
        joint.frictionloss = 0.0  # eq. 12 and the LWR-like estimate know no Coulomb friction
        motor = spec.add_actuator()
        motor.name = f"motor_{info.name}"
        motor.target = info.name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear = [1.0, 0, 0, 0, 0, 0]
        effort = info.effort
        if math.isfinite(effort) and effort > 0:
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = [-effort, effort]
        else:
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    site = spec.body(robot.tip).add_site()
    site.name = FLANGE_SITE
    site.size = [0.01, 0.0, 0.0]
    site.rgba = [0.0, 0.6, 1.0, 1.0]
    add_floor(spec)
    return BuiltArm(spec, Arm(tuple(chain), robot.tip, FLANGE_SITE), warnings)


def one_line(exc: Exception) -> str:
    """MuJoCo's message (``XML Error: ...\nElement ..., line 3``) in one line."""
    return "; ".join(line.strip() for line in str(exc).strip().splitlines() if line.strip())


def add_floor(spec: mujoco.MjSpec) -> None:
    """A floor at z = 0 (the LWR's contact parameters) and a light above."""
    light = spec.worldbody.add_light()
    light.name = "top"
    light.pos, light.dir = [0.0, 0.0, 3.0], [0.0, 0.0, -1.0]
    light.type = mujoco.mjtLightType.mjLIGHT_DIRECTIONAL
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = [3.0, 3.0, 0.05]
    floor.rgba = [0.85, 0.85, 0.85, 1.0]
    env_contact(floor, priority=1)


def env_contact(
    geom: mujoco.MjsGeom,
    priority: int,
    solref: tuple[float, ...] = CONTACT_SOLREF,
    solimp: tuple[float, ...] = CONTACT_SOLIMP,
    friction: tuple[float, ...] = CONTACT_FRICTION,
) -> None:
    """An environment geom: touched by the robot's, not by other environment geoms; its contact
    parameters win over the robot's (``priority``)."""
    geom.contype, geom.conaffinity, geom.group = 0, 1, 0
    geom.priority = priority
    geom.solref, geom.solimp, geom.friction = list(solref), list(solimp), list(friction)
