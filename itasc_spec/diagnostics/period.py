"""``period-range``: a control period no robot interface runs at.

Position- and torque-level robot interfaces run between 10 kHz and 10 Hz: EtherCAT servo
drives at 1–8 kHz, KUKA FRI (LWR 4+) at 1 ms to 100 ms, Franka FCI at 1 ms, ABB EGM at 4 ms,
UR RTDE at 2 ms (e-Series) or 8 ms (CB3), KUKA RSI at 4 or 12 ms. ``control.period`` outside
[1e-4 s, 0.1 s] is flagged (the loader refuses periods outside the controller's range [1 µs,
1 s], and calls one of 10 or more a rate in Hz).
"""

from __future__ import annotations

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.spec.schema import Spec

PERIOD_MIN = 1e-4  # [s] 10 kHz
PERIOD_MAX = 0.1  # [s] 10 Hz


def check_period(spec: Spec) -> list[Finding]:
    period = spec.control.period
    if PERIOD_MIN <= period <= PERIOD_MAX:
        return []
    rate = 1.0 / period
    message = (
        f"a period of {period:g} s ({rate:.4g} Hz) is outside what robot interfaces run at "
        f"({1 / PERIOD_MAX:g} Hz to {1e-3 / PERIOD_MIN:g} kHz)"
    )
    return [
        Finding(
            "warning",
            "period-range",
            "control.period",
            message,
            spec.where("control.period"),
            f"{PERIOD_MIN:g} to {PERIOD_MAX:g} s, the robot interface's cycle: 0.001 for KUKA FRI "
            "and Franka FCI, 0.002 or 0.008 for UR RTDE, 0.004 for ABB EGM",
        )
    ]
