"""Compliance maps: robot (eqs. 13-14), environment via the Adjoint (eqs. 15-16), output (17-18).

Every compliance here is symmetric, and so is every product ``M 𝔆 Mᵀ`` of one: those are
computed on their upper triangle and mirrored (exactly symmetric results, ~40 % fewer
operations than the full products).
"""

from __future__ import annotations

import casadi as ca

from itasc_spec.model.linalg import solve


def joint_compliance(joint_stiffness: ca.SX) -> ca.SX:
    """𝔆_q = K_q⁻¹ (eq. 13), K_q diagonal [N·m/rad] → [rad/(N·m)]."""
    return ca.diag(1.0 / joint_stiffness)


def symmetric_part(c: ca.SX) -> ca.SX:
    """(𝔆 + 𝔆ᵀ) / 2: the part of a run-time compliance that acts (its diagonal exactly as given,
    and all of it if it is symmetric, as the spec loader demands)."""
    n = c.shape[0]
    out = ca.SX.zeros(n, n)
    for i in range(n):
        out[i, i] = c[i, i]
        for j in range(i + 1, n):
            out[i, j] = out[j, i] = (c[i, j] + c[j, i]) * 0.5
    return out


def congruence(m: ca.SX, c: ca.SX) -> ca.SX:
    """M 𝔆 Mᵀ for a symmetric 𝔆 (dense or sparse), from its upper triangle."""
    n = m.shape[0]
    mc = ca.mtimes(m, c)
    out = ca.SX.zeros(n, n)
    for i in range(n):
        for j in range(i, n):
            v = ca.mtimes(mc[i, :], m[j, :].T)
            out[i, j] = v
            if j != i:
                out[j, i] = v
    return out


def feature_compliance(j_spatial: ca.SX, compliance_o1: ca.SX) -> ca.SX:
    """𝔆_f = J_f⁻¹ Ad(T_o2_o1) 𝔆_o1 Ad(T_o2_o1)ᵀ J_f⁻ᵀ: o1's compliance moved to o2 (eq. 15),
    then to the feature coordinates (eq. 17); the sign of J_f = −J_vkc cancels. J_vkc⁻¹
    Ad(T_o2_o1) is the inverse of the VKC's Jacobian in o1 (``j_spatial``,
    :func:`~itasc_spec.model.vkc.vkc_spatial_jacobian`), sparse, so the congruence is taken
    through it directly."""
    m = solve(j_spatial, ca.SX.eye(j_spatial.shape[0]))
    return congruence(m, symmetric_part(compliance_o1))


def output_compliance(a: ca.SX, c_q: ca.SX) -> ca.SX:
    """Robot part of 𝔆_y: A 𝔆_q Aᵀ (eqs. 14, 17, 18 for stacked tasks, see docs/math.md)."""
    return congruence(a, c_q)
