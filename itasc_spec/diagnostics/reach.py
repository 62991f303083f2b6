"""``length-reach``: a length far beyond what the robot can reach.

The arm's reach R is an upper bound on the distance from its root link to its tip: the sum of
the lengths of the joint offsets along the chain (and the largest travel of each prismatic
joint: :func:`itasc_spec.model.plausibility.arm_reach`, from which the controller's set-point
ranges follow too); L is the tool's offset. Lengths are in m, so a length of more than twice
what it could plausibly be is most likely a unit slip (mm for m) or a typo:

- a tool offset longer than 2 R;
- an object more than 2 (R + L) from the robot's base (o1 may lie outside the workspace, a
  cylinder axis beyond the reach, but not that far);
- a warm start of a translation more than 2 (R + L + d) long, d the distance from the task's o1
  to the base.
"""

from __future__ import annotations

import math

import numpy as np

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.model.plausibility import REACH_FACTOR as FACTOR
from itasc_spec.model.plausibility import arm_reach
from itasc_spec.spec.schema import Spec

__all__ = ["FACTOR", "arm_reach", "check_reach"]


def _finding(spec: Spec, key: str, message: str, limit: float) -> Finding:
    return Finding(
        "warning",
        "length-reach",
        key,
        message,
        spec.where(key),
        f"lengths in m, here at most {limit:.3g} m",
    )


def check_reach(spec: Spec) -> list[Finding]:
    reach = arm_reach(spec)
    if not math.isfinite(reach):
        return []
    robot = spec.robot
    tool = 0.0 if robot.tool is None else float(np.linalg.norm(robot.tool.xyz))
    base = np.array(robot.base.xyz)
    findings = []
    what = f"an arm that reaches {reach:.3g} m"
    if tool > FACTOR * reach:
        findings.append(
            _finding(
                spec,
                "robot.tool.xyz",
                f"a tool {tool:.4g} m long on {what}: far beyond its reach",
                FACTOR * reach,
            )
        )
    far = FACTOR * (reach + tool)
    distance = {"world": float(np.linalg.norm(base))}
    for k, obj in enumerate(spec.objects):
        d = float(np.linalg.norm(np.array(obj.pose.xyz) - base))
        distance[obj.name] = d
        if d > far:
            findings.append(
                _finding(
                    spec,
                    f"objects[{k}].pose.xyz",
                    f"object {obj.name} is {d:.4g} m from the robot's base, on {what} with a "
                    f"{tool:.3g} m tool: far beyond its reach",
                    far,
                )
            )
    for ti, task in enumerate(spec.tasks):
        if task.joint_space:
            continue
        limit = FACTOR * (reach + tool + distance[task.o1])
        for prim, value in zip(task.vkc, task.warm_start, strict=True):
            if not prim.type.is_rotation and abs(value) > limit:
                findings.append(
                    _finding(
                        spec,
                        f"tasks[{ti}].warm_start.{prim.coord}",
                        f"a warm start of {value:g} m for {prim.type.value} {prim.coord}: far "
                        f"beyond what the robot reaches from {task.o1}",
                        limit,
                    )
                )
    return findings
