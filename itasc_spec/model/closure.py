"""Loop closure (eq. 1) by a fixed number of Newton steps, so that it can be emitted as C.

Two error measures of T_e = T_vkc(χ)⁻¹ T_rob, both in the VKC's o2 frame:

- the Newton error ``pose_error`` = [p_e; vee((R_e − R_eᵀ)/2)], whose rotation part is
  sin θ · n: cheap and quadratically convergent near the solution, but also zero at a rotation
  error of θ = π, a false closure (issue 10);
- the residual ``closure_residual`` = sqrt(‖p_e‖² + θ²) with θ = atan2(‖vee‖, (tr R_e − 1)/2)
  ∈ [0, π], the whole SE(3) error with the rotation as an angle: π at a π error, never 0 off
  the solution. Every convergence test (the status bit, the start-up closure) uses it.

``log_error`` = [p_e; θ n] (the rotation's log map, also defined at θ = π) drives the damped
Newton steps of the start-up branch search (:mod:`itasc_spec.model.startup`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import casadi as ca

from itasc_spec.model import se3
from itasc_spec.model.linalg import solve
from itasc_spec.model.vkc import exact_trig, vkc_pose_and_jacobian
from itasc_spec.spec.schema import PrimitiveType

# below this |sin θ| the log map is taken from the small-angle (θ ≈ sin θ) or the θ ≈ π formula
_LOG_SIN_EPS = 1e-7


def _error_parts(t_vkc: ca.SX, t_rob: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(p_e, R_e) of T_e = T_vkc⁻¹ T_rob."""
    rot_t = se3.rotation(t_vkc).T
    p_e = ca.mtimes(rot_t, se3.translation(t_rob) - se3.translation(t_vkc))
    r_e = ca.mtimes(rot_t, se3.rotation(t_rob))
    return p_e, r_e


def pose_error(t_vkc: ca.SX, t_rob: ca.SX) -> ca.SX:
    """e = [p_e; vee((R_e − R_eᵀ)/2)] of T_e = T_vkc⁻¹ T_rob, in the VKC's o2 frame."""
    p_e, r_e = _error_parts(t_vkc, t_rob)
    return ca.vertcat(p_e, se3.vee_skew_part(r_e))


def rotation_angle(r_e: ca.SX) -> ca.SX:
    """θ ∈ [0, π] of the rotation R_e, as atan2(sin θ, cos θ) (accurate at 0 and at π)."""
    v = se3.vee_skew_part(r_e)
    cos_t = 0.5 * (r_e[0, 0] + r_e[1, 1] + r_e[2, 2] - 1)
    return ca.atan2(ca.norm_2(v), cos_t)


def closure_residual(t_vkc: ca.SX, t_rob: ca.SX) -> ca.SX:
    """sqrt(‖p_e‖² + θ²) [m|rad]: the whole SE(3) closure error, the rotation as an angle.
    ‖p_e‖ is taken before the rotation into o2, which keeps it (9 products fewer)."""
    r_e = ca.mtimes(se3.rotation(t_vkc).T, se3.rotation(t_rob))
    theta = rotation_angle(r_e)
    d = se3.translation(t_rob) - se3.translation(t_vkc)
    return ca.sqrt(ca.sumsqr(d) + theta * theta)


def log_error(t_vkc: ca.SX, t_rob: ca.SX) -> ca.SX:
    """[p_e; θ n]: the position error and the log map of R_e (zero only at the solution).

    θ n = v θ / sin θ with v = vee((R_e − R_eᵀ)/2) = sin θ n; for |sin θ| ≤ 1e-7 either
    θ n = v (θ ≈ 0) or, for θ ≈ π, n from the symmetric part (R_e + R_eᵀ)/2 − cos θ I
    = (1 − cos θ) n nᵀ (its largest column), signed along v.
    """
    p_e, r_e = _error_parts(t_vkc, t_rob)
    v = se3.vee_skew_part(r_e)
    sin_t = ca.norm_2(v)
    cos_t = 0.5 * (r_e[0, 0] + r_e[1, 1] + r_e[2, 2] - 1)
    theta = ca.atan2(sin_t, cos_t)
    sym = 0.5 * (r_e + r_e.T) - cos_t * ca.SX.eye(3)
    b0, b1, b2 = sym[0, 0], sym[1, 1], sym[2, 2]
    first = ca.logic_and(b0 >= b1, b0 >= b2)
    col = ca.if_else(first, sym[:, 0], ca.if_else(b1 >= b2, sym[:, 1], sym[:, 2]))
    bkk = ca.if_else(first, b0, ca.if_else(b1 >= b2, b1, b2))
    n = col / ca.sqrt(bkk * (1 - cos_t))
    n = ca.if_else(ca.dot(n, v) < 0, -n, n)
    w = ca.if_else(
        sin_t > _LOG_SIN_EPS,
        v * (theta / sin_t),
        ca.if_else(cos_t > 0, v, theta * n),
    )
    return ca.vertcat(p_e, w)


