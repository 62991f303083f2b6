"""Saturation in the null space (SNS) on the damped weighted solver of eq. 8, as straight-line SX.

After Flacco, De Luca and Khatib (ICRA 2012, T-RO 2015); derivation in docs/math.md,
"Saturation in the null space". With ``q̇⁰`` today's solution of eq. 8, ``ẏ* = A q̇⁰`` the task
velocity it achieves and r = n − m the degree of redundancy:

* ``q̇⁰`` inside the box [lb, ub] is the result, bit for bit (s = 1);
* else iteration 0's candidate is the uniform scaling ``s q̇⁰``, and its critical joint (the one
  whose bounds allow the least s) is the first SNS joint;
* iterations 1 … r−1 hold the last critical joint at the bound it reaches, remove it from the
  inversion (its column out of ``A W_q⁻¹ Aᵀ``) and solve the other joints for ``A q̇ = s ẏ*``
  with the least W_q-weighted norm: ``q̇(s) = s a + b``, at its largest s ∈ [0, 1] in the box;
* the last stage leaves one degree of redundancy: with the held joints fixed, the solutions are
  ``q̇ = s a + b + t z`` (z spans the null space of the free joints' columns), and the largest s,
  then the least W_q-norm t, are found exactly over the polygon of (s, t) the bounds allow
  (``_plane``): for r = 1 (a 7-joint arm, a 6-D task) this is the optimum of "maximise s, then
  minimise ‖q̇‖_{W_q}", not an approximation of it;
* a q̇⁰ that is not finite is the result as it is (the step's status holds it: NONFINITE_RESULT);
* the result is the candidate with the largest s (the last stage's on a tie); a candidate is
  clipped into the box and used only if it reproduces ``s ẏ*`` to 1e-10, so no candidate can
  leave the box or distort the task; if none fits (no s ≥ 0: only with acceleration bounds that
  exclude q̇ = 0), the box's point nearest to 0, s = 0;
* the motion cap (``solver.motion_ratio`` κ): the result is moved towards iteration 0's until
  ‖q̇‖_W ≤ κ s ‖q̇⁰‖_W, so a task the limits block (one that would need many times eq. 8's joint
  motion per unit of task motion) is held, s = 0, instead of being followed at s ≈ 1e-3 with
  a null-space joint at its velocity limit (:func:`_motion_cap`).

No branch depends on data: every stage is computed and the result selected with ``if_else``,
so the CasADi Function, the C library and the FMU compute the same.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np

from itasc_spec.model.control import eq8_parts, solve_joint_velocity
from itasc_spec.model.linalg import ldl, ldl_solve
from itasc_spec.spec.schema import DEFAULT_MOTION_RATIO

DBL_MAX = 1.7976931348623157e308  # a float kernel holds FLT_MAX instead (backends/c/kernel.py)


@dataclass(frozen=True)
class SnsTolerances:
    """The decisions of SNS that rounding enters, for the precision the step is computed in."""

    pivot: float = 1e-10  # an LDLᵀ pivot below this share of its diagonal entry: a singular set
    residual: float = 1e-10  # |A q̇ − s ẏ*|₁ allowed, relative to s |ẏ*|₁ + |A q̇_N|₁ + …
    rounding: float = 1e-3  # … + this × a bound of Σ|A||q̇| (residual × rounding: 500 ulps)
    null: float = 1e-9  # a null-space motion component below this share of the largest: none
    at_bound: float = 1e-9  # this close to a bound (× the box's width, ≤ 1e6): saturated


# per C type of the step: double (the CasADi Function, the C library, the FMU) and float
# (--precision float: float's epsilon is 5e8 times double's, the same decisions in ulps)
SNS_TOLERANCES = {
    "double": SnsTolerances(),
    "float": SnsTolerances(pivot=1e-5, residual=1e-4, rounding=0.6, null=1e-4, at_bound=1e-5),
}
_DOUBLE = SNS_TOLERANCES["double"]


@dataclass(frozen=True)
class SnsResult:
    qdot: ca.SX  # n×1, inside [lb, ub]
    scale: ca.SX  # 1×1, the task scaling s ∈ [0, 1]
    saturation: ca.SX  # n×1: +1 at ub, −1 at lb, 0 free (all 0 when q̇⁰ is inside the box)


def null_space_joints(a_nominal: np.ndarray, count: int = 2) -> tuple[int, ...]:
    """The ``count`` joints that move most in the null space of A (m×n, numeric) at the nominal
    pose: the largest rows of an orthonormal basis of ker A; () when A has no null space."""
    m, n = a_nominal.shape
    if n <= m:
        return ()
    basis = np.linalg.svd(a_nominal)[2][m:]  # (n − m) × n, rows span ker A (full row rank)
    size = np.linalg.norm(basis, axis=0)
    return tuple(int(j) for j in np.argsort(-size, kind="stable")[:count])


def select(c: ca.SX, x: ca.SX, y: ca.SX) -> ca.SX:
    """x where c, else y; exactly x (−0.0 included) where c. (``if_else`` adds the unselected
    branch's 0, which turns −0.0 into +0.0.)"""
    return ca.if_else(c, x, 0) - ca.if_else(c, 0, -y)


def _tree(op: Callable[[ca.SX, ca.SX], ca.SX], xs: list[ca.SX]) -> ca.SX:
    """op over xs as a balanced tree: the same value for an associative, commutative op
    (fmin, fmax, logic_and; fmin and fmax drop NaN in any order), a shorter dependency chain
    in the generated C than a running reduction (the step's latency)."""
    while len(xs) > 1:
        xs = [op(xs[i], xs[i + 1]) if i + 1 < len(xs) else xs[i] for i in range(0, len(xs), 2)]
    return xs[0]


def _all(flags: list[ca.SX]) -> ca.SX:
    return _tree(ca.logic_and, flags)


def _norm1(xs: list[ca.SX]) -> ca.SX:
    """Σ|x|: NaN where any x is NaN (fmax would drop it)."""
    return sum((ca.fabs(x) for x in xs[1:]), ca.fabs(xs[0]))


def _in_box(x: list[ca.SX], lb: ca.SX, ub: ca.SX) -> ca.SX:
    return _all([ca.logic_and(x[i] >= lb[i], x[i] <= ub[i]) for i in range(len(x))])


def _clip(x: list[ca.SX], lb: ca.SX, ub: ca.SX) -> list[ca.SX]:
    return [ca.fmin(ca.fmax(x[i], lb[i]), ub[i]) for i in range(len(x))]


def _regular(gram: ca.SX, pivots: list[ca.SX], tol: float) -> ca.SX:
    """Every LDLᵀ pivot of ``gram`` positive and above ``tol`` of its diagonal entry."""
    m = gram.shape[0]
    return _all([ca.logic_and(gram[j, j] > 0, pivots[j] > tol * gram[j, j]) for j in range(m)])


def _interval(lo: ca.SX, hi: ca.SX, rate: ca.SX) -> tuple[ca.SX, ca.SX]:
    """The s with lo ≤ s·rate ≤ hi as (largest, least): (2, −1) for any s, (−1, 2) for none."""
    inv = 1 / rate  # one division (rate = 0: not used)
    to_hi, to_lo = hi * inv, lo * inv
    inside = ca.logic_and(lo <= 0, hi >= 0)
    moving = rate != 0
    return (
        ca.if_else(moving, ca.fmax(to_hi, to_lo), 3 * inside - 1),
        ca.if_else(moving, ca.fmin(to_hi, to_lo), 2 - 3 * inside),
    )


@dataclass
class _Scaled:
    """``s a + b`` at the largest s ∈ [0, 1] inside the box, and its critical joint."""

    s: ca.SX
    fits: ca.SX  # some s ∈ [0, 1] fits
    onehot: list[ca.SX]  # the joint whose bounds allow the least s (1.0 / 0.0 each)
    side: list[ca.SX]  # per joint, the bound it reaches as s grows: +1 ub, −1 lb
    has_critical: ca.SX


def _scaled(a: list[ca.SX], b: list[ca.SX], lb: ca.SX, ub: ca.SX) -> _Scaled:
    """The task scaling of Flacco et al. for ``s a + b`` (held joints: a = 0, b at a bound)."""
    n = len(a)
    highs, lows = [ca.SX(1.0)], [ca.SX(0.0)]
    least, idx = ca.SX(2.0), ca.SX(-1.0)  # the least per-joint s below 2 (2: not limiting)
    side = []
    for i in range(n):
        hi, lo = _interval(lb[i] - b[i], ub[i] - b[i], a[i])
        highs.append(hi)
        lows.append(lo)
        idx = idx + (hi < least) * (i - idx)
        least = ca.fmin(least, hi)
        side.append(ca.sign(a[i]) + (a[i] == 0) * (2 * (b[i] > ub[i]) - 1))
    s_hi, s_lo = _tree(ca.fmin, highs), _tree(ca.fmax, lows)
    return _Scaled(s_hi, s_lo <= s_hi, [idx == i for i in range(n)], side, idx >= 0)


def _plane(
    a: list[ca.SX],
    b: list[ca.SX],
    z: list[ca.SX],
    w: ca.SX,
    lb: ca.SX,
    ub: ca.SX,
    null_tol: float = _DOUBLE.null,
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The largest s ∈ [0, 1] for which some t puts ``s a + b + t z`` in the box, then the t of
    least W-norm at that s: (s, t, whether any s fits).

    Joint i with z_i ≠ 0 allows ``t ∈ [c_i − s d_i, e_i − s d_i]`` (d_i = a_i / z_i); some t
    fits all joints iff every lower end is below every upper end: for each pair i < k,
    ``c_i − s d_i ≤ e_k − s d_k`` and ``c_k − s d_k ≤ e_i − s d_i``, i.e.
    ``c_k − e_i ≤ s (d_k − d_i) ≤ e_k − c_i``, an interval of s. Joint i with z_i = 0 (a held
    joint among them, and one it moves by less than ``null_tol`` of the most) bounds s alone:
    ``lb_i ≤ s a_i + b_i ≤ ub_i``. Pairs with
    d_k = d_i are left out; the caller's residual check catches what that could miss.
    """
    n = len(a)
    highs, lows = [ca.SX(1.0)], [ca.SX(0.0)]
    # a joint that z moves by less than this share of the most is taken as not moved by t: its
    # component is then rounding (of a structural zero: the LWR's elbow, a joint output), and
    # dividing by it would give t-intervals of noise
    z_size = _tree(ca.fmax, [ca.fabs(z[i]) for i in range(n)])
    nz, d, c, e = [], [], [], []
    for i in range(n):
        lo, hi = lb[i] - b[i], ub[i] - b[i]
        nz.append(ca.fabs(z[i]) > null_tol * z_size)
        inv = 1 / z[i]
        up = z[i] > 0
        d.append(a[i] * inv)
        c.append(ca.if_else(up, lo, hi) * inv)
        e.append(ca.if_else(up, hi, lo) * inv)
        alone_hi, alone_lo = _interval(lo, hi, a[i])
        highs.append(ca.if_else(nz[i], 2, alone_hi))
        lows.append(ca.if_else(nz[i], -1, alone_lo))
    for i in range(n):
        for k in range(i + 1, n):
            both = ca.logic_and(nz[i], nz[k])
            per = 1 / (d[k] - d[i])  # one division per pair
            r1, r2 = (e[k] - c[i]) * per, (c[k] - e[i]) * per
            highs.append(ca.if_else(both, ca.fmax(r1, r2), 2))
            lows.append(ca.if_else(both, ca.fmin(r1, r2), -1))
    s_hi, s_lo = _tree(ca.fmin, highs), _tree(ca.fmax, lows)
    s = s_hi
    t_lo = _tree(ca.fmax, [ca.if_else(nz[i], c[i] - s * d[i], -DBL_MAX) for i in range(n)])
    t_hi = _tree(ca.fmin, [ca.if_else(nz[i], e[i] - s * d[i], DBL_MAX) for i in range(n)])
    # least ‖s a + b + t z‖_W over t: t = −zᵀW(s a + b) / zᵀW z, moved into [t_lo, t_hi]
    wz = [w[i] * z[i] for i in range(n)]
    num = sum((wz[i] * (s * a[i] + b[i]) for i in range(n)), ca.SX(0.0))
    den = sum((wz[i] * z[i] for i in range(n)), ca.SX(0.0))
    t = ca.fmin(ca.fmax(-num / den, t_lo), t_hi)
    return s, t, s_lo <= s_hi


def _motion_cap(
    best: tuple[ca.SX, list[ca.SX]],
    uniform: tuple[ca.SX, list[ca.SX]],
    q0: list[ca.SX],
    w: ca.SX,
    ratio: float,
) -> tuple[ca.SX, list[ca.SX]]:
    """SNS's result (s_c, q̇_c) held to the motion cap κ = ``ratio`` (docs/math.md, "A blocked
    task"): where ‖n_c‖_W > √(κ² − 1) s_c ‖q̇⁰‖_W (n = q̇ − s q̇⁰, the null-space part), the
    point ``q̇_u + λ (q̇_c − q̇_u)``, ``s_u + λ (s_c − s_u)`` of the segment to iteration 0's
    result (s_u, q̇_u: the uniform scaling, ρ = 1; or the box's point nearest 0 with s = −1
    when none fits) with the largest λ ∈ [0, 1) within the cap; else q̇_c in every bit (also
    where a norm overflows: NaN compares false). From the uniform end, so that a small λ
    gives s and q̇ exact relative to their size (no cancellation)."""
    (s_c, q_c), (s_u, q_u) = best, uniform
    n = len(q0)
    s_c0, s_u0 = ca.fmax(s_c, 0), ca.fmax(s_u, 0)
    task = math.sqrt(ratio * ratio - 1) * ca.sqrt(
        sum((w[i] * q0[i] * q0[i] for i in range(1, n)), w[0] * q0[0] * q0[0])
    )
    null = [q_c[i] - s_c0 * q0[i] for i in range(n)]
    null_size = ca.sqrt(sum((w[i] * null[i] * null[i] for i in range(1, n)), w[0] * null[0] ** 2))
    # on the segment n = λ n_c (n_u = 0) and s = s_u + λ (s_c − s_u): the cap is λ D ≤ N with
    # D = ‖n_c‖ − task (s_c − s_u), N = task · s_u (0 when no uniform scaling fits: λ = 0)
    over = null_size - task * (s_c0 - s_u0)
    room = task * s_u0
    keep = ca.logic_not(over > room)
    lam = room / ca.if_else(keep, 1, over)  # over > room ≥ 0 where it is used
    q = [select(keep, q_c[i], q_u[i] + lam * (q_c[i] - q_u[i])) for i in range(n)]
    return select(keep, s_c, s_u + lam * (s_c - s_u)), q


def sns_joint_velocity(
    a: ca.SX,
    ydot: ca.SX,
    joint_weights: ca.SX,
    conflict_weights: ca.SX,
    damping: ca.SX,
    lb: ca.SX,
    ub: ca.SX,
    null_joints: tuple[int, ...] = (),
    tol: SnsTolerances = _DOUBLE,
    motion_ratio: float = DEFAULT_MOTION_RATIO,
) -> SnsResult:
    """The joint velocity of eq. 8 kept inside [lb, ub] by SNS (lb ≤ ub, neither NaN).

    ``null_joints``: joints that move in the task's null space at the nominal pose
    (:func:`null_space_joints`); the last stage uses the best conditioned of their null-space
    motions (and of the last critical joint's, after SNS iterations or when none is given). A
    joint the task fixes (the LWR's elbow in a 6-D task, a joint output's joint) has none.

    ``motion_ratio`` κ ≥ 1 (inf: no cap): the result spends at most κ times the joint motion
    of eq. 8 for the task velocity it achieves, ‖q̇‖_W ≤ κ s ‖q̇⁰‖_W; a task that needs more
    (a blocked task) is held (:func:`_motion_cap`)."""
    m, n = a.shape
    eq8 = eq8_parts(a, ydot, joint_weights, conflict_weights, damping)
    qdot0 = solve_joint_velocity(a, ydot, joint_weights, conflict_weights, damping)
    # ẏ* = A q̇⁰ = ẏ_d° − λ² W_y⁻¹ μ: what eq. 8 achieves of ẏ_d° (all of it when λ = 0)
    target = ydot - damping**2 * (eq8.multiplier / conflict_weights)
    target_size = _norm1(list(target.nz))
    q0 = [qdot0[i] for i in range(n)]

    # √(m · trace(A W_q⁻¹ Aᵀ)) bounds Σ_rj |A_rj| |q_j| / ‖q‖_W (Cauchy–Schwarz)
    a_size = ca.sqrt(m * sum((eq8.gram[r, r] for r in range(m)), ca.SX(0.0)))

    def exact(q: list[ca.SX], s: ca.SX) -> ca.SX:
        """A q = s ẏ* up to rounding: relative to s ẏ* (the issue's "not distorted"), and at
        least the rounding of A q itself (a task at rest, s → 0, with null-space motion). A
        candidate whose held joints' motion A q̇_N the others cancel less exactly is not used:
        one with a smaller s (at worst the uniform scaling of q̇⁰) is."""
        residual = ca.mtimes(a, ca.vertcat(*q)) - s * target
        q_size = ca.sqrt(sum((joint_weights[j] * q[j] ** 2 for j in range(n)), ca.SX(0.0)))
        size = s * target_size + tol.rounding * a_size * q_size
        return _norm1(list(residual.nz)) <= tol.residual * size

    # the fallback: the box's point nearest to 0 (the fastest braking the bounds allow)
    best_s, best_q = ca.SX(-1.0), _clip([ca.SX(0.0)] * n, lb, ub)

    # iteration 0: q̇⁰ (the result when inside the box) or its uniform scaling
    feasible0 = _in_box(q0, lb, ub)
    crit = _scaled(q0, [ca.SX(0.0)] * n, lb, ub)
    fits = ca.logic_and(crit.fits, _norm1(q0) <= DBL_MAX)  # q̇⁰ finite
    best_s = ca.if_else(fits, crit.s, best_s)
    uniform = _clip([crit.s * q for q in q0], lb, ub)
    best_q = [ca.if_else(fits, uniform[i], best_q[i]) for i in range(n)]
    alive = ca.logic_not(feasible0)
    uniform_s, uniform_q = best_s, best_q  # ‖q̇‖_W = s ‖q̇⁰‖_W: within any motion cap

    # the SNS iterations 1 … r−1, then the last stage, on the set of joints held so far
    r = max(n - m, 0)
    qn = [ca.SX(0.0)] * n  # q̇_N: the held joints' velocities
    a_qn = ca.SX.zeros(m, 1)  # A q̇_N
    free = [ca.SX(1.0)] * n
    fw = [1.0 / joint_weights[i] for i in range(n)]  # W_q⁻¹ on the free joints, 0 on held ones
    gram = eq8.gram  # A diag(fw) Aᵀ (its lower triangle is read)
    a_k, b_k = q0, [ca.SX(0.0)] * n  # the set's least-norm solutions: q̇(s) = s a_k + b_k
    factors = ldl(gram) if r == 1 else None
    for _ in range(1, r):
        # hold the last critical joint at the bound it reached: its column out of the
        # inversion, its motion into A q̇_N
        alive = ca.logic_and(alive, crit.has_critical)
        pick = crit.onehot
        p = ca.vertcat(*pick)
        bound = [ca.if_else(crit.side[i] > 0, ub[i], lb[i]) for i in range(n)]
        value = sum((pick[i] * bound[i] for i in range(1, n)), pick[0] * bound[0])
        qn = [ca.if_else(pick[i], value, qn[i]) for i in range(n)]
        column = ca.mtimes(a, p)
        a_qn = a_qn + column * value
        gram = gram - ca.mtimes(ca.mtimes(eq8.a_w, p), column.T)
        free = [free[i] * (1 - pick[i]) for i in range(n)]
        fw = [fw[i] * (1 - pick[i]) for i in range(n)]
        factors = ldl(gram)
        alive = ca.logic_and(alive, _regular(gram, factors[1], tol.pivot))
        x = ca.mtimes(a.T, ldl_solve(*factors, ca.horzcat(target, a_qn)))
        a_k = [fw[i] * x[i, 0] for i in range(n)]
        b_k = [qn[i] - fw[i] * x[i, 1] for i in range(n)]
        crit = _scaled(a_k, b_k, lb, ub)
        q_k = _clip([crit.s * a_k[i] + b_k[i] for i in range(n)], lb, ub)
        better = _all([alive, crit.fits, exact(q_k, crit.s), crit.s > best_s])
        best_s = ca.if_else(better, crit.s, best_s)
        best_q = [ca.if_else(better, q_k[i], best_q[i]) for i in range(n)]
        alive = ca.logic_and(alive, crit.s < 1)
    if factors is not None:
        # the last stage: one degree of redundancy is left, a null-space motion z (e_j
        # projected onto the null space of the free joints' columns: A z = 0, W-orthogonal);
        # the best (s, t) of s a_k + b_k + t z in the box
        valid = ca.logic_and(alive, _regular(gram, factors[1], tol.pivot))
        gs = [[free[i] if i == j else ca.SX(0.0) for i in range(n)] for j in null_joints]
        if r > 1 or not gs:
            gs.append(crit.onehot)
            valid = ca.logic_and(valid, crit.has_critical)
        g = ca.horzcat(*[ca.vertcat(*gj) for gj in gs])
        x = ca.mtimes(a.T, ldl_solve(*factors, ca.mtimes(a, g)))
        z, size = None, None
        for c in range(len(gs)):  # ‖z‖²_W = w_j z_j: the larger, the better conditioned
            zc = [g[i, c] - fw[i] * x[i, c] for i in range(n)]
            sc = sum((g[i, c] * joint_weights[i] * zc[i] for i in range(n)), ca.SX(0.0))
            if z is None or size is None:
                z, size = zc, sc
            else:
                z = [ca.if_else(sc > size, zc[i], z[i]) for i in range(n)]
                size = ca.fmax(sc, size)
        assert z is not None
        s_k, t_k, fits_k = _plane(a_k, b_k, z, joint_weights, lb, ub, tol.null)
        q_k = _clip([s_k * a_k[i] + b_k[i] + t_k * z[i] for i in range(n)], lb, ub)
        better = _all([valid, fits_k, exact(q_k, s_k), s_k >= best_s])
        best_s = ca.if_else(better, s_k, best_s)
        best_q = [ca.if_else(better, q_k[i], best_q[i]) for i in range(n)]

    if r >= 1 and motion_ratio < math.inf:
        best_s, best_q = _motion_cap(
            (best_s, best_q), (uniform_s, uniform_q), q0, joint_weights, motion_ratio
        )

    # q̇⁰ itself where it is inside the box, and where it is not finite (eq. 8 at a singularity
    # or an overflow): the step is then held as today's is (NONFINITE_RESULT), not hidden
    keep0 = ca.logic_or(feasible0, ca.logic_not(_norm1(q0) <= DBL_MAX))
    q, sat = [], []
    for i in range(n):
        qi = ca.if_else(ca.fabs(best_q[i]) <= DBL_MAX, best_q[i], 0)
        qi = ca.fmin(ca.fmax(qi, lb[i]), ub[i])
        q.append(select(keep0, qdot0[i], qi))
        near = tol.at_bound * ca.fmin(ub[i] - lb[i], 1e6)
        side = ca.if_else(qi >= ub[i] - near, 1, -(qi <= lb[i] + near))
        sat.append(ca.if_else(keep0, 0, side))
    scale = ca.if_else(keep0, 1, ca.fmax(best_s, 0))
    return SnsResult(qdot=ca.vertcat(*q), scale=scale, saturation=ca.vertcat(*sat))
