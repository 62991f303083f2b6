"""The virtual kinematic chain: pose T_o1_o2(χ_f) and body Jacobian J_vkc (J_f = −J_vkc)."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca

from itasc_spec.model import se3
from itasc_spec.spec.schema import PrimitiveType

# A rotation primitive's (cos, sin) of its coordinate; None for a translation.
Trig = Sequence[tuple[ca.SX, ca.SX] | None]


def exact_trig(prims: Sequence[PrimitiveType], chi: ca.SX) -> list[tuple[ca.SX, ca.SX] | None]:
    """(cos χ_i, sin χ_i) of every rotation primitive."""
    return [
        (ca.cos(chi[i]), ca.sin(chi[i])) if p.is_rotation else None for i, p in enumerate(prims)
    ]


def primitive_pose(
    ptype: PrimitiveType, value: ca.SX, trig: tuple[ca.SX, ca.SX] | None = None
) -> ca.SX:
    """One primitive: translation along / rotation about a local axis (a rotation's cosine and
    sine ``trig`` if given, else of ``value``)."""
    if ptype.is_rotation:
        c, s = trig if trig is not None else (ca.cos(value), ca.sin(value))
        return se3.homogeneous(se3.elementary_rotation(ptype.axis, c, s), ca.SX.zeros(3, 1))
    return se3.homogeneous(ca.SX.eye(3), se3.unit(ptype.axis) * value)


def vkc_pose_and_jacobian(
    prims: Sequence[PrimitiveType], chi: ca.SX, trig: Trig | None = None
) -> tuple[ca.SX, ca.SX]:
    """T_o1_o2(χ) and J_vkc (6×6): the twist of o2 w.r.t. o1, expressed/applied in o2.

    Column i is Ad(T_o2_fi) ξ_i with T_fi_o2 = P_{i+1} ⋯ P_6, accumulated from the o2 end so
    that every partial product is reused. ``trig``: the rotations' (cos, sin), if known.
    """
    trig = exact_trig(prims, chi) if trig is None else trig
    poses = [primitive_pose(p, chi[i], trig[i]) for i, p in enumerate(prims)]
    tail = se3.homogeneous(ca.SX.eye(3), ca.SX.zeros(3, 1))  # T_fi_o2, starting at i = 6
    cols: list[ca.SX] = [ca.SX()] * len(prims)
    for i in range(len(prims) - 1, -1, -1):
        rot_t = se3.rotation(tail).T  # R_o2_fi
        p_fi_o2 = se3.translation(tail)
        axis = se3.unit(prims[i].axis)
        if prims[i].is_rotation:
            # Ad(T_o2_fi) [0; a] = [R_o2_fi (a × p_fi_o2); R_o2_fi a]
            lin = ca.mtimes(rot_t, ca.cross(axis, p_fi_o2))
            cols[i] = ca.vertcat(lin, ca.mtimes(rot_t, axis))
        else:
            cols[i] = ca.vertcat(ca.mtimes(rot_t, axis), ca.SX.zeros(3, 1))
        tail = se3.compose(poses[i], tail)
    return tail, ca.horzcat(*cols)


def vkc_spatial_jacobian(
    prims: Sequence[PrimitiveType], chi: ca.SX, trig: Trig | None = None
) -> ca.SX:
    """J_s = Ad(T_o1_o2(χ)) J_vkc (6×6): the same twist of o2 w.r.t. o1, expressed in o1 and
    about o1's origin. Column i is Ad(T_o1_f(i-1)) ξ_i with T_o1_f(i-1) = P_1 ⋯ P_(i-1),
    accumulated from the o1 end: sparse where J_vkc is dense (its first columns). ``trig``:
    the rotations' (cos, sin), if known."""
    trig = exact_trig(prims, chi) if trig is None else trig
    head = se3.homogeneous(ca.SX.eye(3), ca.SX.zeros(3, 1))  # T_o1_f(i-1), from i = 1
    cols: list[ca.SX] = []
    for i, prim in enumerate(prims):
        axis = ca.mtimes(se3.rotation(head), se3.unit(prim.axis))
        if prim.is_rotation:
            # Ad(T) [0; a] = [p × R a; R a]
            cols.append(ca.vertcat(ca.cross(se3.translation(head), axis), axis))
        else:
            cols.append(ca.vertcat(axis, ca.SX.zeros(3, 1)))
        head = se3.compose(head, primitive_pose(prim, chi[i], trig[i]))
    return ca.horzcat(*cols)
