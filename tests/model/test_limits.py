"""The per-step joint velocity bounds (model/limits.py) against the NumPy reference of
docs/math.md, and the properties the loop relies on: never empty, the command never crosses a
position limit, the acceleration limit kept, braking in time, untrusted inputs give [0, 0]."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import itasc_spec
from itasc_spec.model.limits import JointLimits, joint_limits, joint_velocity_bounds
from reference import limits_qp as ref
from tests.conftest import CYLINDER_SPEC

N = 7


def lwr_limits(margin: float = 0.01, acceleration: float = math.inf) -> JointLimits:
    return joint_limits(itasc_spec.load(CYLINDER_SPEC).spec.robot, margin, acceleration)


def bounds_function(limits: JointLimits) -> ca.Function:
    q, prev, period = ca.SX.sym("q", limits.n), ca.SX.sym("prev", limits.n), ca.SX.sym("T")
    lb, ub = joint_velocity_bounds(limits, q, prev, period)
    return ca.Function("bounds", [q, prev, period], [lb, ub])


def evaluate(f: ca.Function, q: np.ndarray, prev: np.ndarray, period: float):  # type: ignore[no-untyped-def]
    lb, ub = f(q, prev, period)
    return np.asarray(lb).ravel(), np.asarray(ub).ravel()


def reference(limits: JointLimits, q: np.ndarray, prev: np.ndarray, period: float):  # type: ignore[no-untyped-def]
    return ref.joint_velocity_bounds(
        np.array(limits.lower),
        np.array(limits.upper),
        np.array(limits.velocity),
        np.array(limits.acceleration),
        np.array(limits.margin),
        q,
        prev,
        period,
    )


def random_command(rng: np.random.Generator, limits: JointLimits) -> np.ndarray:
    """q_cmd anywhere from 0.2 outside the position limits to well inside, near them often."""
    lo, hi = np.array(limits.lower), np.array(limits.upper)
    q = rng.uniform(lo, hi)
    near = rng.random(limits.n) < 0.5
    edge = np.where(rng.random(limits.n) < 0.5, lo, hi)
    return np.where(near, edge + rng.uniform(-0.05, 0.05, limits.n), q)


@pytest.mark.parametrize("accel", [math.inf, 30.0], ids=["no-accel", "accel"])
def test_bounds_match_the_reference(accel: float) -> None:
    limits = lwr_limits(acceleration=accel)
    f = bounds_function(limits)
    rng = np.random.default_rng(11)
    worst = 0.0
    for _ in range(2000):
        q = random_command(rng, limits)
        prev = rng.uniform(-1.5, 1.5, N) * np.array(limits.velocity)  # beyond the limit too
        period = float(rng.choice([1e-3, 2e-3, rng.uniform(1e-4, 1e-2)]))
        lb, ub = evaluate(f, q, prev, period)
        want_lb, want_ub = reference(limits, q, prev, period)
        assert np.all(lb <= ub)
        scale = np.maximum(1.0, np.abs(want_ub) + np.abs(want_lb))
        worst = max(worst, float(np.max((np.abs(lb - want_lb) + np.abs(ub - want_ub)) / scale)))
    assert worst <= 1e-12, worst


def test_without_acceleration_limit_zero_is_always_allowed() -> None:
    limits = lwr_limits()
    f = bounds_function(limits)
    rng = np.random.default_rng(3)
    for _ in range(500):
        lb, ub = evaluate(f, random_command(rng, limits), np.zeros(N), 1e-3)
        assert np.all(lb <= 0) and np.all(ub >= 0)
        assert np.all(ub <= np.array(limits.velocity)) and np.all(lb >= -np.array(limits.velocity))


def test_outside_the_band_the_joint_may_come_back_but_not_go_further() -> None:
    limits = lwr_limits(margin=0.05)
    f = bounds_function(limits)
    q = np.array(limits.upper) - 0.01  # inside the margin of the upper limit
    lb, ub = evaluate(f, q, np.zeros(N), 1e-3)
    assert np.all(ub == 0)
    np.testing.assert_array_equal(lb, -np.array(limits.velocity))  # not forced back in
    lb, ub = evaluate(f, np.array(limits.lower) - 0.2, np.zeros(N), 1e-3)  # past the limit
    assert np.all(lb == 0) and np.all(ub > 0)


@pytest.mark.parametrize("accel", [math.inf, 20.0, 200.0], ids=["no-accel", "accel20", "accel200"])
def test_commands_inside_the_bounds_never_cross_a_limit(accel: float) -> None:
    """The discrete loop q ← q + T q̇ with any q̇ in the box, adversarial (pushing at the
    bounds towards the limits, reversing at random): q stays in the band, |q̇| within the
    velocity limit, |Δq̇| within aT, and the box is never collapsed by a clip (it is the true
    intersection whenever the history kept the bounds)."""
    limits = lwr_limits(margin=0.02, acceleration=accel)
    f = bounds_function(limits)
    rng = np.random.default_rng(5)
    period = 1e-3
    lo_band = np.array([limits.band(i)[0] for i in range(N)])
    hi_band = np.array([limits.band(i)[1] for i in range(N)])
    vel = np.array(limits.velocity)
    for _ in range(8):
        q = rng.uniform(lo_band + 0.1, hi_band - 0.1)
        prev = np.zeros(N)
        towards = rng.choice([-1.0, 1.0], N)
        for _step in range(2500):
            lb, ub = evaluate(f, q, prev, period)
            assert np.all(lb <= ub)
            if np.isfinite(accel):  # the acceleration box is kept, not given up
                assert np.all(lb >= prev - accel * period - 1e-12)
                assert np.all(ub <= prev + accel * period + 1e-12)
            flip = rng.random(N) < 0.002
            towards = np.where(flip, -towards, towards)
            qdot = np.where(towards > 0, ub, lb)
            assert np.all(np.abs(qdot) <= vel)
            q = q + period * qdot
            prev = qdot
            assert np.all(q <= hi_band) and np.all(q >= lo_band)


def test_braking_stops_before_the_limit() -> None:
    """At full speed towards the upper limit with a = 5 rad/s² (braking distance v²/2a ≈ 0.37 rad
    for the first joint): the command decelerates in time and comes to rest inside the band."""
    accel = 5.0
    limits = lwr_limits(margin=0.01, acceleration=accel)
    f = bounds_function(limits)
    period = 1e-3
    hi_band = np.array([limits.band(i)[1] for i in range(N)])
    vel = np.array(limits.velocity)
    q = hi_band - 1.0
    prev = np.zeros(N)
    peak = np.zeros(N)
    for _ in range(4000):
        _, ub = evaluate(f, q, prev, period)
        q, prev = q + period * ub, ub  # as fast as allowed, always towards the limit
        peak = np.maximum(peak, ub)
        assert np.all(q <= hi_band)
    assert np.all(peak > 0.5 * vel)  # it did get up to speed
    assert np.all(prev < 1e-3)  # and is at rest at the end
    assert np.all(hi_band - q < 1e-3)  # close to the band's edge


@pytest.mark.parametrize(
    ("q_bad", "prev_bad", "period"),
    [
        (np.nan, 0.0, 1e-3),
        (np.inf, 0.0, 1e-3),
        (-np.inf, 0.0, 1e-3),
        (1e300, 0.0, 1e-3),
        (0.0, np.nan, 1e-3),
        (0.0, np.inf, 1e-3),
        (0.0, 0.0, 0.0),
        (0.0, 0.0, -1e-3),
        (0.0, 0.0, np.nan),
        (0.0, 0.0, np.inf),
    ],
)
def test_untrusted_inputs_give_a_zero_box(q_bad: float, prev_bad: float, period: float) -> None:
    limits = lwr_limits(acceleration=30.0)
    f = bounds_function(limits)
    q = np.full(N, 0.1)
    prev = np.zeros(N)
    q[2], prev[2] = q_bad if q_bad != 0.0 else 0.1, prev_bad
    lb, ub = evaluate(f, q, prev, period)
    assert np.all(np.isfinite(lb)) and np.all(np.isfinite(ub)) and np.all(lb <= ub)
    if not (np.isfinite(period) and period > 0):
        assert np.all(lb == 0) and np.all(ub == 0)
    elif q_bad == 1e300:  # finite, far past the limit: may come back, not go further
        assert lb[2] < 0 and ub[2] == 0
    else:
        assert lb[2] == 0 and ub[2] == 0
        assert np.all(np.delete(ub, 2) > 0)  # the other joints keep their boxes


def test_joints_without_limits_get_no_term() -> None:
    """A joint without position, velocity or acceleration limit: ±DBL_MAX, no inf constant."""
    limits = JointLimits(
        lower=(-math.inf, -1.0),
        upper=(math.inf, 1.0),
        velocity=(math.inf, 2.0),
        acceleration=(math.inf, math.inf),
        margin=(0.0, 0.0),
    )
    f = bounds_function(limits)
    lb, ub = evaluate(f, np.array([5.0, 0.0]), np.zeros(2), 1e-3)
    assert lb[0] == -1.7976931348623157e308 and ub[0] == 1.7976931348623157e308
    assert lb[1] == -2.0 and ub[1] == 2.0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"velocity": (0.0, 1.0)},
        {"acceleration": (-1.0, 1.0)},
        {"margin": (-0.1, 0.0)},
        {"margin": (1.0, 0.0)},  # no room left between the limits
        {"upper": (1.0,)},
    ],
)
def test_invalid_limits_are_rejected(kwargs: dict[str, tuple[float, ...]]) -> None:
    base = {
        "lower": (-1.0, -1.0),
        "upper": (1.0, 1.0),
        "velocity": (1.0, 1.0),
        "acceleration": (math.inf, math.inf),
        "margin": (0.0, 0.0),
    }
    with pytest.raises(ValueError):
        JointLimits(**{**base, **kwargs})  # type: ignore[arg-type]
