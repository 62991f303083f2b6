"""The valid range of every run-time parameter of a generated controller, in one table.

The spec loader checks the spec's values against it (a one-line error naming file, line and
key), the C capsule's ``NAME_params_refusal`` is generated from it (and with it ``NAME_init``,
``NAME_set_params``, the FMU's ``fmi2SetReal`` and the Python loader, which all call that
function), and the hostile-input drivers draw in- and out-of-range values from it. A range is
a closed interval [lo, hi] (``lo_open``: lo itself is refused), all values finite; ``kp``'s
upper end is per period (kp · period <= 1), and an object's compliance has lo on its diagonal
and -hi off it. docs/c_backend.md lists the table with the reasons.

The plausible ranges of the measured inputs and set-points depend on the robot and follow
from the spec: :mod:`itasc_spec.model.plausibility`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Range:
    """Where one parameter's elements must lie, and why."""

    lo: float
    hi: float
    unit: str
    why: str  # what goes wrong outside (for the docs)
    lo_open: bool = False  # lo itself refused
    per_period: bool = False  # hi bounds value · period (kp)
    symmetric_off_diagonal: bool = False  # a 6×6 compliance: off the diagonal in [-hi, hi]

    def text(self, name: str = "value") -> str:
        """The range of parameter ``name`` in words (ASCII: it is also a C string), e.g.
        ``must lie in [1e-06, 1e+06]``."""
        if self.per_period:
            return f"must be >= {_num(self.lo)} with {name} * period <= {_num(self.hi)}"
        if self.symmetric_off_diagonal:
            return (
                f"must lie in [{_num(self.lo)}, {_num(self.hi)}] on the diagonal and in "
                f"[{_num(-self.hi)}, {_num(self.hi)}] off it"
            )
        left = "(" if self.lo_open else "["
        return f"must lie in {left}{_num(self.lo)}, {_num(self.hi)}]"

    def accepts(self, value: float, index: int = 0, period: float = 1.0) -> bool:
        """``value`` as element ``index`` (column-major) of the parameter; ``period`` for kp."""
        x = float(value)
        if not math.isfinite(x):
            return False
        lo = self.lo
        if self.symmetric_off_diagonal and index % 6 != index // 6:
            lo = -self.hi
        if x < lo or (self.lo_open and x == lo):
            return False
        return x * period <= self.hi if self.per_period else x <= self.hi


def _num(x: float) -> str:
    return f"{x:g}"


WEIGHT = Range(
    1e-6,
    1e6,
    "1",
    "weights are relative: beyond a ratio of 1e12 the weighted solve loses every digit, and a "
    "denormal weight made every step NONFINITE_RESULT",
)
PARAMETERS: dict[str, Range] = {
    "w": Range(0.0, 1.0, "1", "the mode weight of eq. 25: 0 position, 1 force"),
    "kp": Range(
        0.0,
        1.0,
        "1/s",
        "kp · period > 1 overshoots the set-point within one period (the discrete loop rings, "
        "and diverges beyond 2)",
        per_period=True,
    ),
    "conflict_weights": WEIGHT,
    "joint_weights": WEIGHT,
    "joint_stiffness": Range(
        1e-3,
        1e8,
        "N.m/rad|N/m",
        "a joint compliance 1/K above 1e3 makes C_y, and the force branch of eq. 25, unbounded "
        "(a denormal stiffness made every step NONFINITE_RESULT)",
    ),
    "damping": Range(
        0.0,
        10.0,
        "1",
        "lambda^2 = 100 already outweighs the squared singular values of A (order 0.01 .. 1 "
        "for an arm of 1 m): beyond, the solver gives up the task (1e300 gave NaN)",
    ),
    "period": Range(
        1e-6,
        1.0,
        "s",
        "a controller period from 1 us to 1 s; fixed by NAME_init (1e300 gave q_cmd = 2.5e300)",
    ),
}
COMPLIANCE = Range(
    0.0,
    1.0,
    "m/N|rad/(N.m)",
    "1 m/N is a 1 N/m spring: softer objects cannot be held by a joint-impedance robot, and "
    "their compliance makes C_y unbounded",
    symmetric_off_diagonal=True,
)


def parameter_range(signal: str) -> Range:
    """The range of run-time parameter ``signal`` (``compliance`` or ``compliance_<object>``:
    :data:`COMPLIANCE`)."""
    if signal == "compliance" or signal.startswith("compliance_"):
        return COMPLIANCE
    if signal not in PARAMETERS:
        raise KeyError(f"no range for the parameter {signal!r}")
    return PARAMETERS[signal]


def first_refusal(params: dict[str, np.ndarray]) -> tuple[str, int, float, str] | None:
    """The first element of ``params`` (by step-Function name, column-major) outside its range
    as (name, index, value, the range's text), or None. ``kp`` is checked against the
    ``period`` in ``params`` (1 if there is none)."""
    period = float(np.asarray(params.get("period", 1.0), dtype=float).ravel()[0])
    for name, value in params.items():
        rng = parameter_range(name)
        flat = np.asarray(value, dtype=float).ravel(order="F")
        for k, x in enumerate(flat):
            if not rng.accepts(float(x), k, period):
                return name, k, float(x), rng.text(name)
    return None
