"""The hybrid position-impedance-force control law (eq. 25) and the solver (eq. 8)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from itasc_spec.model.linalg import solve_spd


def bounded_control_law(
    w: ca.SX,
    kp: ca.SX,
    y: ca.SX,
    y_d: ca.SX,
    y_d_dot: ca.SX,
    c_y: ca.SX,
    tau_y: ca.SX,
    tau_y_d: ca.SX,
    tau_y_d_dot: ca.SX,
    travel: Sequence[float | None] = (),
) -> tuple[ca.SX, ca.SX]:
    """(ẏ_d°, cut): eq. 25, ẏ_d° = (1−W)(K_p(y_d−y) + ẏ_d) + W(K_p 𝔆_y(τ_y,d−τ_y) + 𝔆_y τ̇_y,d)
    (eq. 9 at w = 0, eq. 22 at w = 1), with the force branch of each output i that has a travel
    bound d_i (``travel[i]``, the search distance of a force-controlled approach; None: none)
    kept within the band |y_i − y_d,i| <= d_i (:func:`travel_bound`), and per output the
    velocity W (f − f_bounded) the bound took away (0 without a bound: then ẏ_d° is eq. 25's,
    operation for operation)."""
    position = kp * (y_d - y) + y_d_dot
    force = kp * ca.mtimes(c_y, tau_y_d - tau_y) + ca.mtimes(c_y, tau_y_d_dot)
    cut = ca.SX.zeros(force.shape[0], 1)
    if any(d is not None for d in travel):
        rows, cuts = [], []
        for i in range(force.shape[0]):
            d = travel[i] if i < len(travel) else None
            if d is None:
                rows.append(force[i])
                cuts.append(ca.SX(0))
                continue
            bounded = travel_bound(force[i], kp[i], y[i], y_d[i], float(d))
            rows.append(bounded)
            cuts.append(w[i] * (force[i] - bounded))
        force, cut = ca.vertcat(*rows), ca.vertcat(*cuts)
    return (1 - w) * position + w * force, cut


def travel_bound(f: ca.SX, kp: ca.SX, y: ca.SX, y_d: ca.SX, d: float) -> ca.SX:
    """The force-branch velocity ``f`` of one output kept within
    [min(K_p (y_d − d − y), 0), max(K_p (y_d + d − y), 0)]: inside the band |y − y_d| <= d the
    output approaches an edge no faster than a position loop at K_p would (K_p·T <= 1: no step
    passes the edge), beyond it no force moves it further out (it holds its position, and may
    move back in). No state: the band is relative to the set-point y_d. NaN stays NaN (the
    comparisons are false for NaN, unlike fmin/fmax)."""
    upper = kp * (y_d + d - y)
    lower = kp * (y_d - d - y)
    upper = ca.if_else(upper > 0, upper, 0)
    lower = ca.if_else(lower < 0, lower, 0)
    return ca.if_else(f > upper, upper, ca.if_else(f < lower, lower, f))


@dataclass(frozen=True)
class Eq8Parts:
    """The pieces of eq. 8 that the limit handling (:mod:`sns`) reuses."""

    a_w: ca.SX  # A W_q⁻¹ (m×n)
    gram: ca.SX  # A W_q⁻¹ Aᵀ (m×m), undamped
    multiplier: ca.SX  # μ = (A W_q⁻¹ Aᵀ + λ² W_y⁻¹)⁻¹ ẏ_d° (m×1)


def eq8_parts(
    a: ca.SX, ydot: ca.SX, joint_weights: ca.SX, conflict_weights: ca.SX, damping: ca.SX
) -> Eq8Parts:
    a_w = a / ca.repmat(joint_weights.T, a.shape[0], 1)  # A W_q⁻¹
    gram = ca.mtimes(a_w, a.T)
    damped = gram + damping**2 * ca.diag(1.0 / conflict_weights)
    return Eq8Parts(a_w, gram, solve_spd(damped, ydot))


def solve_joint_velocity(
    a: ca.SX, ydot: ca.SX, joint_weights: ca.SX, conflict_weights: ca.SX, damping: ca.SX
) -> ca.SX:
    """q̇_d = W_q⁻¹ Aᵀ (A W_q⁻¹ Aᵀ + λ² W_y⁻¹)⁻¹ ẏ_d° (eq. 8 with damping)."""
    parts = eq8_parts(a, ydot, joint_weights, conflict_weights, damping)
    return ca.mtimes(parts.a_w.T, parts.multiplier)
