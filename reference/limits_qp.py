"""Plain NumPy / SciPy / proxsuite reference for the joint limit handling (docs/math.md, "Joint
velocity bounds" and "Saturation in the null space").

The oracle the CasADi ``model/limits.py`` and ``model/sns.py`` are checked against. It must not
import casadi or anything from ``itasc_spec``: the bounds are written from docs/math.md, and the
limited joint velocity is not computed by SNS at all but as the optimum of

    maximise s  subject to  A q̇ = s ẏ,  lb ≤ q̇ ≤ ub,  0 ≤ s ≤ 1           (an LP, HiGHS)
    minimise q̇ᵀ W_q q̇  subject to  A q̇ = s_opt ẏ,  lb ≤ q̇ ≤ ub         (a QP, proxsuite)

then held to the motion cap of docs/math.md ("A blocked task", :func:`capped`): at most κ times
the joint motion ‖q̇‖_W of the unlimited least-norm solution for the same task velocity, on the
segment from the uniform scaling of that solution to the optimum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import proxsuite
from scipy.optimize import linprog

GUARD = 1e-9  # kept from each position limit besides the margin (docs/math.md)


def joint_velocity_bounds(
    lower: np.ndarray,
    upper: np.ndarray,
    velocity: np.ndarray,
    acceleration: np.ndarray,
    margin: np.ndarray,
    q_cmd: np.ndarray,
    qdot_prev: np.ndarray,
    period: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(lb, ub) per joint, as docs/math.md defines them (±inf where a limit is not given)."""
    n = len(q_cmd)
    lb, ub = np.zeros(n), np.zeros(n)
    if not (np.isfinite(period) and period > 0):
        return lb, ub
    for i in range(n):
        v, a = velocity[i], acceleration[i]
        if not np.isfinite(q_cmd[i]) or (np.isfinite(a) and not np.isfinite(qdot_prev[i])):
            continue
        lo_r, hi_r = -v, v
        if np.isfinite(a):
            lo_r = min(max(qdot_prev[i] - a * period, -v), v)
            hi_r = min(max(qdot_prev[i] + a * period, -v), v)

        def speed(d: float, a: float = a) -> float:
            d = max(d, 0.0)
            if not np.isfinite(a):
                return d / period
            # the largest v with T v + v²/(2a) ≤ d: the root of v² + 2aT v − 2ad
            return float(-a * period + np.sqrt((a * period) ** 2 + 2 * a * d))

        q_hi = upper[i] - margin[i] - GUARD
        q_lo = lower[i] + margin[i] + GUARD
        u_p = speed(q_hi - q_cmd[i]) if np.isfinite(q_hi) else np.inf
        l_p = -speed(q_cmd[i] - q_lo) if np.isfinite(q_lo) else -np.inf
        ub[i] = min(max(u_p, lo_r), hi_r)
        lb[i] = min(max(l_p, lo_r), hi_r)
    return lb, ub


@dataclass
class Optimum:
    s: float  # the largest task scaling
    qdot: np.ndarray  # the least W_q-norm joint velocity at that scaling
    capped: bool = False  # moved by the motion cap (:func:`capped`)


