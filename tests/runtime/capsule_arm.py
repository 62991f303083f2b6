"""A robot the project has never seen, written by the tests: a 6-DOF arm (yaw, pitch, pitch,
roll, pitch, roll) whose links are given as meshes that do not exist (the plant falls back to
capsules along the links) or as cylinders, with a spec that presses its tool on a table.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# (joint axis, origin of the joint in the parent link [m], link mass [kg], effort [N·m])
JOINTS = [
    ((0, 0, 1), (0.0, 0.0, 0.12), 3.0, 120.0),
    ((0, 1, 0), (0.0, 0.0, 0.25), 3.0, 120.0),
    ((0, 1, 0), (0.0, 0.0, 0.40), 2.0, 80.0),
    ((0, 0, 1), (0.0, 0.0, 0.35), 1.0, 30.0),
    ((0, 1, 0), (0.0, 0.0, 0.10), 0.8, 30.0),
    ((0, 0, 1), (0.0, 0.0, 0.08), 0.3, 20.0),
]
NAMES = [f"joint{i}" for i in range(1, 7)]
STIFFNESS = [800, 800, 600, 200, 200, 100]
# tool pointing down, 0.45 m in front of the base: pitch q2 + q3 + q5 = π
NOMINAL_Q = [0.0, 0.5, 1.5, 0.0, np.pi - 2.0, 0.0]
TOOL_LENGTH = 0.1


def _geometry(link: int, length: float, meshes: bool) -> str:
    if meshes:  # files that are not there
        return f'<mesh filename="package://capsule_arm/meshes/link{link}.stl"/>'
    return f'<cylinder radius="0.04" length="{length}"/>'


def write_urdf(folder: Path, meshes: bool = True, name: str = "capsule_arm") -> Path:
    """The arm's URDF in ``folder``: links ``base``, ``link1`` .. ``link6`` (``link6`` the
    flange), each with a mass at the middle of the segment to its child joint (``link6``'s:
    4 cm beyond the flange)."""
    lengths = [o[2] for _, o, _, _ in JOINTS[1:]] + [0.04]
    parts = [f'<robot name="{name}">']
    parts.append(
        '<link name="base"><inertial><mass value="5"/><origin xyz="0 0 0.06"/>'
        '<inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>'
        f'<collision><origin xyz="0 0 0.06"/><geometry>{_geometry(0, 0.12, meshes)}'
        "</geometry></collision></link>"
    )
    parent = "base"
    for i, ((axis, origin, mass, effort), length) in enumerate(zip(JOINTS, lengths, strict=True)):
        link = f"link{i + 1}"
        rod = mass * length**2 / 12 + mass * 0.04**2 / 4
        spin = mass * 0.04**2 / 2
        parts.append(
            f'<link name="{link}"><inertial><mass value="{mass}"/>'
            f'<origin xyz="0 0 {length / 2}"/>'
            f'<inertia ixx="{rod}" iyy="{rod}" izz="{spin}" ixy="0" ixz="0" iyz="0"/></inertial>'
            f'<collision><origin xyz="0 0 {length / 2}"/><geometry>'
            f"{_geometry(i + 1, length, meshes)}</geometry></collision></link>"
        )
        parts.append(
            f'<joint name="{NAMES[i]}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{link}"/><origin xyz="{" ".join(map(str, origin))}"/>'
            f'<axis xyz="{" ".join(map(str, axis))}"/>'
            f'<limit lower="-3" upper="3" effort="{effort}" velocity="2"/></joint>'
        )
        parent = link
    parts.append("</robot>")
    path = folder / f"{name}.urdf"
    path.write_text("\n".join(parts) + "\n", encoding="utf-8")
    return path


def tool_point(q: list[float] | np.ndarray) -> np.ndarray:
    """The tool point in the world at ``q`` (plain NumPy: the arm is planar in pitch)."""
    T = np.eye(4)
    for (axis, origin, _, _), qi in zip(JOINTS, q, strict=True):
        step = np.eye(4)
        step[:3, 3] = origin
        c, s = np.cos(qi), np.sin(qi)
        rot = {
            (0, 0, 1): [[c, -s, 0], [s, c, 0], [0, 0, 1]],
            (0, 1, 0): [[c, 0, s], [0, 1, 0], [-s, 0, c]],
        }[axis]
        step[:3, :3] = rot
        T = T @ step
    tip = T @ np.array([0.0, 0.0, TOOL_LENGTH, 1.0])
    return tip[:3]


def write_spec(
    folder: Path,
    meshes: bool = True,
    gap: float = 0.01,
    compliance: str = "[1.0e-5, 1.0e-5, 2.0e-4, 0, 0, 0]",
    extra: str = "",
    base: str = "{xyz: [0, 0, 0], rpy: [0, 0, 0]}",
) -> Path:
    """A spec for the arm: the tool ``gap`` m above a compliant table, pressing along z (force
    mode), x, y and the orientation in position. ``extra`` is added at the top level."""
    urdf = write_urdf(folder, meshes)
    tip = tool_point(NOMINAL_Q)
    text = f"""\
name: capsule_press
robot:
  urdf: {urdf.name}
  tip: link6
  tool: {{xyz: [0, 0, {TOOL_LENGTH}]}}
  base: {base}
  joint_stiffness: {STIFFNESS}
  nominal_q: {[float(v) for v in NOMINAL_Q]}
objects:
  - name: table
    pose: {{xyz: [{tip[0]:.6f}, {tip[1]:.6f}, {tip[2] - gap:.6f}]}}
    compliance: {compliance}
tasks:
  - name: press
    o1: table
    o2: tool
    vkc:
      - {{type: trans_x, coord: x}}
      - {{type: trans_y, coord: y}}
      - {{type: trans_z, coord: z}}
      - {{type: rot_z, coord: yaw}}
      - {{type: rot_y, coord: pitch}}
      - {{type: rot_x, coord: roll}}
    warm_start: {{x: 0, y: 0, z: {gap}, yaw: 0, pitch: 0, roll: 3.1416}}
    outputs:
      - {{coord: x, mode: position}}
      - {{coord: y, mode: position}}
      - {{coord: z, mode: force, kp: 4}}
      - {{coord: yaw, mode: position}}
      - {{coord: pitch, mode: position}}
      - {{coord: roll, mode: position}}
control:
  period: 0.001
  kp: 5.0
{extra}"""
    path = folder / "capsule_press.yaml"
    path.write_text(text, encoding="utf-8")
    return path
