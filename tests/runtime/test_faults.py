"""Issue 12's closed-loop fault cases, scenarios of ``specs/faults`` (docs/scenarios.md) on the
MuJoCo LWR: every bound met; the loss of contact in detail (the table taken away under a
force-controlled tool with a travel bound stops it within the bound and says so; without one the
tool runs on, status 0); the faults reach the controller as written; the kinds that compare with
the run without faults get it."""

from __future__ import annotations

import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from itasc_spec.model.status import HOLDS, Status
from runtime.api import prepare, run_prepared
from runtime.faults import active_steps
from runtime.loop import RunLog
from runtime.report import status_lines
from runtime.safety import FAULTS, Study, fault_studies, robustness_lines

BACKEND = "c" if shutil.which("gcc") else "casadi"
CASES = sorted(FAULTS.glob("*.yaml"))


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fault_build")


@pytest.fixture(scope="module")
def studies(workdir: Path) -> list[Study]:
    return fault_studies(BACKEND, workdir)  # every case once: the report's safety section


@pytest.fixture(scope="module")
def runs(studies: list[Study]) -> dict[str, RunLog]:
    assert len(studies) == len(CASES)
    return {p.stem: st.logs["fault"] for p, st in zip(CASES, studies, strict=True)}


@pytest.fixture(scope="module")
def contact(runs: dict[str, RunLog]) -> dict[str, RunLog]:
    return {name: runs[name] for name in ("contact_lost", "contact_lost_unbounded")}


def test_the_table_taken_away_stops_the_tool_at_its_travel_and_says_contact_lost(
    contact: dict[str, RunLog],
) -> None:
    log = contact["contact_lost"]
    t = log.t
    assert log.model is not None
    h = log.model.rows[0]
    assert h.name == "h" and h.travel == 0.05
    gone = t >= 5.0
    # in contact before: 2 mm below the set-point (the approach height above the table)
    assert abs(log.y[~gone][-1, 0] - log.y_d[~gone][-1, 0] + 0.002) < 2e-4
    assert (log.f_contact[(t > 4.0) & ~gone, 2] > 0.3).all()  # the table pushes back
    assert not log.f_contact[t > 5.01].any()  # nothing to press on once it is gone
    # then it goes down, and stops at the edge of its band, never past it
    offset = log.y[gone, 0] - log.y_d[gone, 0]
    assert offset.min() >= -0.05 - 5e-4
    assert abs(offset[-1] + 0.05) < 5e-4
    assert np.ptp(log.tool[t > 10.5, 2]) < 1e-4  # at rest
    # and says so: CONTACT_LOST from the slowing on, a warning of taken steps, no step held
    lost = log.status & int(Status.CONTACT_LOST) != 0
    assert not lost[~gone].any() and lost[t > 10.0].all()
    assert not (log.status & int(HOLDS)).any()
    assert any(line.startswith("CONTACT_LOST: ") for line in status_lines(t, log.status))
    assert log.figures and all(f.passed for f in log.figures), [f.row() for f in log.figures]


def test_without_a_travel_bound_the_tool_runs_on_and_nothing_is_said(
    contact: dict[str, RunLog],
) -> None:
    bounded, free = contact["contact_lost"], contact["contact_lost_unbounded"]
    gone = free.t >= 5.0
    drop = free.tool[gone, 2][0] - free.tool[gone, 2][-1]
    kept = bounded.tool[gone, 2][0] - bounded.tool[gone, 2][-1]
    assert drop > 0.07 and kept < 0.05, (drop, kept)  # [m] in 6 s at the eq. 28 speed
    end = free.t > 10.5
    speed = -np.polyfit(free.t[end], free.tool[end, 2], 1)[0]
    assert speed > 0.01, speed  # [m/s] and still going: to the floor, given time
    assert not free.status.any()
    assert status_lines(free.t, free.status) == ("every step OK",)
    judged = [f for f in free.figures if f.passed is not None]
    assert all(f.name.startswith(("peak joint", "smallest distance")) for f in judged)


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_every_fault_case_meets_its_bounds(path: Path, runs: dict[str, RunLog]) -> None:
    log = runs[path.stem]
    assert log.scenario is not None and log.scenario.metrics
    assert log.scenario.faults or path.stem == "setpoint_jump"  # a jump is a set-point piece
    assert not log.figures[0].name.startswith("not measured")
    failed = [f.row() for f in log.figures if f.passed is False]
    own = log.figures[: len(log.scenario.metrics)]
    assert not failed, failed
    if "recorded" in log.scenario.title:
        assert all(f.passed is None for f in own)
    else:  # judged (a figure without a bound beside them is recorded)
        assert sum(f.passed is True for f in own) >= 2, [f.row() for f in own]


def test_the_faults_reach_the_controller_as_written(runs: dict[str, RunLog]) -> None:
    log = runs["nan_burst"]
    assert log.scenario is not None and log.baseline is not None
    on = np.zeros(log.t.size, dtype=bool)
    on[active_steps(log.scenario.faults[0], log.t)] = True
    assert on.sum() == 100 and log.t[on][0] == pytest.approx(11.2)
    assert np.isnan(log.q[on]).all() and np.isfinite(log.q[~on]).all()
    assert log.q_true is not None and np.isfinite(log.q_true).all()  # what the robot really did
    assert (log.status[on] == int(Status.NONFINITE_INPUT)).all()
    np.testing.assert_array_equal(log.q_cmd[on], np.repeat(log.q_cmd[on][:1], on.sum(), 0))
    # the run without faults is the same scenario: equal up to the fault, held nowhere
    before = log.t < 11.2
    np.testing.assert_array_equal(log.q_cmd[before], log.baseline.q_cmd[before])
    assert not (log.baseline.status & int(HOLDS)).any()
    assert log.baseline.q_true is None  # it had no measurement fault


def test_the_comparing_kinds_alone_run_the_scenario_twice(workdir: Path) -> None:
    model, sc = prepare(None, FAULTS / "torque_spike_absurd.yaml")
    short = replace(sc.shortened(11.3), metrics=sc.metrics[:2])  # counts of status bits only
    log = run_prepared(model, short, BACKEND, workdir)
    assert log.baseline is None
    assert [f.measured for f in log.figures[:2]] == [1.0, 1.0]


def test_the_report_has_a_section_per_fault_case(studies: list[Study]) -> None:
    assert [s.title for s in studies] == [f"Fault: {prepare(None, p)[1].title}" for p in CASES]
    lines = robustness_lines(studies)
    assert lines[0] == "## Runtime safety (issues 6 and 12)"
    assert sum(line.startswith("### Fault: ") for line in lines) == len(CASES)


def test_the_set_point_jump_without_the_joint_limits_runs_past_them(
    runs: dict[str, RunLog], workdir: Path
) -> None:
    """The same jump with solver.limits: off (today's eq. 8): the joints run beyond their
    velocity limits and the command past a position limit, with warnings only; with the limits
    on (the case as written) neither, the task slowed down instead."""
    model, sc = prepare(None, FAULTS / "setpoint_jump.yaml", limits=False)
    off = run_prepared(model, sc, BACKEND, workdir)
    rate, margin = off.figures[0], off.figures[1]
    assert rate.measured > 100.0 and not rate.passed, rate.row()
    assert margin.measured < 0.0, margin.row()
    assert (off.status & int(Status.VELOCITY_LIMIT)).any()
    assert not (off.status & int(Status.TASK_SCALED)).any()
    on = runs["setpoint_jump"]
    assert on.figures[0].measured <= 100.0 * (1 + 1e-9)
    assert (on.status & int(Status.TASK_SCALED)).any()
