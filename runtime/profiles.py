"""Set-point and disturbance generators: trapezoidal moves, steps and time series of a
set-point, human pushes, a spring hand and a soft pad.

Every set-point piece has ``t0`` (when it starts), a call ``piece(t) -> (value, rate)`` and
``sample(t) -> (value, rate)`` at every time of an array; :class:`runtime.loop.Setpoints`
chains them per output, the last started piece giving the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np


@dataclass(frozen=True)
class Trapezoid:
    """Move from ``start`` to ``end`` in ``duration`` s beginning at ``t0``, with a trapezoidal
    velocity profile whose acceleration and deceleration phases each last ``accel_fraction``
    of the duration."""

    t0: float
    duration: float
    start: float
    end: float
    accel_fraction: float = 0.25

    def __call__(self, t: float) -> tuple[float, float]:
        """(value, rate) at time ``t``."""
        tau = t - self.t0
        T, ta = self.duration, self.accel_fraction * self.duration
        dist = self.end - self.start
        v = dist / (T - ta)  # peak velocity
        a = v / ta
        if tau <= 0.0:
            return self.start, 0.0
        if tau >= T:
            return self.end, 0.0
        if tau < ta:
            return self.start + 0.5 * a * tau**2, a * tau
        if tau <= T - ta:
            return self.start + 0.5 * a * ta**2 + v * (tau - ta), v
        rem = T - tau
        return self.end - 0.5 * a * rem**2, a * rem

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(value, rate) at every time of ``t``: :meth:`__call__` vectorised, with the same
        floating-point operations (so the same numbers)."""
        t = np.asarray(t, dtype=float)
        tau = t - self.t0
        T, ta = self.duration, self.accel_fraction * self.duration
        dist = self.end - self.start
        v = dist / (T - ta)
        a = v / ta
        rem = T - tau
        accel, cruise = tau < ta, tau <= T - ta
        value = np.where(
            accel,
            self.start + 0.5 * a * tau**2,
            np.where(
                cruise, self.start + 0.5 * a * ta**2 + v * (tau - ta), self.end - 0.5 * a * rem**2
            ),
        )
        rate = np.where(accel, a * tau, np.where(cruise, v, a * rem))
        before, after = tau <= 0.0, tau >= T
        value = np.where(before, self.start, np.where(after, self.end, value))
        rate = np.where(before | after, 0.0, rate)
        return value, rate


@dataclass(frozen=True)
class Step:
    """The set-point jumps to ``value`` at ``t0`` and holds it (rate 0)."""

    t0: float
    value: float

    def __call__(self, t: float) -> tuple[float, float]:
        return self.value, 0.0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        return np.full(t.shape, self.value), np.zeros(t.shape)


@dataclass(frozen=True)
class Series:
    """A time series (``times`` strictly increasing, ``values`` at them): linear between its
    samples, the rate the slope of the current segment; after the last sample its value holds
    (rate 0). Before ``times[0]`` the series has not started (the previous piece's value)."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    @property
    def t0(self) -> float:
        return self.times[0]

    def __call__(self, t: float) -> tuple[float, float]:
        value, rate = self.sample(np.array([t]))
        return float(value[0]), float(rate[0])

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        times, values = np.asarray(self.times), np.asarray(self.values)
        value = np.interp(t, times, values)
        if times.size < 2:
            return value, np.zeros(t.shape)
        slopes = np.diff(values) / np.diff(times)
        seg = np.clip(np.searchsorted(times, t, side="right") - 1, 0, slopes.size - 1)
        inside = (t >= times[0]) & (t < times[-1])
        return value, np.where(inside, slopes[seg], 0.0)


@dataclass(frozen=True)
class Push:
    """A human push: a world-frame force at the tool point that ramps up, holds, ramps down."""

    start: float
    ramp: float
    hold: float
    release: float
    force: tuple[float, float, float]  # [N], world frame

    @property
    def end(self) -> float:
        return self.start + self.ramp + self.hold + self.release

    def scale(self, t: float) -> float:
        tau = t - self.start
        if tau <= 0.0 or tau >= self.ramp + self.hold + self.release:
            return 0.0
        if tau < self.ramp:
            return tau / self.ramp
        if tau <= self.ramp + self.hold:
            return 1.0
        return 1.0 - (tau - self.ramp - self.hold) / self.release

    def __call__(self, t: float) -> np.ndarray:
        return self.scale(t) * np.asarray(self.force, dtype=float)

    def sample_scale(self, t: np.ndarray) -> np.ndarray:
        """:meth:`scale` at every time of ``t`` (the same floating-point operations)."""
        tau = np.asarray(t, dtype=float) - self.start
        ramp_end, hold_end = self.ramp, self.ramp + self.hold
        up = tau / self.ramp if self.ramp > 0.0 else np.ones_like(tau)
        down = 1.0 - (tau - ramp_end - self.hold) / self.release if self.release > 0.0 else tau
        s = np.where(tau < ramp_end, up, np.where(tau <= hold_end, 1.0, down))
        return np.where((tau <= 0.0) | (tau >= hold_end + self.release), 0.0, s)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """The force [N] at every time of ``t``, shape (len(t), 3)."""
        return self.sample_scale(t)[:, None] * np.asarray(self.force, dtype=float)


@dataclass(frozen=True)
class SpringHand:
    """A hand that grabs the tool at ``start`` and drags it with a spring (stiffness [N/m],
    damping [N·s/m]) while moving with constant world velocity until ``stop``."""

    start: float
    stop: float
    velocity: tuple[float, float, float]  # [m/s], world
    stiffness: float
    damping: float

    def force(
        self, t: float, anchor: np.ndarray, tool: np.ndarray, tool_vel: np.ndarray
    ) -> np.ndarray:
        if not self.start <= t < self.stop:
            return np.zeros(3)
        v = self._velocity
        hand = anchor + v * (t - self.start)
        return self.stiffness * (hand - tool) + self.damping * (v - tool_vel)

    @cached_property
    def _velocity(self) -> np.ndarray:
        return np.asarray(self.velocity, dtype=float)


@dataclass(frozen=True)
class SoftPad:
    """A compliant horizontal surface at height ``z`` [m] (a foam pad on the table): a unilateral
    spring-damper on the tool point, stiffness [N/m], damping [N·s/m], no friction. Its exact
    compliance 1/stiffness is what a spec's object compliance should model."""

    z: float
    stiffness: float
    damping: float

    def force(self, tool: np.ndarray, tool_vel: np.ndarray) -> np.ndarray:
        depth = self.z - float(tool[2])
        if depth <= 0.0:
            return np.zeros(3)
        return np.array(
            (0.0, 0.0, max(0.0, self.stiffness * depth - self.damping * float(tool_vel[2])))
        )
