"""Symbolic (CasADi SX) rigid-body helpers, (linear, angular) order; the numeric ones are in
:mod:`itasc_spec.geometry`."""

from __future__ import annotations

import casadi as ca
import numpy as np

from itasc_spec.geometry import snap

# --- symbolic -------------------------------------------------------------------------------


def sx(a: np.ndarray | ca.SX) -> ca.SX:
    """A numeric matrix as SX (snapped), or an SX unchanged."""
    if isinstance(a, ca.SX):
        return a
    return ca.SX(ca.DM(snap(np.asarray(a, dtype=float))))


def homogeneous(rot: ca.SX, pos: ca.SX) -> ca.SX:
    top = ca.horzcat(rot, pos)
    return ca.vertcat(top, ca.horzcat(ca.SX.zeros(1, 3), ca.SX.ones(1, 1)))


def rotation(t: ca.SX) -> ca.SX:
    return t[:3, :3]


def translation(t: ca.SX) -> ca.SX:
    return t[:3, 3]


def inverse(t: ca.SX) -> ca.SX:
    rot_t = rotation(t).T
    return homogeneous(rot_t, -ca.mtimes(rot_t, translation(t)))


def skew(v: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -v[2], v[1]),
        ca.horzcat(v[2], 0, -v[0]),
        ca.horzcat(-v[1], v[0], 0),
    )


def vee_skew_part(m: ca.SX) -> ca.SX:
    """vee((M − Mᵀ)/2): the rotation vector of a small rotation M."""
    return 0.5 * ca.vertcat(m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1])


def adjoint(t: ca.SX) -> ca.SX:
    """Ad(T_a_b): twists expressed/applied in b → in a. [[R, skew(p) R], [0, R]]."""
    rot, pos = rotation(t), translation(t)
    top = ca.horzcat(rot, ca.mtimes(skew(pos), rot))
    return ca.vertcat(top, ca.horzcat(ca.SX.zeros(3, 3), rot))


def axis_rotation(axis: int, angle: ca.SX) -> ca.SX:
    """Rotation about the x (0), y (1) or z (2) axis."""
    return elementary_rotation(axis, ca.cos(angle), ca.sin(angle))


def elementary_rotation(axis: int, c: ca.SX, s: ca.SX) -> ca.SX:
    """Rotation about the x (0), y (1) or z (2) axis by the angle of cosine c and sine s."""
    if axis == 0:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == 1:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def unit(axis: int) -> ca.SX:
    e = ca.SX.zeros(3, 1)
    e[axis] = 1
    return e


def compose(*ts: ca.SX) -> ca.SX:
    """T1 · T2 · …, multiplying rotation and translation parts separately (no 4×4 row waste)."""
    rot, pos = rotation(ts[0]), translation(ts[0])
    for t in ts[1:]:
        pos = pos + ca.mtimes(rot, translation(t))
        rot = ca.mtimes(rot, rotation(t))
    return homogeneous(rot, pos)
