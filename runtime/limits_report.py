"""REPORT.md's section on the joint limits (issue 11, item 7): experiments 7 and 8, exp. 7 also
with ``solver.limits: off`` (today's controller) for comparison, and the six Table I
experiments run again with limits off: the same figures when no bound is active."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from itasc_spec.model.status import Status
from runtime.metrics import Figure
from runtime.report import RunSummary

LIMITED = int(Status.SATURATED | Status.TASK_SCALED)


@dataclass(frozen=True)
class Comparison:
    """One experiment with limits on and off."""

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


def _figures(run: RunSummary) -> list[str]:
    return _table(
        [f.row() for f in run.figures], ("figure", "measured", "predicted", "bound", "met")
    )


def _side_by_side(on: RunSummary, off: RunSummary) -> list[str]:
    by_name: dict[str, Figure] = {f.name: f for f in off.figures}
    rows = []
    for f in on.figures:
        other = by_name.get(f.name)
        row = f.row()
        rows.append((row[0], row[1], "-" if other is None else other.row()[1], row[3], row[4]))
    return _table(rows, ("figure", "limits on", "limits off (today)", "bound", "met (on)"))


def limits_lines(
    fast: RunSummary, fast_off: RunSummary, blocked: RunSummary, table_i: list[Comparison]
) -> list[str]:
    """The section, in Markdown."""
    lines = [
        "## Joint limits (issue 11)",
        "",
        "The generated controller keeps every joint within its position limits less "
        "`robot.position_margins`, its velocity limit and (if given) its acceleration limit "
        "(`solver.limits: on`, the default: saturation in the null space with task scaling, "
        "docs/math.md); `SATURATED` (256) and `TASK_SCALED` (512) say when it acted.",
        "",
        f"### Experiment {fast.scenario.number}: {fast.scenario.title}",
        "",
        f"([summary]({fast.folder.name}/summary.md); the same run with `solver.limits: off`: "
        f"[summary]({fast_off.folder.parent.name}/{fast_off.folder.name}/summary.md))",
        "",
        *_side_by_side(fast, fast_off),
        "",
        "With limits off the joints are commanded beyond their velocity limits (the robot's "
        "own controller would stop); with limits on the task goes round the same circle more "
        "slowly. The distance from the circle during the move is the joint impedance's lag "
        "behind q_cmd at the joints' top speed (eq. 12 in the plant: D q̇ / K_q), not a "
        "distorted command: the commanded task velocity A q̇_d is s times eq. 8's A q̇⁰ "
        "within 1e-9 (tests/model/test_limits_wired.py, tests/backends/test_hostile_inputs.py)"
        "; with limits off the lag is larger, as the joints are commanded faster.",
        "",
        f"### Experiment {blocked.scenario.number}: {blocked.scenario.title}",
        "",
        f"([summary]({blocked.folder.name}/summary.md))",
        "",
        *_figures(blocked),
        "",
        "### Table I with limits on and off",
        "",
        "Each experiment of Table I run again with `solver.limits: off` (today's controller): "
        "where no bound is active the limit handling's q̇_d is eq. 8's in every bit, so the "
        "runs and their figures are the same.",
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


def limits_passed(runs: list[RunSummary], table_i: list[Comparison]) -> bool:
    return all(r.passed for r in runs) and all(c.same_figures for c in table_i)