# The Newton steps after the first move each rotation coordinate by at most this much [rad],
# where the series of :func:`_small_angle` are within 2e-13 (at 1 kHz such a step is 4e-9 rad
# with the joints at their velocity limits, where they are exact to rounding).
SERIES_STEP = 0.05


class Closure(NamedTuple):
    """The per-step loop closure of one task (:func:`close_loop`), all at χ_f."""

    chi: ca.SX  # χ_f
    jac: ca.SX  # J_vkc(χ_f)
    residual: ca.SX  # closure_residual(χ_f)
    t_vkc: ca.SX  # T_vkc(χ_f)
    trig: list[tuple[ca.SX, ca.SX] | None]  # (cos, sin) of χ_f's rotation coordinates


def _small_angle(d: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(cos d, sin d) for |d| ≤ SERIES_STEP by their Taylor series to degree 6 and 5: exact
    to rounding for |d| ≤ 3e-3 (the first omitted terms d⁸/8! and d⁷/7! below 2e-22, far below
    an ulp of 1), and within 1e-15 and 2e-13 at the limit, where a step is far from converged
    and only has to be far inside the closure tolerance (1e-6)."""
    d2 = d * d
    cos_d = 1 + d2 * (-1 / 2 + d2 * (1 / 24 + d2 * (-1 / 720)))
    sin_d = d * (1 + d2 * (-1 / 6 + d2 * (1 / 120)))
    return cos_d, sin_d


def _advance(
    prims: Sequence[PrimitiveType],
    chi: ca.SX,
    trig: list[tuple[ca.SX, ca.SX] | None],
    step: ca.SX,
) -> tuple[ca.SX, list[tuple[ca.SX, ca.SX] | None]]:
    """χ + step, each rotation coordinate's step limited to ±SERIES_STEP (to an ulp of the
    step; a non-finite step stays non-finite), and the new (cos, sin) from the old by angle
    addition: no sin/cos of χ itself."""
    coords: list[ca.SX] = []
    new_trig: list[tuple[ca.SX, ca.SX] | None] = []
    for i, old in enumerate(trig):
        if old is None:
            coords.append(chi[i] + step[i])
            new_trig.append(None)
            continue
        limited = ca.fmin(ca.fmax(step[i], -SERIES_STEP), SERIES_STEP)
        # the step itself if within the limit (step − 0), the limit to an ulp of the step if
        # beyond (at most 0.0625 rad, where the series are within 1e-12, for a step near 5e14;
        # no move for a larger one), and NaN for a NaN or infinite step (which fmin and fmax
        # alone would turn into ±SERIES_STEP)
        d = step[i] - (step[i] - limited)
        (c, s), (cd, sd) = old, _small_angle(d)
        coords.append(chi[i] + d)
        new_trig.append((c * cd - s * sd, s * cd + c * sd))
    return ca.vertcat(*coords), new_trig


def close_loop(
    prims: Sequence[PrimitiveType], t_rob: ca.SX, chi_guess: ca.SX, iterations: int
) -> Closure:
    """χ ← χ + J_vkc(χ)⁻¹ e(χ), ``iterations`` times (e: :func:`pose_error`).

    The first step is taken in full, with sin and cos of the new χ; every later one moves a
    rotation coordinate by at most SERIES_STEP (at 1 kHz they move by the first step's error
    squared: 4e-9 rad with the joints at their velocity limits), its sine and cosine by angle
    addition from the last ones. A step so limited has not converged, and the residual, of the
    χ actually reached, says so. Returns χ_f, J_vkc, the residual (:func:`closure_residual`),
    T_vkc and the rotations' (cos, sin), all at χ_f.
    """
    chi = chi_guess
    trig = exact_trig(prims, chi)
    t_vkc, jac = vkc_pose_and_jacobian(prims, chi, trig)
    for k in range(iterations):
        step = solve(jac, pose_error(t_vkc, t_rob))
        if k == 0:
            chi = chi + step
            trig = exact_trig(prims, chi)
        else:
            chi, trig = _advance(prims, chi, trig, step)
        t_vkc, jac = vkc_pose_and_jacobian(prims, chi, trig)
    residual = closure_residual(t_vkc, t_rob)
    return Closure(chi, jac, residual, t_vkc, trig)


def wrap_to(chi: ca.SX, ref: ca.SX, rotation: Sequence[bool]) -> ca.SX:
    """χ with each rotation coordinate moved by a multiple of 2π into (ref − π, ref + π]."""
    out = []
    for i, is_rot in enumerate(rotation):
        if is_rot:
            d = chi[i] - ref[i]
            out.append(ref[i] + (d - 2 * math.pi * ca.ceil(d / (2 * math.pi) - 0.5)))
        else:
            out.append(chi[i])
    return ca.vertcat(*out)


def damped_log_newton(
    prims: Sequence[PrimitiveType], t_rob: ca.SX, chi: ca.SX, max_step: float
) -> ca.SX:
    """One Newton step on :func:`log_error`, its length (in χ) limited to ``max_step``."""
    t_vkc, jac = vkc_pose_and_jacobian(prims, chi)
    d = solve(jac, log_error(t_vkc, t_rob))
    return chi + d * ca.fmin(1, max_step / ca.norm_2(d))
