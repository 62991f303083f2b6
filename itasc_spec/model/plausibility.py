"""Where a step's inputs can physically lie: the plausibility ranges of the signal table.

A finite input far outside these ranges is not a measurement or a set-point a controller can
trust (a sensor fault, a unit slip, a corrupted packet): the step is held with the bit that
names its cause (:mod:`itasc_spec.model.status`). Every range follows from the spec:

- ``q`` (measured): within each joint's position limits widened by :data:`Q_MARGIN` of its
  range on each side (a reading beyond the mechanical stops); a joint without limits: any value;
- ``tau_ext`` (measured): within ±:data:`TORQUE_FACTOR` × each joint's URDF effort limit
  (:data:`TORQUE_NONE` for a joint without one): more than the motors could ever resist;
- ``y_d`` (set-point), per output row: a translation within ±:data:`REACH_FACTOR` (R + L + d)
  (R the arm's reach, :func:`arm_reach`; L the tool's length; d the distance of the task's o1
  from the robot's base: no pose the tool reaches has a coordinate beyond R + L + d, and the
  factor is the spec checks' margin for a unit slip); a rotation within ±REACH_FACTOR (π + the
  sum of the revolute joints' ranges: all the rotation the chain can make, from any branch); a
  joint output within its joint's range for ``q``; and within the output's ``range`` in the spec,
  if it has one.

The set-point forces and rates have no range of their own: what they demand of the joints
depends on the configuration, so the status rules check them through A at every step (the
joint torques Aᵀ τ_y,d against the range of ``tau_ext``; |ẏ_d,i| and |(𝔆_y τ̇_y,d)_i| against
Σ_j |A_ij| q̇_implausible,j, what ten times the velocity limits allow).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from itasc_spec.robots import read_urdf
from itasc_spec.spec.schema import Spec

REACH_FACTOR = 2.0  # how many times the plausible length a set-point (or a written length) may be
TORQUE_FACTOR = 10.0  # |tau_ext_i| beyond this many times joint i's effort limit is implausible
TORQUE_NONE = 1e5  # [N·m|N] the same for a joint without an effort limit
Q_MARGIN = 0.1  # a measured q_i more than this fraction of its range beyond a limit

Bounds = tuple[tuple[float, float], ...]  # per element (lo, hi), ±inf: no bound


def arm_reach(spec: Spec) -> float:
    """R [m]: the sum of the joint offsets from the root to the tip, prismatic travel included
    (inf for a prismatic joint without limits): no point of the tip is farther from the root."""
    chain = read_urdf(Path(spec.robot.urdf)).chain(spec.robot.tip)
    reach = 0.0
    for joint in chain:
        reach += float(np.linalg.norm(joint.origin[:3, 3]))
        if joint.kind == "prismatic":
            reach += max(abs(joint.lower), abs(joint.upper))
    return reach


def tool_length(spec: Spec) -> float:
    """L [m]: the tool's offset from the tip (0 without a tool)."""
    tool = spec.robot.tool
    return 0.0 if tool is None else float(np.linalg.norm(tool.xyz))


def object_distance(spec: Spec, name: str) -> float:
    """d [m]: how far ``name`` (an object, or ``world``) is from the robot's base."""
    base = np.array(spec.robot.base.xyz)
    obj = spec.object(name)
    xyz = np.zeros(3) if obj is None else np.array(obj.pose.xyz)
    return float(np.linalg.norm(xyz - base))


def joint_travel(lower: float, upper: float) -> tuple[float, float]:
    """A joint's range widened by :data:`Q_MARGIN` of it on each side (±inf: unlimited)."""
    if not (math.isfinite(lower) and math.isfinite(upper)):
        return -math.inf, math.inf
    margin = Q_MARGIN * (upper - lower)
    return lower - margin, upper + margin


def torque_bound(effort: float) -> float:
    """|tau| [N·m|N] beyond which a joint torque is implausible (effort <= 0 or inf: none given)."""
    if math.isfinite(effort) and effort > 0:
        return TORQUE_FACTOR * effort
    return TORQUE_NONE


def setpoint_bounds(spec: Spec) -> Bounds:
    """Per output row (in file order) the range of y_d (module doc)."""
    joints = {j.name: j for j in spec.robot.joints}
    reach = arm_reach(spec) + tool_length(spec)
    turns = math.pi
    for j in spec.robot.joints:
        if j.kind != "prismatic":
            turns += j.upper - j.lower  # inf for a joint without limits
    out: list[tuple[float, float]] = []
    for task in spec.tasks:
        kinds = {p.coord: p.type for p in task.vkc}
        for o in task.outputs:
            if o.coord is None:
                j = joints[o.joint or ""]
                lo, hi = joint_travel(j.lower, j.upper)
            else:
                if kinds[o.coord].is_rotation:
                    b = REACH_FACTOR * turns
                else:
                    b = REACH_FACTOR * (reach + object_distance(spec, task.o1 or "world"))
                lo, hi = -b, b
            if o.range is not None:
                lo, hi = max(lo, o.range[0]), min(hi, o.range[1])
            out.append((lo, hi))
    return tuple(out)


def input_bounds(spec: Spec) -> dict[str, Bounds]:
    """The plausible range of each element of the per-step inputs that have one: ``q``,
    ``tau_ext`` and ``y_d`` (module doc)."""
    joints = spec.robot.joints
    return {
        "q": tuple(joint_travel(j.lower, j.upper) for j in joints),
        "tau_ext": tuple((-torque_bound(j.effort), torque_bound(j.effort)) for j in joints),
        "y_d": setpoint_bounds(spec),
    }
