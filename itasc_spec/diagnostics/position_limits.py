"""``near-joint-limit``: joints whose position at q is near one of their limits (issue 11).

The limit handling (``solver.limits: on``, :mod:`itasc_spec.model.limits`) keeps every joint
command inside its position limits less ``robot.position_margins``: a joint inside that margin
band may only move away from the limit, one near it slows the task down as soon as the task
moves it towards the limit. Near means within the margin plus the larger of 5 % of the joint's
range and, with an acceleration limit a, the distance v²/(2a) it needs to stop from its velocity
limit v. With ``solver.limits: off`` the controllers only flag a command beyond a limit
(``JOINT_LIMIT``).
"""

from __future__ import annotations

import math

import numpy as np

from itasc_spec.diagnostics.findings import Finding, at
from itasc_spec.model import Model

NEAR_SHARE = 0.05  # of a joint's range: "near" a limit


def near_distance(lower: float, upper: float, velocity: float, acceleration: float) -> float:
    """How close to a limit (beyond the margin) a joint counts as near it [rad|m]."""
    near = NEAR_SHARE * (upper - lower) if math.isfinite(upper - lower) else 0.0
    if math.isfinite(acceleration) and math.isfinite(velocity):
        near = max(near, velocity**2 / (2.0 * acceleration))
    return near


def check_position_limits(model: Model, q: np.ndarray) -> list[Finding]:
    """One finding per joint near a limit at ``q``: a warning inside the margin band (or beyond
    the limit), a note otherwise."""
    spec = model.spec
    robot = spec.robot
    nominal = np.array_equal(np.asarray(q, dtype=float), np.asarray(robot.nominal_q, dtype=float))
    where = "nominal_q" if nominal else "this configuration"
    out = []
    for i, j in enumerate(robot.joints):
        if not (math.isfinite(j.lower) or math.isfinite(j.upper)):
            continue
        to_lower, to_upper = float(q[i]) - j.lower, j.upper - float(q[i])
        side, d, limit = (
            ("lower", to_lower, j.lower) if to_lower <= to_upper else ("upper", to_upper, j.upper)
        )
        near = near_distance(j.lower, j.upper, j.velocity, j.acceleration)
        if d > j.margin + near:
            continue
        unit = "m" if j.kind == "prismatic" else "rad"
        inside = d <= j.margin
        if not spec.solver.limits:
            effect = (
                "the controllers only flag a command beyond it (JOINT_LIMIT; solver.limits: off)"
            )
        elif inside:
            effect = (
                f"inside its position margin of {j.margin:g} {unit}: the limit handling lets "
                "it move only away from the limit, and slows the task down until it has"
            )
        else:
            effect = (
                "the limit handling slows the task down (TASK_SCALED) once the task moves it "
                f"to within {j.margin:g} {unit} of the limit"
            )
        key = f"robot.nominal_q[{i}]" if nominal else "robot"
        loc = spec.where(key) if nominal else robot.loc
        out.append(
            Finding(
                "warning" if inside else "info",
                "near-joint-limit",
                key,
                f"{j.name} is {d:.3g} {unit} from its {side} limit ({limit:g} {unit}) at "
                f"{where}: {effect}",
                at(spec, loc),
                f"a configuration farther than {j.margin + near:.3g} {unit} from the limits "
                f"of {j.name} (margin + max(5 % of the range, v²/2a))",
                (j.name,),
            )
        )
    return out
