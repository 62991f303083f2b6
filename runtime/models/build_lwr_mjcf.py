"""Generate ``runtime/models/lwr.xml`` (MJCF) from ``itasc_spec/robots/lwr.urdf``.

The MuJoCo model copies, for every link, the URDF joint origin (position + rpy), joint axis,
joint range, mass, centre of mass and full inertia tensor verbatim, so the two models have the
same body frames and the same rigid-body dynamics (``tests/runtime/test_lwr_models.py`` checks
it). What only the MJCF has: capsule collision shapes, the table and floor, the motor
actuators, and the joint armature/damping below.

Run ``python runtime/models/build_lwr_mjcf.py`` after editing the URDF or a constant here, and
commit the regenerated XML.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
URDF_PATH = HERE.parents[1] / "itasc_spec" / "robots" / "lwr.urdf"
MJCF_PATH = HERE / "lwr.xml"

TIMESTEP = 0.001  # [s] physics step (the LWR FRI runs at 1 kHz)

# --- the table of the paper's set-up (o1 at world (-1, 0, 0.5), robot base at the origin) ---
TABLE_TOP_Z = 0.30  # [m] world height of the table's top face
TABLE_X_MIN, TABLE_X_MAX = -1.4, -0.3  # [m] world x extent of the table
TABLE_HALF_WIDTH_Y = 0.6  # [m] the table covers |y| < 0.6

# --- contact of the robot with the table and floor ---
# solref = (time constant [s], damping ratio): 5 time steps, critically damped. MuJoCo needs
# timeconst >= 2 * timestep for a stable constraint; 5 steps keeps the force free of ringing at
# 1 kHz while the table stays far stiffer than the robot's joint-impedance loop. Measured with
# the flange pointing down on the table: 10 N -> 1.8 um penetration (~5.7e6 N/m, the arm's
# Cartesian stiffness under K_q = 1000 N m/rad is ~1e3 N/m); a 0.5 m/s impact stays stable
# (0.65 mm peak penetration).
CONTACT_SOLREF = (0.005, 1.0)
# solimp: impedance 0.95 -> 0.99 over the first mm of penetration.
CONTACT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
CONTACT_FRICTION = (1.0, 0.005, 0.0001)  # sliding, torsional, rolling

# --- joint properties that the URDF cannot carry ---
# Reflected rotor inertia [kg m^2] (APPROXIMATION, the order used for harmonic-drive arms, e.g.
# MuJoCo Menagerie's Panda). Physically the motor side of each LWR joint; the plant's torque
# sensor sits on the link side and does not see it. It also keeps the explicit joint-impedance
# loop stable at 1 kHz: an explicit spring K on inertia I needs sqrt(K / I) * dt < 2.
JOINT_ARMATURE = 0.1
JOINT_DAMPING = 0.1  # [N m s/rad] viscous friction, small

N_JOINTS = 7

# Collision/visual shapes, in each link's own frame (see the URDF for the frames).
# (type, size, fromto) for capsules; (type, size, pos) for the rest.
ROBOT_RGBA = "1 0.49 0 1"
WRIST_RGBA = "0.5 0.5 0.5 1"
LINK_GEOMS: dict[str, list[dict[str, str]]] = {
    "lwr_base_link": [{"type": "cylinder", "size": "0.07 0.055", "pos": "0 0 0.055"}],
    "lwr_link_1": [{"type": "capsule", "size": "0.065", "fromto": "0 0 0.13  0 0 0.3105"}],
    "lwr_link_2": [{"type": "capsule", "size": "0.065", "fromto": "0 0 0  0 0.2 0"}],
    "lwr_link_3": [{"type": "capsule", "size": "0.06", "fromto": "0 0 0.2  0 0 0.4"}],
    "lwr_link_4": [{"type": "capsule", "size": "0.06", "fromto": "0 0 0  0 -0.2 0"}],
    "lwr_link_5": [{"type": "capsule", "size": "0.055", "fromto": "0 0 0.2  0 0 0.39"}],
    "lwr_link_6": [{"type": "capsule", "size": "0.055", "fromto": "0 0 -0.04  0 0 0.04"}],
    # the flange: its hemispherical end is tangent to the flange plane at ee_site, so a contact
    # with the tool pointing at a surface acts at the flange point
    "lwr_link_7": [{"type": "capsule", "size": "0.035", "fromto": "0 0 0.02  0 0 0.043"}],
}


def _fmt(values: np.ndarray | list[float] | tuple[float, ...]) -> str:
    return " ".join(repr(float(v)) for v in values)


def _floats(text: str | None, default: str = "0 0 0") -> list[float]:
    return [float(v) for v in (text if text is not None else default).split()]


def _rpy_to_matrix(rpy: list[float]) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(a), math.sin(a)) for a in rpy)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _rpy_to_quat(rpy: list[float]) -> list[float]:
    """(w, x, y, z) of Rz(yaw) Ry(pitch) Rx(roll), computed from half angles (exact for pi/2)."""
    (cr, sr), (cp, sp), (cy, sy) = ((math.cos(0.5 * a), math.sin(0.5 * a)) for a in rpy)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def _inertial(link: ET.Element) -> ET.Element | None:
    """MJCF <inertial> from a URDF <link>, inertia rotated into the link frame if needed."""
    node = link.find("inertial")
    if node is None:
        return None
    origin = node.find("origin")
    xyz = _floats(None if origin is None else origin.get("xyz"))
    rpy = _floats(None if origin is None else origin.get("rpy"))
    mass_node, inertia_node = node.find("mass"), node.find("inertia")
    if mass_node is None or inertia_node is None:
        raise ValueError(f"link '{link.get('name')}': <inertial> needs <mass> and <inertia>")
    mass = float(mass_node.get("value", "0"))
    c = {k: float(inertia_node.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    inertia = np.array(
        [
            [c["ixx"], c["ixy"], c["ixz"]],
            [c["ixy"], c["iyy"], c["iyz"]],
            [c["ixz"], c["iyz"], c["izz"]],
        ]
    )
    if any(rpy):  # URDF allows a rotated inertia frame; MJCF's fullinertia is in the body frame
        rot = _rpy_to_matrix(rpy)
        inertia = rot @ inertia @ rot.T
    full = [inertia[i, j] for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
    return ET.Element("inertial", pos=_fmt(xyz), mass=repr(mass), fullinertia=_fmt(full))


def _add_geoms(body: ET.Element, link_name: str) -> None:
    rgba = WRIST_RGBA if link_name in ("lwr_link_6", "lwr_link_7") else ROBOT_RGBA
    for i, spec in enumerate(LINK_GEOMS.get(link_name, [])):
        attrs = {"name": f"{link_name}_geom{i}", "class": "robot", "rgba": rgba, **spec}
        ET.SubElement(body, "geom", attrs)


def _defaults(root: ET.Element) -> None:
    root.append(
        ET.Comment(
            f" joints: armature {JOINT_ARMATURE} kg m^2 = reflected rotor inertia (approximation,"
            f" motor side, unseen by the link-side torque sensor), damping {JOINT_DAMPING}"
            f" N m s/rad. Contacts (class env, priority 1): solref {_fmt(CONTACT_SOLREF)} ="
            " 5 steps, critically damped; ~5.7e6 N/m at the flange, stable at 1 kHz. Robot geoms"
            " touch the environment only, never each other. "
        )
    )
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature=repr(JOINT_ARMATURE), damping=repr(JOINT_DAMPING))
    robot = ET.SubElement(default, "default", {"class": "robot"})
    # robot geoms collide with the environment only (contype & env.conaffinity), never with
    # each other: the link capsules overlap at the joints
    ET.SubElement(robot, "geom", contype="1", conaffinity="0", group="1")
    env = ET.SubElement(default, "default", {"class": "env"})
    ET.SubElement(
        env,
        "geom",
        contype="0",
        conaffinity="1",
        priority="1",  # the environment's contact parameters win over the robot's defaults
        solref=_fmt(CONTACT_SOLREF),
        solimp=_fmt(CONTACT_SOLIMP),
        friction=_fmt(CONTACT_FRICTION),
        group="0",
    )


def _environment(worldbody: ET.Element) -> None:
    ET.SubElement(worldbody, "light", name="top", pos="0 0 3", dir="0 0 -1", directional="true")
    floor = {"name": "floor", "class": "env", "type": "plane", "size": "3 3 0.05"}
    ET.SubElement(worldbody, "geom", floor, rgba="0.85 0.85 0.85 1")
    worldbody.append(
        ET.Comment(
            f" table: a rigid block, top face at z = {TABLE_TOP_Z} m, x in [{TABLE_X_MIN}, "
            f"{TABLE_X_MAX}] m, |y| < {TABLE_HALF_WIDTH_Y} m (TABLE_* in build_lwr_mjcf.py) "
        )
    )
    half = [round(0.5 * (TABLE_X_MAX - TABLE_X_MIN), 12), TABLE_HALF_WIDTH_Y, 0.5 * TABLE_TOP_Z]
    centre = [round(0.5 * (TABLE_X_MAX + TABLE_X_MIN), 12), 0.0, 0.5 * TABLE_TOP_Z]
    table = {"name": "table", "class": "env", "type": "box", "rgba": "0.55 0.4 0.25 1"}
    ET.SubElement(worldbody, "geom", table, pos=_fmt(centre), size=_fmt(half))


def build(urdf_path: Path = URDF_PATH) -> ET.Element:
    """The MJCF tree for the URDF at ``urdf_path``."""
    urdf = ET.parse(urdf_path).getroot()
    links = {link.get("name", ""): link for link in urdf.findall("link")}
    children: dict[str, list[ET.Element]] = {}
    child_links = set()
    for joint in urdf.findall("joint"):
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise ValueError(f"joint '{joint.get('name')}' lacks <parent> or <child>")
        children.setdefault(parent.get("link", ""), []).append(joint)
        child_links.add(child.get("link", ""))
    roots = [name for name in links if name not in child_links]
    if len(roots) != 1:
        raise ValueError(f"expected one root link, found {roots}")

    root = ET.Element("mujoco", model=urdf.get("name", "robot"))
    root.append(
        ET.Comment(
            " GENERATED by runtime/models/build_lwr_mjcf.py from itasc_spec/robots/lwr.urdf;"
            " do not edit by hand. Body frames, joint axes/ranges, masses, CoMs and inertias are"
            " copied from the URDF; armature, damping, geometry, table and actuators are set in"
            " the script (see its constants for the reasoning). "
        )
    )
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    ET.SubElement(root, "option", timestep=repr(TIMESTEP), gravity="0 0 -9.81", integrator="Euler")
    _defaults(root)
    worldbody = ET.SubElement(root, "worldbody")
    _environment(worldbody)

    actuated: list[tuple[str, str]] = []

    def add_link(parent_body: ET.Element, link_name: str, joint: ET.Element | None) -> None:
        attrs = {"name": link_name}
        if joint is not None:
            origin = joint.find("origin")
            attrs["pos"] = _fmt(_floats(None if origin is None else origin.get("xyz")))
            rpy = _floats(None if origin is None else origin.get("rpy"))
            if any(rpy):
                attrs["quat"] = _fmt(_rpy_to_quat(rpy))
        body = ET.SubElement(parent_body, "body", attrs)
        inertial = _inertial(links[link_name])
        if inertial is not None:
            body.append(inertial)
        if joint is not None and joint.get("type") in ("revolute", "continuous"):
            axis_node = joint.find("axis")
            limit = joint.find("limit")
            jattrs = {
                "name": joint.get("name", ""),
                "type": "hinge",
                "axis": _fmt(_floats(None if axis_node is None else axis_node.get("xyz"), "1 0 0")),
            }
            if joint.get("type") == "revolute" and limit is not None:
                jattrs["range"] = f"{limit.get('lower', '0')} {limit.get('upper', '0')}"
            ET.SubElement(body, "joint", jattrs)
            effort = None if limit is None else limit.get("effort")
            actuated.append((jattrs["name"], effort or "0"))
        elif joint is not None and joint.get("type") != "fixed":
            raise ValueError(f"joint '{joint.get('name')}': type {joint.get('type')} unsupported")
        _add_geoms(body, link_name)
        if link_name == "lwr_link_ee":
            ET.SubElement(body, "site", name="ee_site", size="0.01", rgba="0 0.6 1 1")
        for child_joint in children.get(link_name, []):
            child = child_joint.find("child")
            assert child is not None
            add_link(body, child.get("link", ""), child_joint)

    add_link(worldbody, roots[0], None)
    if len(actuated) != N_JOINTS:
        raise ValueError(f"expected {N_JOINTS} revolute joints, found {len(actuated)}")

    actuator = ET.SubElement(root, "actuator")
    for i, (joint_name, effort) in enumerate(actuated, start=1):
        limits = f"-{effort} {effort}"
        ET.SubElement(
            actuator, "motor", name=f"lwr_motor_{i}", joint=joint_name, gear="1", ctrlrange=limits
        )
    return root


def render(urdf_path: Path = URDF_PATH) -> str:
    """The MJCF text for ``urdf_path``, exactly as committed in ``lwr.xml``."""
    root = build(urdf_path)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def write(path: Path = MJCF_PATH, urdf_path: Path = URDF_PATH) -> Path:
    """Render the MJCF for ``urdf_path`` into ``path``; returns ``path``."""
    path.write_text(render(urdf_path), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(f"wrote {write()}")
