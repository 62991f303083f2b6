"""``angle-degrees``: an angle written in degrees where radians belong.

Every angle of a spec is in rad. No pose angle, warm start or joint position needs more than a
full turn, so a magnitude above 2π (6.283) is almost surely degrees: ``rpy: [180, 0, 0]``
(180° is π = 3.1416 rad), ``warm_start: {roll: 90}``. Values between π and 2π are legal and not
flagged (5° is not told apart from 5 rad). Joint positions outside finite limits are already an
error of the loader; here only joints without limits (continuous) are looked at.
"""

from __future__ import annotations

import math

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.spec.schema import Spec

FULL_TURN = 2.0 * math.pi  # [rad] above: it looks like degrees


def _finding(spec: Spec, key: str, value: float, what: str) -> Finding:
    return Finding(
        "warning",
        "angle-degrees",
        key,
        f"{what} {value:g} rad is more than a full turn: it looks like degrees "
        f"({value:g}° = {math.radians(value):.4f} rad)",
        spec.where(key),
        f"an angle in rad, |value| <= 2π = {FULL_TURN:.4f} (180° is π = 3.1416)",
    )


def _angles(spec: Spec) -> list[tuple[str, float, str]]:
    """(key, value, what) of every angle written in the spec."""
    out: list[tuple[str, float, str]] = []
    robot = spec.robot
    poses = [("robot.tool", robot.tool), ("robot.base", robot.base)]
    poses += [(f"objects[{i}].pose", o.pose) for i, o in enumerate(spec.objects)]
    for key, pose in poses:
        if pose is not None:
            out += [(f"{key}.rpy[{i}]", v, "the angle") for i, v in enumerate(pose.rpy)]
    for ti, task in enumerate(spec.tasks):
        for prim, value in zip(task.vkc, task.warm_start, strict=True):
            if prim.type.is_rotation:
                key = f"tasks[{ti}].warm_start.{prim.coord}"
                out.append((key, value, f"the warm start of {prim.type.value} {prim.coord}"))
    for i, (joint, value) in enumerate(zip(robot.joints, robot.nominal_q, strict=True)):
        if joint.kind == "revolute" and not (
            math.isfinite(joint.lower) and math.isfinite(joint.upper)
        ):
            out.append((f"robot.nominal_q[{i}]", value, f"{joint.name} (no limits) at"))
    return out


def check_angles(spec: Spec) -> list[Finding]:
    return [
        _finding(spec, key, value, what)
        for key, value, what in _angles(spec)
        if abs(value) > FULL_TURN
    ]
