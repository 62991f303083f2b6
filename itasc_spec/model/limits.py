"""Per-step joint velocity bounds from the joints' position, velocity and acceleration limits.

The generated loop integrates ``q_cmd ← q_cmd + T q̇_d`` once per period T. A box
``lb ≤ q̇_d ≤ ub`` built here keeps, for every joint, (docs/math.md, "Joint velocity bounds"):

* ``|q̇_d| ≤ v_max`` (the velocity limit);
* ``q_cmd + T q̇_d`` inside the position limits less a margin; with an acceleration limit
  a_max also a braking distance, so the command can always still stop before that limit with
  decelerations of at most a_max (the bound ``T v + v²/(2 a_max) ≤ d``);
* with an acceleration limit, ``|q̇_d − q̇_d,prev| ≤ a_max T``.

The box is never empty: where the history makes the constraints incompatible (a command that
starts inside the margin or moves too fast towards a limit to stop in time), the position and
braking part gives way to the velocity and acceleration limits, which the robot enforces, and
the bound is the fastest allowed braking. Outside the margin band the bound lets the joint go
back in or stay, never further out. Inputs it cannot trust (not finite, T ≤ 0) give [0, 0].

A limit the URDF does not give (±inf) adds no term: no infinity appears in the SX graph.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from itasc_spec.spec.schema import RobotSpec

DBL_MAX = 1.7976931348623157e308  # a float kernel holds FLT_MAX instead (backends/c/kernel.py)
# Kept from each position limit even with a zero margin, so that rounding in q_cmd + T q̇_d
# (a few ulps of the limit) cannot cross it [rad or m]: per C type of the step (in float, 8 ulps
# of a joint position of 3 rad).
ROUNDING_GUARD = 1e-9
ROUNDING_GUARDS = {"double": ROUNDING_GUARD, "float": 2e-6}


@dataclass(frozen=True)
class JointLimits:
    """The limits of the n joints, in chain order; ±inf (or inf) where there is none."""

    lower: tuple[float, ...]  # position [rad|m]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]  # [rad/s|m/s], > 0
    acceleration: tuple[float, ...]  # [rad/s²|m/s²], > 0
    margin: tuple[float, ...]  # kept from each position limit [rad|m], ≥ 0

    def __post_init__(self) -> None:
        n = len(self.lower)
        fields = (self.upper, self.velocity, self.acceleration, self.margin)
        if any(len(f) != n for f in fields):
            raise ValueError("joint limits: every table needs one value per joint")
        for i in range(n):
            if not (self.velocity[i] > 0 and self.acceleration[i] > 0):
                raise ValueError(f"joint {i}: velocity and acceleration limits must be > 0")
            if not (0 <= self.margin[i] < math.inf):
                raise ValueError(f"joint {i}: the position margin must be finite and ≥ 0")
            lo, hi = self.band(i)
            if not lo <= hi:
                raise ValueError(f"joint {i}: the margins leave no room between the limits")

    @property
    def n(self) -> int:
        return len(self.lower)

    def band(self, i: int, guard: float = ROUNDING_GUARD) -> tuple[float, float]:
        """Joint i's position band: the limits less the margin (and the rounding guard)."""
        keep = self.margin[i] + guard
        return self.lower[i] + keep, self.upper[i] - keep


def joint_limits(
    robot: RobotSpec,
    margin: float | Sequence[float] | None = None,
    acceleration: float | Sequence[float] | None = None,
) -> JointLimits:
    """The limits of a spec's robot: the URDF's position limits, its velocity limits or
    ``robot.velocity_limits``, and the spec's ``robot.position_margins`` and
    ``robot.acceleration_limits``, or the margins and acceleration limits given here (one or n)."""
    n = len(robot.joints)

    def per_joint(value: float | Sequence[float] | None, spec: list[float]) -> tuple[float, ...]:
        if value is None:
            return tuple(spec)
        values = [float(value)] * n if isinstance(value, int | float) else list(map(float, value))
        if len(values) != n:
            raise ValueError(f"expected one value or {n}, got {len(values)}")
        return tuple(values)

    return JointLimits(
        lower=tuple(j.lower for j in robot.joints),
        upper=tuple(j.upper for j in robot.joints),
        velocity=tuple(j.velocity for j in robot.joints),
        acceleration=per_joint(acceleration, [j.acceleration for j in robot.joints]),
        margin=per_joint(margin, [j.margin for j in robot.joints]),
    )


