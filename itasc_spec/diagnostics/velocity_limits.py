"""``no-velocity-limit``: joints that the generated controllers never flag (VELOCITY_LIMIT)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from itasc_spec.diagnostics.findings import Finding, at
from itasc_spec.diagnostics.wording import and_list
from itasc_spec.model import Model


def check_velocity_limits(model: Model) -> list[Finding]:
    """Joints without a velocity limit: the C/FMU step never flags them (VELOCITY_LIMIT)."""
    robot = model.spec.robot
    free = [j.name for j in robot.joints if not np.isfinite(j.velocity)]
    if not free:
        return []
    return [
        Finding(
            "info",
            "no-velocity-limit",
            "robot.velocity_limits",
            f"{and_list(free)} {'has' if len(free) == 1 else 'have'} no velocity limit in "
            f"{Path(robot.urdf).name}: the generated controllers never flag "
            f"{'its' if len(free) == 1 else 'their'} q̇_d (status bit VELOCITY_LIMIT)",
            at(model.spec, robot.loc),
            f"robot.velocity_limits: one number or {model.n} [rad/s or m/s]",
            tuple(free),
        )
    ]
