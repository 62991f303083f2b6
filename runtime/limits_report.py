"""REPORT.md's section on the joint limits (issue 11, item 7), built from the scenario files of
``specs/experiments/`` that are no row of Table I (experiments 7 and 8: their metrics and
bounds are in the files): each one run with ``solver.limits`` on (the default) and off
(today's controller) side by side, and the experiments of Table I run again with limits off,
which give the same figures when no bound is active."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_spec.model.status import Status
from runtime.metrics import Figure
from runtime.report import RunSummary

LIMITED = int(Status.SATURATED | Status.TASK_SCALED)
ROOT = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Comparison:
    """One scenario run with limits on and off."""

    on: RunSummary
    off: RunSummary

    @property
    def limited_steps(self) -> int:
        """Steps of the limits-on run at which the limit handling acted."""
        status = np.load(self.on.folder / "log.npz")["status"]
        return int(np.count_nonzero(status & LIMITED))

    @property
    def same_figures(self) -> bool:
        a, b = self.on.figures, self.off.figures
        return len(a) == len(b) and all(
            x.name == y.name and _same(x.measured, y.measured) for x, y in zip(a, b, strict=True)
        )

    @property
    def largest_difference(self) -> float:
        pairs = zip(self.on.figures, self.off.figures, strict=False)
        return max((abs(x.measured - y.measured) for x, y in pairs), default=0.0)


def _same(a: float, b: float) -> bool:
    return a == b or (np.isnan(a) and np.isnan(b))


def _table(rows: Sequence[Sequence[str]], head: tuple[str, ...]) -> list[str]:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return lines + ["| " + " | ".join(r) + " |" for r in rows]


def _side_by_side(c: Comparison) -> list[str]:
    by_name: dict[str, Figure] = {f.name: f for f in c.off.figures}
    rows = []
    for f in c.on.figures:
        other = by_name.get(f.name)
        row = f.row()
        rows.append((row[0], row[1], "-" if other is None else other.row()[1], row[3], row[4]))
    return _table(rows, ("figure", "limits on", "limits off (today)", "bound", "met (on)"))


def _relative(source: str) -> str:
    """A scenario's file as the repository names it (``specs/experiments/exp7.yaml``)."""
    path = Path(source)
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else source


def _link(run: RunSummary, root: str = "") -> str:
    return f"[summary]({root}{run.folder.name}/summary.md)"


def limits_lines(scenarios: list[Comparison], table_i: list[Comparison]) -> list[str]:
    """The section, in Markdown: ``scenarios`` the joint-limit experiments, ``table_i`` the
    experiments of Table I, each with limits on and off."""
    lines = [
        "## Joint limits (issue 11)",
        "",
        "The generated controller keeps every joint within its position limits less "
        "`robot.position_margins`, its velocity limit and (if given) its acceleration limit "
        "(`solver.limits: on`, the default: saturation in the null space with task scaling, "
        "docs/math.md); `SATURATED` (256) and `TASK_SCALED` (512) say when it acted. Each "
        "experiment below is a scenario file of `specs/experiments/` with its metrics and "
        "bounds; it is also run with `solver.limits: off` (today's controller, `simulate "
        "--limits off`), whose figures are shown next to them (its bounds are not required).",
        "",
    ]
    for c in scenarios:
        sc = c.on.scenario
        lines += [
            f"### {sc.name}: {sc.title}",
            "",
            f"(`{_relative(sc.source)}`; {_link(c.on)}; limits off: {_link(c.off, 'limits_off/')}; "
            f"{c.limited_steps} steps limited; {c.on.verdict})",
            "",
            *_side_by_side(c),
            "",
        ]
    lines += [
        "### Table I with limits on and off",
        "",
        "Each experiment of Table I run again with `solver.limits: off`: where no bound is "
        "active the limit handling's q̇_d is eq. 8's in every bit, so the runs and their "
        "figures are the same.",
        "",
    ]
    rows = []
    for c in table_i:
        sc = c.on.scenario
        rows.append(
            (
                f"{sc.number} ({sc.sensing})",
                str(c.limited_steps),
                "yes" if c.same_figures else "**no**",
                f"{c.largest_difference:.3g}",
            )
        )
    lines += _table(
        rows, ("exp.", "steps limited (limits on)", "same figures", "largest difference")
    )
    lines.append("")
    return lines


def limits_passed(scenarios: list[Comparison], table_i: list[Comparison]) -> bool:
    """Every bound of the limits-on runs met, and Table I the same with limits off."""
    return all(c.on.passed for c in scenarios) and all(c.same_figures for c in table_i)
