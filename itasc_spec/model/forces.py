"""Force sensing: wrench from joint torques (eq. 19) and its feature/output form (eq. 20)."""

from __future__ import annotations

import casadi as ca

from itasc_spec.model.linalg import solve_spd


def wrench_from_torques(j_r: ca.SX, tau_ext: ca.SX, moving: int) -> ca.SX:
    """w_ext at o2: the least-squares wrench through J_r, J_rᵀ w ≈ τ_ext (eq. 19).

    ``moving``: how many joints (the first ones) move o2; the columns of J_r beyond are zero.
    With at least six, w = (J_r J_rᵀ)⁻¹ J_r τ_ext; with k < 6 (a link near the base) J_r J_rᵀ
    is singular and w = J_k (J_kᵀ J_k)⁻¹ τ_k over those k joints, the minimum-norm wrench
    that explains their torques (the wrench components no joint feels are unobservable).
    Both are pinv(J_rᵀ) τ_ext where J_r has full rank min(6, k).
    """
    if moving >= 6:
        return solve_spd(ca.mtimes(j_r, j_r.T), ca.mtimes(j_r, tau_ext))
    j_k = j_r[:, :moving]
    return ca.mtimes(j_k, solve_spd(ca.mtimes(j_k.T, j_k), tau_ext[:moving]))


def feature_forces(j_vkc: ca.SX, wrench_ext: ca.SX) -> ca.SX:
    """τ_f exerted by the robot on the environment: −J_vkcᵀ w_ext (eq. 20, action = −reaction)."""
    return -ca.mtimes(j_vkc.T, wrench_ext)
