"""What a check finds (:class:`Finding`) and the whole result at one q (:class:`Report`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.model.analysis import RowAnalysis
from itasc_spec.spec.schema import OutputSpec, Spec, TaskSpec

Severity = Literal["error", "warning", "info"]
SEVERITIES: tuple[Severity, ...] = ("error", "warning", "info")


@dataclass(frozen=True)
class Finding:
    """One result of a check, printed as ``file:line:col: key: message; valid: hint``."""

    severity: Severity
    code: str
    key: str  # e.g. "tasks[0]" or "tasks[0].outputs[2]"
    message: str
    loc: Location
    hint: str = ""
    subjects: tuple[str, ...] = ()  # task names, "task.coord" or output labels concerned

    def as_error(self) -> SpecError:
        return SpecError(self.loc, self.key, self.message, self.hint)

    def one_line(self) -> str:
        return self.as_error().one_line()


@dataclass
class TaskState:
    """Numbers of one task at q."""

    task: TaskSpec
    chi: np.ndarray  # closed χ_f (6)
    residual: float
    j_vkc: np.ndarray  # 6×6
    j_r: np.ndarray  # 6×n
    ratio: float  # σ_min/σ_max of J_vkc


@dataclass
class Report:
    spec: Spec
    q: np.ndarray
    findings: list[Finding] = field(default_factory=list)
    tasks: list[TaskState] = field(default_factory=list)
    a: np.ndarray | None = None  # m×n
    a_rank: int | None = None
    c_y: np.ndarray | None = None  # m×m
    rows: list[RowAnalysis] = field(default_factory=list)  # eqs. 27-28 per output
    drift_dim: int | None = None
    self_motion_dim: int | None = None

    def of(self, severity: Severity) -> list[Finding]:
        return [f for f in self.findings if f.severity == severity]

    @property
    def errors(self) -> list[Finding]:
        return self.of("error")

    @property
    def warnings(self) -> list[Finding]:
        return self.of("warning")

    def failures(self, strict: bool = False) -> list[Finding]:
        """The errors (and, with ``strict``, the warnings): what makes check and compile fail."""
        return self.errors + (self.warnings if strict else [])

    def blocking(self, strict: bool = False) -> Finding | None:
        """The first of :meth:`failures`, or None."""
        return next(iter(self.failures(strict)), None)


def task_key(spec: Spec, task: TaskSpec) -> str:
    return f"tasks[{spec.tasks.index(task)}]"


def output_key(spec: Spec, out: OutputSpec) -> str:
    for ti, t in enumerate(spec.tasks):
        for oi, o in enumerate(t.outputs):
            if o is out:
                return f"tasks[{ti}].outputs[{oi}]"
    raise AssertionError(out)


def at(spec: Spec, loc: Location) -> Location:
    return Location(spec.source, loc.line, loc.col)
