"""Saturation in the null space (SNS) on the damped weighted solver of eq. 8, as straight-line SX.

After Flacco, De Luca and Khatib (ICRA 2012, T-RO 2015); derivation and rules in docs/math.md,
"Saturation in the null space". With ``q̇⁰`` today's solution of eq. 8 and ``ẏ* = A q̇⁰`` the
task velocity it achieves:

* iteration 0 is ``q̇⁰`` itself: inside the box [lb, ub] it is the result, bit for bit;
* iteration k ≥ 1 holds the joint that limited iteration k−1 most at the bound it reached,
  removes it from the inversion (its column out of ``A W_q⁻¹ Aᵀ``) and solves the other joints
  for ``A q̇ = s ẏ*`` with the least W_q-weighted norm: ``q̇(s) = s a_k + b_k``;
* every iteration's candidate is its ``q̇(s)`` with the largest s ∈ [0, 1] inside the box
  (iteration 0: the uniform scaling ``s q̇⁰``); the result is the candidate with the largest s,
  the first at s = 1 ending the iterations;
* if no iteration has one (no s ≥ 0 fits: only with acceleration bounds that exclude q̇ = 0),
  the box's point nearest to 0, s = 0.

There are ``n − m`` iterations after the first (more held joints leave fewer free joints than
task rows). A reduced set whose inversion is singular, or whose solution does not reproduce
``s ẏ*`` to 1e-10, is not used. No branch depends on data: every iteration is computed and
the result selected with ``if_else``, so C, the FMU and the CasADi Function compute the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from itasc_spec.model.control import eq8_parts, solve_joint_velocity
from itasc_spec.model.linalg import ldl, ldl_solve

DBL_MAX = 1.7976931348623157e308
PIVOT_TOL = 1e-10  # an LDLᵀ pivot below this share of its diagonal entry: a singular set
RESIDUAL_TOL = 1e-10  # |A q̇ − s ẏ*|₁ allowed, relative to s |ẏ*|₁ + |A q̇_N|₁


@dataclass(frozen=True)
class SnsResult:
    qdot: ca.SX  # n×1, inside [lb, ub]
    scale: ca.SX  # 1×1, the task scaling s ∈ [0, 1]
    saturation: ca.SX  # n×1: +1 at ub, −1 at lb (held, or limiting s), 0 free


def select(c: ca.SX, x: ca.SX, y: ca.SX) -> ca.SX:
    """x where c, else y; exactly x (−0.0 included) where c. (``if_else`` adds the unselected
    branch's 0, which turns −0.0 into +0.0.)"""
    return ca.if_else(c, x, 0) - ca.if_else(c, 0, -y)


def _all(flags: list[ca.SX]) -> ca.SX:
    out = flags[0]
    for f in flags[1:]:
        out = ca.logic_and(out, f)
    return out


def _norm1(xs: list[ca.SX]) -> ca.SX:
    """Σ|x|: NaN where any x is NaN (fmax would drop it)."""
    return sum((ca.fabs(x) for x in xs[1:]), ca.fabs(xs[0]))


def _in_box(x: list[ca.SX], lb: ca.SX, ub: ca.SX) -> ca.SX:
    return _all([ca.logic_and(x[i] >= lb[i], x[i] <= ub[i]) for i in range(len(x))])


@dataclass
class _Candidate:
    """q̇(s) = s a + b of one iteration, at the largest s ∈ [0, 1] inside the box."""

    s: ca.SX  # that s (meaningful where ``fits``)
    fits: ca.SX  # some s ∈ [0, 1] fits
    onehot: list[ca.SX]  # the free joint whose bounds allow the least s (1.0 / 0.0)
    side: list[ca.SX]  # per joint, the bound it reaches as s grows: +1 ub, −1 lb
    has_critical: ca.SX


def _candidate(
    a: list[ca.SX], b: list[ca.SX], free: list[ca.SX] | None, lb: ca.SX, ub: ca.SX
) -> _Candidate:
    """The scaling of Flacco et al. for ``s a + b`` (held joints: free = 0, at a bound)."""
    n = len(a)
    s_hi, s_lo = ca.SX(1.0), ca.SX(0.0)
    best, idx = ca.SX(2.0), ca.SX(-1.0)  # the least per-joint s below 2 (2: not limiting)
    side = []
    for i in range(n):
        # a ≠ 0: s between (lb − b)/a and (ub − b)/a; a = 0: any s if lb ≤ b ≤ ub, else none
        to_ub, to_lb = (ub[i] - b[i]) / a[i], (lb[i] - b[i]) / a[i]
        inside = ca.logic_and(b[i] >= lb[i], b[i] <= ub[i])
        moving = a[i] != 0 if free is None else ca.logic_and(free[i] > 0, a[i] != 0)
        hi = ca.if_else(moving, ca.fmax(to_ub, to_lb), 3 * inside - 1)  # 2 or −1
        lo = ca.if_else(moving, ca.fmin(to_ub, to_lb), 2 - 3 * inside)  # −1 or 2
        s_hi, s_lo = ca.fmin(s_hi, hi), ca.fmax(s_lo, lo)
        better = hi < best
        best = ca.fmin(best, hi)
        idx = idx + better * (i - idx)
        side.append(ca.sign(a[i]) + (a[i] == 0) * (2 * (b[i] > ub[i]) - 1))
    onehot = [idx == i for i in range(n)]
    return _Candidate(s_hi, s_lo <= s_hi, onehot, side, idx >= 0)


def sns_joint_velocity(
    a: ca.SX,
    ydot: ca.SX,
    joint_weights: ca.SX,
    conflict_weights: ca.SX,
    damping: ca.SX,
    lb: ca.SX,
    ub: ca.SX,
) -> SnsResult:
    """The joint velocity of eq. 8 kept inside [lb, ub] by SNS (lb ≤ ub, neither NaN)."""
    m, n = a.shape
    eq8 = eq8_parts(a, ydot, joint_weights, conflict_weights, damping)
    qdot0 = solve_joint_velocity(a, ydot, joint_weights, conflict_weights, damping)
    # ẏ* = A q̇⁰ = ẏ_d° − λ² W_y⁻¹ μ: what eq. 8 achieves of ẏ_d° (all of it when λ = 0)
    target = ydot - damping**2 * (eq8.multiplier / conflict_weights)
    target_size = _norm1(list(target.nz))
    q0 = [qdot0[i] for i in range(n)]

    # the fallback: the box's point nearest to 0 (the fastest braking the bounds allow)
    best_q = [ca.fmin(ca.fmax(ca.SX(0.0), lb[i]), ub[i]) for i in range(n)]
    best_sat = [(ub[i] < 0) - (lb[i] > 0) for i in range(n)]
    best_s = ca.SX(-1.0)

    # iteration 0: q̇⁰ (taken as it is when inside the box) or its uniform scaling
    feasible0 = _in_box(q0, lb, ub)
    cand = _candidate(q0, [ca.SX(0.0)] * n, None, lb, ub)
    fits = ca.logic_and(cand.fits, _norm1(q0) <= DBL_MAX)  # q̇⁰ finite
    best_s = ca.if_else(fits, cand.s, best_s)
    best_q = [ca.if_else(fits, cand.s * q0[i], best_q[i]) for i in range(n)]
    best_sat = [ca.if_else(fits, cand.onehot[i] * cand.side[i], best_sat[i]) for i in range(n)]
    alive = ca.logic_and(ca.logic_not(feasible0), cand.has_critical)

    free = [ca.SX(1.0)] * n
    held = [ca.SX(0.0)] * n  # signed: +1 at ub, −1 at lb
    qn = [ca.SX(0.0)] * n  # q̇_N: the held joints' velocities
    a_qn = ca.SX.zeros(m, 1)  # A q̇_N
    gram = eq8.gram  # A diag(free / w) Aᵀ, its lower triangle read
    for _ in range(max(n - m, 0)):
        # hold the last iteration's critical joint at the bound it reached; take its column
        # out of the Gram matrix and put its motion into A q̇_N
        pick = cand.onehot
        p = ca.vertcat(*pick)
        bound = [ca.if_else(cand.side[i] > 0, ub[i], lb[i]) for i in range(n)]
        value = sum((pick[i] * bound[i] for i in range(1, n)), pick[0] * bound[0])
        held = [held[i] + pick[i] * (cand.side[i] - held[i]) for i in range(n)]
        qn = [ca.if_else(pick[i], value, qn[i]) for i in range(n)]
        free = [free[i] * (1 - pick[i]) for i in range(n)]
        column = ca.mtimes(a, p)
        gram = gram - ca.mtimes(ca.mtimes(eq8.a_w, p), column.T)
        a_qn = a_qn + column * value
        # the least-norm solution of A q̇ = s ẏ* with the held joints at q̇_N: s a_k + b_k
        fw = [free[i] / joint_weights[i] for i in range(n)]
        low, piv = ldl(gram)
        x = ca.mtimes(a.T, ldl_solve(low, piv, ca.horzcat(target, a_qn)))
        ak = [fw[i] * x[i, 0] for i in range(n)]
        bk = [qn[i] - fw[i] * x[i, 1] for i in range(n)]
        regular = _all(
            [ca.logic_and(gram[j, j] > 0, piv[j] > PIVOT_TOL * gram[j, j]) for j in range(m)]
        )
        cand = _candidate(ak, bk, free, lb, ub)
        q_k = [cand.s * ak[i] + bk[i] for i in range(n)]
        # A q̇ − s ẏ*: zero up to rounding on a regular set
        residual = ca.mtimes(a, ca.vertcat(*q_k)) - cand.s * target
        exact = _norm1(list(residual.nz)) <= RESIDUAL_TOL * (
            cand.s * target_size + _norm1(list(a_qn.nz))
        )
        better = _all([alive, regular, cand.fits, exact, cand.s > best_s])
        best_s = ca.if_else(better, cand.s, best_s)
        best_q = [ca.if_else(better, q_k[i], best_q[i]) for i in range(n)]
        limiting = cand.s < 1
        best_sat = [
            ca.if_else(better, held[i] + limiting * cand.onehot[i] * cand.side[i], best_sat[i])
            for i in range(n)
        ]
        done = ca.logic_and(cand.fits, ca.logic_not(limiting))
        alive = _all([alive, regular, cand.has_critical, ca.logic_not(done)])

    q, sat = [], []
    for i in range(n):
        qi = ca.if_else(ca.fabs(best_q[i]) <= DBL_MAX, best_q[i], 0)
        qi = ca.fmin(ca.fmax(qi, lb[i]), ub[i])  # rounding in s a + b
        q.append(select(feasible0, qdot0[i], qi))
        sat.append(ca.if_else(feasible0, 0, best_sat[i]))
    scale = ca.if_else(feasible0, 1, ca.fmax(best_s, 0))
    return SnsResult(qdot=ca.vertcat(*q), scale=scale, saturation=ca.vertcat(*sat))