def max_scaling(a: np.ndarray, ydot: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float | None:
    """The LP: the largest s ∈ [0, 1] with A q̇ = s ẏ and lb ≤ q̇ ≤ ub; None if none."""
    m, n = a.shape
    cost = np.zeros(n + 1)
    cost[-1] = -1.0
    a_eq = np.hstack([a, -ydot.reshape(m, 1)])
    bounds = [
        (None if np.isinf(lo) else lo, None if np.isinf(hi) else hi)
        for lo, hi in zip(lb, ub, strict=True)
    ] + [(0.0, 1.0)]
    res = linprog(cost, A_eq=a_eq, b_eq=np.zeros(m), bounds=bounds, method="highs")
    return float(res.x[-1]) if res.status == 0 else None


def least_norm(
    a: np.ndarray, target: np.ndarray, weights: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> np.ndarray | None:
    """The QP: the least W_q-norm q̇ with A q̇ = target and lb ≤ q̇ ≤ ub; None if it fails."""
    m, n = a.shape
    qp = proxsuite.proxqp.dense.QP(n, m, n)
    qp.settings.eps_abs = 1e-10
    qp.settings.eps_rel = 0.0
    # its default infeasibility tests stop early, at the LP's vertex, as "infeasible"
    qp.settings.eps_primal_inf = qp.settings.eps_dual_inf = 1e-30
    qp.settings.max_iter = 100_000
    qp.init(
        2.0 * np.diag(weights), np.zeros(n), a, target, np.eye(n), np.maximum(lb, -1e20),
        np.minimum(ub, 1e20),
    )  # fmt: skip
    qp.solve()
    x = np.array(qp.results.x)
    scale = 1.0 + np.abs(target).max()
    if not (np.abs(a @ x - target).max() <= 1e-8 * scale and np.all(x >= lb - 1e-8)):
        return None
    return x if np.all(x <= ub + 1e-8) else None


def optimum(
    a: np.ndarray, ydot: np.ndarray, weights: np.ndarray, lb: np.ndarray, ub: np.ndarray
) -> Optimum | None:
    """Maximise s, then minimise the weighted norm at that s (a hair below it, so that the LP's
    tolerance does not make the QP infeasible)."""
    s = max_scaling(a, ydot, lb, ub)
    if s is None:
        return None
    for shrink in (1e-9, 1e-7, 1e-5):
        s_qp = s * (1.0 - shrink)
        qdot = least_norm(a, s_qp * ydot, weights, lb, ub)
        if qdot is not None:
            return Optimum(s, qdot)
    return Optimum(s, np.full(len(lb), np.nan))


def least_norm_unlimited(a: np.ndarray, ydot: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """The least W_q-norm q̇ with A q̇ = ẏ and no bounds (a least-squares solve in √W q̇)."""
    root = np.sqrt(weights)
    return np.linalg.lstsq(a / root, ydot, rcond=None)[0] / root


def uniform_scaling(q0: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float | None:
    """The largest s ∈ [0, 1] with lb ≤ s q̇⁰ ≤ ub; None if there is none."""
    lo, hi = 0.0, 1.0
    for q, low, up in zip(q0, lb, ub, strict=True):
        if q == 0.0:
            if not low <= 0.0 <= up:
                return None
            continue
        a, b = sorted((low / q, up / q))
        lo, hi = max(lo, a), min(hi, b)
    return hi if lo <= hi else None


def capped(
    a: np.ndarray,
    ydot: np.ndarray,
    weights: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    ratio: float,
) -> Optimum | None:
    """The limited joint velocity with the motion cap κ = ``ratio`` (docs/math.md, "A blocked
    task"): the optimum (s*, q̇*) of :func:`optimum`, and the uniform scaling (s_u, s_u q̇⁰)
    of the unlimited least-norm q̇⁰; the point of the segment between them with the largest s
    and ‖q̇‖_W ≤ κ s ‖q̇⁰‖_W. Without a uniform scaling (no s with s q̇⁰ in the box) an optimum
    beyond the cap gives s = 0 and the box's point nearest 0. None where :func:`optimum` is."""
    opt = optimum(a, ydot, weights, lb, ub)
    if opt is None or not np.all(np.isfinite(opt.qdot)):
        return opt
    q0 = least_norm_unlimited(a, ydot, weights)
    s_u = uniform_scaling(q0, lb, ub)

    def norm(x: np.ndarray) -> float:
        return float(np.sqrt(np.sum(weights * x * x)))

    def within(s: float, q: np.ndarray) -> bool:
        return norm(q) <= ratio * s * norm(q0) * (1 + 1e-12)

    if within(opt.s, opt.qdot):
        return opt
    if s_u is None:
        return Optimum(0.0, np.clip(0.0, lb, ub), True)
    # q̇(λ) = s(λ) q̇⁰ + λ n*, n* = q̇* − s* q̇⁰ ∈ ker A (W-orthogonal to q̇⁰):
    # ‖q̇(λ)‖² = s(λ)² ‖q̇⁰‖² + λ² ‖n*‖² ≤ κ² s(λ)² ‖q̇⁰‖²  ⇔  λ ‖n*‖ ≤ √(κ² − 1) s(λ) ‖q̇⁰‖
    task = np.sqrt(ratio**2 - 1) * norm(q0)
    lam = task * s_u / (norm(opt.qdot - opt.s * q0) - task * (opt.s - s_u))
    return Optimum(s_u + lam * (opt.s - s_u), s_u * q0 + lam * (opt.qdot - s_u * q0), True)
