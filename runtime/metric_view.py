"""What every metric kind works on (:mod:`runtime.metrics`, :mod:`runtime.fault_metrics`): the
:class:`Figure` a metric gives, the :class:`RunView` of one run it measures (and, for the kinds
that compare, the same scenario run without its faults), and the judging by a bound."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from itasc_spec.model import Model
from runtime.loop import RunLog
from runtime.scenario import Metric, Scenario, output_index
from runtime.scenario_metrics import UNITS


@dataclass(frozen=True)
class Figure:
    name: str
    measured: float
    predicted: float | None  # what the equations say (or the scenario's target), if anything
    unit: str
    bound: str  # the acceptance rule, in words
    passed: bool | None  # None: reported only

    def row(self) -> tuple[str, str, str, str, str]:
        pred = "-" if self.predicted is None else _num(self.predicted)
        verdict = {True: "yes", False: "**no**", None: "-"}[self.passed]
        return (self.name, f"{_num(self.measured)} {self.unit}", f"{pred}", self.bound, verdict)


def _num(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return f"{x:.4g}"


class RunView:
    """One log, its model and scenario: what every metric needs; ``base``, the same scenario
    run without its faults (:attr:`RunLog.baseline`), for the kinds that compare with it."""

    def __init__(self, log: RunLog, model: Model, sc: Scenario) -> None:
        self.log, self.model, self.sc = log, model, sc
        self.base = log.baseline
        self.kp = np.asarray(model.default_parameters()["kp"], dtype=float)

    def sel(self, metric: Metric) -> np.ndarray:
        log = self.log
        if metric.window is None:
            return np.ones(log.t.size, dtype=bool)
        a, b = metric.window
        return (log.t >= a) & (log.t <= min(b, log.t[-1]))

    def row(self, metric: Metric) -> int:
        assert metric.output is not None
        return output_index(self.model.spec, metric.output)

    def linear(self, i: int) -> bool:
        return self.model.rows[i].linear

    def force(self, source: str) -> np.ndarray:
        return force_of(self.log, source)


def force_of(log: RunLog, source: str) -> np.ndarray:
    """The generalised forces the robot exerts along the outputs, by ``source``: the
    controller's τ_y, or minus the true contact / applied / both forces on the robot."""
    if source == "controller":
        return log.tau_y
    if source == "contact":
        assert log.f_contact_feature is not None
        return -log.f_contact_feature
    if source == "applied":
        return -log.f_feature
    return -log.f_external


def stat_of(x: np.ndarray, stat: str) -> float:
    if x.size == 0:
        return math.nan
    if stat == "max":
        return float(np.abs(x).max())
    if stat == "mean":
        return float(np.mean(x))
    return float(np.sqrt(np.mean(x**2)))


def judge(
    metric: Metric,
    name: str,
    measured: float,
    predicted: float | None,
    unit: str,
    default_bound: str = "reported",
) -> Figure:
    text = default_bound if metric.bound is None else metric.bound.text(unit)
    if metric.note:
        text += f" {metric.note}" if metric.note.startswith("(") else f"; {metric.note}"
    passed = None if metric.bound is None else metric.bound.met(measured, predicted)
    return Figure(metric.name or name, measured, predicted, unit, text, passed)


def scaled(metric: Metric, base: str) -> tuple[float, str]:
    unit = metric.unit or base
    return UNITS[unit], unit
