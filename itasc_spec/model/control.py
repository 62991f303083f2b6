"""The hybrid position-impedance-force control law (eq. 25) and the solver (eq. 8)."""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from itasc_spec.model.linalg import solve_spd


def control_law(
    w: ca.SX,
    kp: ca.SX,
    y: ca.SX,
    y_d: ca.SX,
    y_d_dot: ca.SX,
    c_y: ca.SX,
    tau_y: ca.SX,
    tau_y_d: ca.SX,
    tau_y_d_dot: ca.SX,
) -> ca.SX:
    """ẏ_d° = (1−W)(K_p(y_d−y) + ẏ_d) + W(K_p 𝔆_y(τ_y,d−τ_y) + 𝔆_y τ̇_y,d).

    Reduces to eq. 9 at w = 0 and to eq. 22 at w = 1.
    """
    position = kp * (y_d - y) + y_d_dot
    force = kp * ca.mtimes(c_y, tau_y_d - tau_y) + ca.mtimes(c_y, tau_y_d_dot)
    return (1 - w) * position + w * force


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
