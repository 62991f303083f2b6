"""Experiments 7 and 8 (issue 11, item 7: scenario files of specs/experiments/) on the
simulated LWR, and Table I with limits on and off: the same run where no bound is active."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from runtime.commands import limit_experiments, simulate
from runtime.limits_report import Comparison, limits_lines
from runtime.report import RunSummary
from runtime.scenario import scenario_path
from runtime.scenario_read import load_scenario

BACKEND = "casadi"


def _run(name: str, out: Path, limits: bool | None = None, duration: float | None = None):  # type: ignore[no-untyped-def]
    sc = load_scenario(scenario_path(int(name[3:])))
    if duration is not None:
        sc = sc.shortened(duration)
    return simulate(None, sc, BACKEND, out, quiet=True, limits=limits)


def _by_name(run: RunSummary) -> dict[str, float]:
    return {f.name: f.measured for f in run.figures}


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, RunSummary]:
    root = tmp_path_factory.mktemp("limits")
    return {
        "7": _run("exp7", root / "exp7"),
        "7off": _run("exp7", root / "limits_off" / "exp7", limits=False),
        "8": _run("exp8", root / "exp8"),
    }


def test_the_limit_experiments_are_the_files_without_a_table_i_row() -> None:
    assert [sc.name for sc in limit_experiments()] == ["exp7", "exp8"]


def test_a_move_too_fast_for_the_joints_is_slowed_down(runs: dict[str, RunSummary]) -> None:
    on, off = runs["7"], runs["7off"]
    assert on.passed, on.verdict
    assert not off.passed  # today's controller: beyond the velocity limits
    got, today = _by_name(on), _by_name(off)
    rate = "peak joint command rate, of its joint's velocity limit"
    assert got[rate] <= 100.0 * (1 + 1e-9) < 150.0 < today[rate]
    assert got["share of the move's steps slowed down (TASK_SCALED)"] > 1.0
    for out in ("h", "r"):  # nearer the circle than today's, whose joints lag more
        name = f"max error of {out} during the move (the tool on the circle)"
        assert got[name] < today[name]
    status = np.load(on.folder / "log.npz")["status"]
    assert not np.any(status & (64 | 1024))  # no VELOCITY_LIMIT, nothing implausible
    assert np.any(status & 512) and not np.any(status[-1000:] & 512)  # slowed, then not


def test_a_set_point_beyond_a_position_limit_stops_the_joint_at_the_margin(
    runs: dict[str, RunSummary],
) -> None:
    run = runs["8"]
    assert run.passed, run.verdict
    log = np.load(run.folder / "log.npz")
    upper = np.array([2.96705972839, 2.09439510239] * 3 + [2.96705972839])
    assert np.all(np.abs(log["q_cmd"]) <= upper - 0.05 + 1e-9)  # the margin: 0.05 rad
    lines = "\n".join(limits_lines([Comparison(runs["7"], runs["7off"])], []))
    assert "## Joint limits (issue 11)" in lines and "### exp7: " in lines
    assert "limits_off/exp7/summary.md" in lines


def test_table_i_with_limits_on_is_todays_run(tmp_path: Path) -> None:
    """No bound is active in exp. 4 (rates peak at 16.6 % of the limits): the run with limits on
    is the run with limits off in every logged number."""
    on = _run("exp4", tmp_path / "on", duration=6.0)
    off = _run("exp4", tmp_path / "off", limits=False, duration=6.0)
    pair = Comparison(on, off)
    assert pair.limited_steps == 0 and pair.same_figures
    a, b = np.load(on.folder / "log.npz"), np.load(off.folder / "log.npz")
    for name in ("q", "q_cmd", "y", "ydot_d", "status"):
        assert a[name].tobytes() == b[name].tobytes(), name
