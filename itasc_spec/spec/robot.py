"""The spec's ``robot``: the URDF, its chain to the tip, the tool and base poses, K_q, nominal_q."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from itasc_spec.errors import SpecError
from itasc_spec.robots import (
    BUILTIN_ROBOTS,
    EXAMPLE_ROBOT_DATA,
    UrdfNotFound,
    UrdfRobot,
    read_urdf,
    resolve_urdf,
)
from itasc_spec.spec.collect import Errors
from itasc_spec.spec.reader import (
    Mapping,
    as_broadcast,
    as_float,
    as_pose,
    as_str,
    as_vector,
    check_range,
)
from itasc_spec.spec.schema import JointInfo, Pose, RobotSpec
from itasc_spec.spec.yaml_source import Node

ROBOT_KEYS = (
    "urdf",
    "tip",
    "tool",
    "base",
    "joint_stiffness",
    "nominal_q",
    "velocity_limits",
    "acceleration_limits",
    "position_margins",
)


URDF_VALID = (
    f"a built-in robot ({', '.join(BUILTIN_ROBOTS)}), a path to a URDF file, or "
    f"{EXAMPLE_ROBOT_DATA}PATH in example-robot-data's robots folder "
    "(e.g. example-robot-data:panda_description/urdf/panda.urdf)"
)


def _urdf(m: Mapping, spec_dir: Path) -> tuple[str, Path, UrdfRobot]:
    urdf_valid = URDF_VALID
    urdf_node = m.require("urdf", urdf_valid)
    urdf_name = as_str(urdf_node, "robot.urdf", urdf_valid)
    try:
        urdf_path = resolve_urdf(urdf_name, spec_dir)
        is_file = urdf_path.is_file()
    except UrdfNotFound as exc:
        raise SpecError(urdf_node.loc, "robot.urdf", str(exc), urdf_valid) from None
    except (OSError, ValueError):  # name too long, NUL byte, ...
        is_file = False
    if not is_file:
        raise SpecError(
            urdf_node.loc, "robot.urdf", f"no such robot or file '{urdf_name}'", urdf_valid
        )
    try:
        urdf = read_urdf(urdf_path)
    except ValueError as exc:
        raise SpecError(urdf_node.loc, "robot.urdf", str(exc), "a valid URDF") from None
    return urdf_name, urdf_path, urdf


def _joints(m: Mapping, urdf: UrdfRobot, urdf_path: Path) -> tuple[str, tuple[JointInfo, ...]]:
    tip_node = m.require("tip", "a link of the URDF")
    tip = as_str(tip_node, "robot.tip")
    if tip not in urdf.links:
        raise SpecError(
            tip_node.loc,
            "robot.tip",
            f"link '{tip}' does not exist in {urdf_path.name}",
            ", ".join(urdf.links),
        )
    movable = urdf.movable(tip)
    if not movable:
        raise SpecError(tip_node.loc, "robot.tip", f"no movable joint between the root and '{tip}'")
    joints = tuple(
        JointInfo(j.name, j.kind, j.lower, j.upper, j.effort, j.velocity) for j in movable
    )
    return tip, joints


def _nominal_q(node: Node, joints: tuple[JointInfo, ...], errors: Errors) -> tuple[float, ...]:
    n = len(joints)
    nominal = as_vector(node, "robot.nominal_q", n, f"a list of {n} joint values [rad or m]")
    for i, (value, joint) in enumerate(zip(nominal, joints, strict=True)):
        if not joint.lower <= value <= joint.upper:
            errors.add(
                SpecError(
                    node.value[i].loc,
                    f"robot.nominal_q[{i}]",
                    f"{value} is outside the limits of {joint.name}",
                    f"[{joint.lower}, {joint.upper}]",
                )
            )
    return nominal


def _margins(node: Node, joints: tuple[JointInfo, ...]) -> tuple[float, ...]:
    """One margin for all joints or n, each >= 0 and leaving room between the joint's limits."""
    n = len(joints)
    valid = f"a number >= 0 or a list of {n} [rad or m], less than half of each joint's range"
    if isinstance(node.value, list):
        margins = as_vector(node, "robot.position_margins", n, valid)
        items = [(node.value[i].loc, f"robot.position_margins[{i}]") for i in range(n)]
    else:
        margins = (as_float(node, "robot.position_margins", valid),) * n
        items = [(node.loc, "robot.position_margins")] * n
    for (loc, key), d, j in zip(items, margins, joints, strict=True):
        if d < 0:
            raise SpecError(loc, key, f"must be >= 0, got {d}", valid)
        if 2 * d >= j.upper - j.lower:
            raise SpecError(
                loc,
                key,
                f"{d} leaves no room between the limits of {j.name} [{j.lower}, {j.upper}]",
                valid,
            )
    return margins


def _stiffness(m: Mapping, n: int) -> tuple[float, ...]:
    node = m.require("joint_stiffness", f"a positive number or {n} of them [N·m/rad]")
    stiffness = as_broadcast(node, "robot.joint_stiffness", n, True, "[N·m/rad]")
    check_range(node, "robot.joint_stiffness", stiffness, "joint_stiffness")
    return stiffness


def robot(node: Node, spec_dir: Path, errors: Errors) -> RobotSpec | None:
    """The robot, or None when its chain is unknown (the URDF or the tip is wrong), so that
    the checks that need the joints are skipped. Errors in the other keys are recorded in
    ``errors`` and stand-in values used, so that the tasks can still be checked."""
    m = Mapping(node, "robot", ROBOT_KEYS, errors)
    tool = base = None
    if (tool_node := m.get("tool")) is not None:
        tool = errors.attempt(as_pose, tool_node, "robot.tool") or Pose()
    if (base_node := m.get("base")) is not None:
        base = errors.attempt(as_pose, base_node, "robot.base")
    found = errors.attempt(_urdf, m, spec_dir)
    if found is None:
        return None
    urdf_name, urdf_path, urdf = found
    chain = errors.attempt(_joints, m, urdf, urdf_path)
    if chain is None:
        return None
    tip, joints = chain
    n = len(joints)
    if (vel_node := m.get("velocity_limits")) is not None:
        unit = "[rad/s or m/s]"
        limits = errors.attempt(as_broadcast, vel_node, "robot.velocity_limits", n, True, unit)
        if limits is not None:
            joints = tuple(replace(j, velocity=v) for j, v in zip(joints, limits, strict=True))
    if (acc_node := m.get("acceleration_limits")) is not None:
        unit = "[rad/s² or m/s²]"
        acc = errors.attempt(as_broadcast, acc_node, "robot.acceleration_limits", n, True, unit)
        if acc is not None:
            joints = tuple(replace(j, acceleration=a) for j, a in zip(joints, acc, strict=True))
    if (margin_node := m.get("position_margins")) is not None:
        margins = errors.attempt(_margins, margin_node, joints)
        if margins is not None:
            joints = tuple(replace(j, margin=d) for j, d in zip(joints, margins, strict=True))
    stiffness = errors.attempt(_stiffness, m, n)
    nominal: tuple[float, ...] | None = (0.0,) * n
    if (nq_node := m.get("nominal_q")) is not None:
        nominal = errors.attempt(_nominal_q, nq_node, joints, errors)
    return RobotSpec(
        urdf=str(urdf_path),
        urdf_name=urdf_name,
        tip=tip,
        tool=tool,
        base=base or Pose(),
        joints=joints,
        joint_stiffness=stiffness or (1.0,) * n,  # stand-ins: the error is recorded
        nominal_q=nominal or (0.0,) * n,
        links=urdf.links,
        loc=node.loc,
    )