def _clip(x: ca.SX, lo: ca.SX | None, hi: ca.SX | None) -> ca.SX:
    """x moved into [lo, hi] (lo ≤ hi; None: no bound on that side; no NaN in x, lo, hi)."""
    if lo is not None:
        x = ca.fmax(x, lo)
    if hi is not None:
        x = ca.fmin(x, hi)
    return x


def _finite(x: ca.SX) -> ca.SX:
    """1 where x is finite (0 for ±inf and NaN)."""
    return ca.fabs(x) <= DBL_MAX


def _stopping_speed(d: ca.SX, period: ca.SX, accel: float) -> ca.SX:
    """The largest speed v ≥ 0 towards a limit at distance d (clamped at 0) with
    ``T v + v²/(2a) ≤ d``: the step itself, then braking at a from the next step on.

    v = −aT + √(a²T² + 2ad), written as 2ad / (aT + √(a²T² + 2ad)) (no cancellation); without an
    acceleration limit, d / T.
    """
    d = ca.fmax(d, 0)  # outside the band: no speed towards the limit
    if math.isinf(accel):
        return d / period
    at = accel * period
    return 2 * accel * d / (at + ca.sqrt(at * at + 2 * accel * d))


def joint_velocity_bounds(
    limits: JointLimits,
    q_cmd: ca.SX,
    qdot_prev: ca.SX,
    period: ca.SX,
    guard: float = ROUNDING_GUARD,
) -> tuple[ca.SX, ca.SX]:
    """(lb, ub), n×1 each: the joint velocities the step may command (lb ≤ ub always);
    [0, 0] for a joint whose q_cmd or previous q̇_d is not finite, and for a period that is not
    a positive finite number. ``guard``: the rounding guard of the step's precision."""
    period_ok = ca.logic_and(period > 0, period <= DBL_MAX)
    lbs, ubs = [], []
    for i in range(limits.n):
        v_max, a_max = limits.velocity[i], limits.acceleration[i]
        band_lo, band_hi = limits.band(i, guard)
        ok = ca.logic_and(period_ok, _finite(q_cmd[i]))
        # what the robot enforces: the velocity limit, and the acceleration from the last step
        vel_lo = None if math.isinf(v_max) else ca.SX(-v_max)
        vel_hi = None if math.isinf(v_max) else ca.SX(v_max)
        lo_a, hi_a = vel_lo, vel_hi
        if not math.isinf(a_max):
            ok = ca.logic_and(ok, _finite(qdot_prev[i]))
            step = a_max * period
            lo_a = _clip(qdot_prev[i] - step, vel_lo, vel_hi)
            hi_a = _clip(qdot_prev[i] + step, vel_lo, vel_hi)
        # the position band and the braking distance to it
        hi_p = None if math.isinf(band_hi) else _stopping_speed(band_hi - q_cmd[i], period, a_max)
        lo_p = None if math.isinf(band_lo) else -_stopping_speed(q_cmd[i] - band_lo, period, a_max)
        # the position part moved into what the robot allows: the intersection where there is
        # one, else the allowed speed nearest to it (the fastest braking)
        ub = _clip(hi_p, lo_a, hi_a) if hi_p is not None else hi_a
        lb = _clip(lo_p, lo_a, hi_a) if lo_p is not None else lo_a
        ubs.append(ca.if_else(ok, DBL_MAX if ub is None else ub, 0))
        lbs.append(ca.if_else(ok, -DBL_MAX if lb is None else lb, 0))
    return ca.vertcat(*lbs), ca.vertcat(*ubs)
