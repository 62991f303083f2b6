"""Robot forward kinematics and body Jacobian J_r (eq. 2's J_q) in CasADi SX, from a URDF."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from itasc_spec.geometry import snap
from itasc_spec.model import se3
from itasc_spec.robots import ChainJoint


@dataclass(frozen=True)
class RobotKinematics:
    """T_w_o2(q) and J_r(q) (6×n, twist of o2 expressed/applied in o2, (linear, angular))."""

    pose: ca.SX  # 4×4
    jacobian: ca.SX  # 6×n


def robot_kinematics(
    chain: list[ChainJoint], q: ca.SX, base: np.ndarray, tool: np.ndarray | None
) -> RobotKinematics:
    """Chain joints root → tip (fixed ones included); ``q`` holds the movable ones in order.

    T_fi_o2 (fi: the frame of joint i after its motion, in which its axis a_i is given) is
    accumulated from the o2 end, so that J_r's column i, Ad(T_o2_fi) applied to the joint's
    unit twist, is [R_fiᵀ (a_i × p_fi); R_fiᵀ a_i] (revolute) or [R_fiᵀ a_i; 0] (prismatic)
    with (R_fi, p_fi) = T_fi_o2: the partial products are the pose's own, and no column needs
    rotating into o2 afterwards."""
    tail = se3.sx(tool if tool is not None else np.eye(4))  # T_fi_o2, from the tip back
    k = sum(joint.kind != "fixed" for joint in chain)
    cols: list[ca.SX] = [ca.SX()] * k
    for joint in reversed(chain):
        if joint.kind != "fixed":
            k -= 1
            axis = se3.sx(joint.axis.reshape(3, 1))
            rot_t = se3.rotation(tail).T
            if joint.kind == "revolute":
                lin = ca.mtimes(rot_t, ca.cross(axis, se3.translation(tail)))
                cols[k] = ca.vertcat(lin, ca.mtimes(rot_t, axis))
            else:
                cols[k] = ca.vertcat(ca.mtimes(rot_t, axis), ca.SX.zeros(3, 1))
            tail = se3.compose(_motion(joint, axis, q[k]), tail)
        tail = se3.compose(se3.sx(joint.origin), tail)
    return RobotKinematics(pose=se3.compose(se3.sx(base), tail), jacobian=ca.horzcat(*cols))


def _motion(joint: ChainJoint, axis: ca.SX, qi: ca.SX) -> ca.SX:
    if joint.kind == "prismatic":
        return se3.homogeneous(ca.SX.eye(3), axis * qi)
    return se3.homogeneous(_axis_angle(joint.axis, qi), ca.SX.zeros(3, 1))


def _axis_angle(axis: np.ndarray, angle: ca.SX) -> ca.SX:
    """Rodrigues; for a coordinate axis (±x, ±y, ±z) the exact elementary rotation."""
    a = snap(axis)
    for i in range(3):
        if abs(a[i]) == 1.0 and np.count_nonzero(a) == 1:
            return se3.axis_rotation(i, angle * float(a[i]))
    k = se3.skew(se3.sx(a.reshape(3, 1)))
    return ca.SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * ca.mtimes(k, k)
