"""``kp-period``: a gain K_p large enough for the sampled loop ``q_cmd ← q_cmd + T q̇_d`` to ring.

With a robot that follows q_cmd exactly, one step of eq. 9, ẏ_d = K_p (y_d − y), moves an
output by T ẏ_d, so its error e = y − y_d obeys e_{k+1} = (1 − K_p T) e_k: it decays
monotonically for K_p T <= 1 (in one step at K_p T = 1), changes sign every step for
1 < K_p T < 2 and diverges for K_p T >= 2 (K_p = 5000 /s at 1 kHz: ×4 per step). A force output
in contact obeys the same recursion in τ_y (𝔆_y maps the force error to motion and the contact
maps it back), so the bound holds for every mode. The loader refuses K_p T > 1
(:mod:`itasc_spec.ranges`, the controller's own range), so what is left here is the lag:

A real robot lags its command: with one period of lag (q_k = q_cmd,k−1, a joint impedance does
worse) e_{k+1} = e_k − K_p T e_{k−1}, whose poles z² − z + K_p T = 0 are complex (the loop rings)
for K_p T > 1/4 and leave the unit circle (|z|² = K_p T) at K_p T = 1. Hence a warning for
1/4 < K_p T <= 1: the loop rings with one period of lag, and at K_p T = 1 it is on the edge of
instability. (The paper's K_p = 5 /s at 1 kHz is K_p T = 0.005.)
"""

from __future__ import annotations

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.diagnostics.wording import and_list
from itasc_spec.spec.schema import Spec

EDGE = 1.0  # K_p T from here on: one period of lag puts the poles on the unit circle
RINGS_WITH_LAG = 0.25  # rings with one period of lag


def _source(spec: Spec, ti: int, oi: int) -> str:
    """The key the output's K_p was written at: its own kp, control.kp, or (both defaults)
    control.period."""
    own = f"tasks[{ti}].outputs[{oi}].kp"
    for key in (own, "control.kp", "control.period"):
        if key in spec.locations:
            return key
    return own


def _message(kp: float, period: float, labels: list[str]) -> str:
    x = kp * period
    head = f"kp·period = {kp:g} /s × {period:g} s = {x:.3g} for {and_list(labels)}"
    if x >= EDGE:
        return (
            f"{head}: the error vanishes in one step only if the robot followed q_cmd exactly; "
            "if it lags its command by one period the loop is on the edge of instability "
            "(poles on the unit circle, |z| = 1)"
        )
    return (
        f"{head} > 1/4: the loop rings if the robot lags its command by one period (complex "
        f"poles, |z| = {x**0.5:.3g} per step)"
    )


def check_loop_gain(spec: Spec) -> list[Finding]:
    period = spec.control.period
    groups: dict[str, tuple[float, list[str]]] = {}
    for ti, task in enumerate(spec.tasks):
        for oi, out in enumerate(task.outputs):
            if out.kp * period > RINGS_WITH_LAG:
                kp, labels = groups.setdefault(_source(spec, ti, oi), (out.kp, []))
                labels.append(out.label)
    findings = []
    for key, (kp, labels) in groups.items():
        findings.append(
            Finding(
                "warning",
                "kp-period",
                key,
                _message(kp, period, labels),
                spec.where(key),
                f"kp <= {RINGS_WITH_LAG / period:.4g} /s at period {period:g} s "
                f"(kp·period <= {RINGS_WITH_LAG:g})",
                tuple(labels),
            )
        )
    return findings
