"""Scenarios as data (issue 13 §3): the format's pieces do what docs/scenarios.md says.

Set-point pieces (hold, trapezoidal move, CSV series) against their definitions, the format of
before issue 13 read into the same scenario as today's file, measurement faults on what the
controller is given (and its status), weight switches by mode, bounds, the metric kinds the
reader knows and the ones ``runtime.metrics`` measures, ``simulate``'s exit status and that
progress stays off a pipe.
"""

from __future__ import annotations

import io
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.casadi import CasadiController
from itasc_spec.errors import Location
from itasc_spec.model.status import Status
from runtime.api import simulate
from runtime.loop import Setpoints, run
from runtime.metrics import KINDS, figures
from runtime.plant import make_plant
from runtime.progress import Progress
from runtime.scenario import (
    Bound,
    Fault,
    Metric,
    Profile,
    Ref,
    Scenario,
    Segment,
    scenario_path,
)
from runtime.scenario_metrics import METRIC_KEYS
from runtime.scenario_read import load_scenario
from tests.conftest import CYLINDER_SPEC, ROOT

EXP6_BEFORE = """\
experiment: 6
title: theta and r in position, h in force, in contact with the table
spec: {spec}
modes: {{h: position, theta: position}}
sensing: estimated
duration: 18.0
initial_force: {{h: -1.0}}
moves:
  - {{output: h, kind: position, start: 0.0, duration: 2.5, to: -0.198}}
  - {{output: h, kind: force, start: 6.0, duration: 5.0, to: -21.0}}
  - {{output: h, kind: force, start: 12.0, duration: 5.0, to: -1.0}}
switches:
  - {{t: 3.0, output: h, weight: 1.0}}
windows: {{contact: [5.0, 6.0], profile: [6.0, 18.0]}}
"""


def _model():  # type: ignore[no-untyped-def]
    return itasc_spec.load(CYLINDER_SPEC)


def test_pieces_hold_move_and_series() -> None:
    model = _model()
    y0 = model.default_inputs()["y_d"]
    sc = Scenario(
        title="pieces",
        spec=CYLINDER_SPEC,
        duration=6.0,
        setpoints=(
            Profile(
                Ref("theta"),
                (
                    Segment("move", 0.5, 2.0, 1.0),  # from where the loop closes to 2 rad
                    Segment("hold", 2.0, 1.8),  # a jump (issue 12's set-point jump)
                    Segment("series", 3.0, times=(3.0, 4.0, 5.0), values=(1.8, 2.2, 2.0)),
                ),
            ),
        ),
        forces=(Profile(Ref("cyl.h"), (Segment("hold", 0.0, -1.0),)),),
    )
    sp = Setpoints(model, sc, y0)
    t = np.arange(6000) * 1e-3
    y_d, rate, tau_d, tau_rate = sp.sample(t)
    th, h = 1, 0
    assert y_d[0, th] == y0[th] and y_d[1500, th] == 2.0 and rate[1500, th] == 0.0
    assert y_d[2000, th] == 1.8 and y_d[2999, th] == 1.8  # held after the jump
    np.testing.assert_allclose(y_d[3500, th], 2.0, atol=1e-12)  # halfway from 1.8 to 2.2
    np.testing.assert_allclose(rate[3500, th], 0.4, atol=1e-12)  # the segment's slope
    np.testing.assert_allclose(rate[4500, th], -0.2, atol=1e-12)
    assert y_d[5500, th] == 2.0 and rate[5500, th] == 0.0  # the last value holds
    assert (tau_d[:, h] == -1.0).all() and not tau_rate.any()
    for k in range(0, t.size, 97):  # the vectorised table is the scalar evaluation
        for got, want in zip((y_d, rate, tau_d, tau_rate), sp(float(t[k])), strict=True):
            np.testing.assert_array_equal(got[k], want)


def test_a_csv_series_is_read_against_the_outputs_name(tmp_path: Path) -> None:
    (tmp_path / "theta.csv").write_text("# a path\nt, cyl.theta\n0.0, 1.5\n2.0, 1.7\n")
    path = tmp_path / "sc.yaml"
    path.write_text(
        f"spec: {CYLINDER_SPEC}\nduration: 3.0\n"
        "setpoints:\n  cyl.theta:\n    - {csv: theta.csv}\n"
    )
    sc = load_scenario(path)
    (seg,) = sc.setpoints[0].segments
    assert seg.kind == "series" and seg.times == (0.0, 2.0) and seg.values == (1.5, 1.7)


def test_the_format_before_issue_13_reads_as_todays_file(tmp_path: Path) -> None:
    """Branches may still add experiments in the old format: exp. 6 written that way gives the
    same set-points, switches and windows as specs/experiments/exp6.yaml."""
    old = tmp_path / "exp6.yaml"
    old.write_text(EXP6_BEFORE.format(spec=CYLINDER_SPEC))
    before, now = load_scenario(old), load_scenario(scenario_path(6))
    assert before.number == now.number == 6 and before.windows == now.windows
    assert [(s.at, s.weight) for s in before.switches] == [(s.at, s.weight) for s in now.switches]
    model = itasc_spec.load(CYLINDER_SPEC, now.modes)
    y0 = model.default_inputs()["y_d"]
    t = np.arange(18000) * 1e-3
    for a, b in zip(
        Setpoints(model, before, y0).sample(t), Setpoints(model, now, y0).sample(t), strict=True
    ):
        np.testing.assert_array_equal(a, b)


def _faulty(faults: tuple[Fault, ...]):  # type: ignore[no-untyped-def]
    model = _model()
    sc = Scenario(title="faults", spec=CYLINDER_SPEC, duration=0.6, faults=faults)
    return model, run(model, sc, CasadiController.of(model), make_plant(model))


def test_measurement_faults_corrupt_what_the_controller_is_given() -> None:
    j2 = ("lwr_joint_2",)
    model, log = _faulty(
        (
            Fault("q", "nan", 0.1, 0.105, j2),
            Fault("q", "hold", 0.2, 0.21),
            Fault("tau_ext", "offset", 0.3, 0.302, j2, (30.0,)),
            Fault("q", "delay", 0.4, 0.45, None, (), 3),
            Fault("tau_ext", "zero", 0.5, 0.51),
        )
    )
    assert log.q_true is not None
    k = np.arange(log.t.size)
    nan = (k >= 100) & (k < 105)
    assert np.isnan(log.q[nan, 1]).all() and np.isfinite(log.q[~nan]).all()
    assert (log.status[nan] & Status.NONFINITE_INPUT).all()  # held: it says why
    np.testing.assert_array_equal(log.q_cmd[nan], np.repeat(log.q_cmd[99:100], 5, axis=0))
    np.testing.assert_array_equal(log.q[200:210], np.repeat(log.q[199:200], 10, axis=0))
    np.testing.assert_array_equal(log.q[400:450], log.q_true[397:447])
    assert not (log.status[~nan] & Status.NONFINITE_INPUT).any()
    sc = Scenario(
        title="faults",
        spec=CYLINDER_SPEC,
        duration=0.6,
        metrics=(Metric("held_steps", "", bound=Bound(below=1.0)),),
    )
    held = figures(log, model, sc)[0]
    assert held.measured == 5 and held.passed is False and held.bound == "< 1 steps"


def test_a_switch_by_mode_is_its_weight() -> None:
    sc = load_scenario(scenario_path(6))
    (sw,) = sc.switches
    assert sw.output.name == "cyl.h" and sw.weight == 1.0 and sw.at == 3.0


def test_bounds() -> None:
    assert Bound(below=1.0).text("mm") == "< 1 mm" and Bound(below=1.0).met(0.5, None)
    assert not Bound(below=1.0).met(float("nan"), None)  # not measured is not met
    rel = Bound(relative=0.1)
    assert rel.text("s") == "within 10% of prediction" and rel.met(1.05, 1.0)
    assert not rel.met(1.2, 1.0) and not rel.met(1.0, None)
    assert Bound(above=0.0, below=2.0).text("N") == "in (0, 2) N"


def test_every_metric_kind_the_reader_takes_is_measured() -> None:
    assert set(KINDS) == set(METRIC_KEYS)


def test_simulate_exits_1_when_a_bound_is_not_met_and_writes_everything(tmp_path: Path) -> None:
    path = tmp_path / "strict.yaml"
    path.write_text(
        f"spec: {CYLINDER_SPEC}\nduration: 0.5\npushes:\n"
        "  - {start: 0.1, ramp: 0.1, hold: 0.2, release: 0.1, force: [0, 10, 0]}\n"
        "metrics:\n  - {kind: tool_error, name: no deviation at all, bound: {below: 0.0001}}\n"
    )
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "cli.py"),
            "simulate",
            "--scenario",
            str(path),
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 1, proc.stderr
    assert "BOUND NOT MET: no deviation at all" in proc.stderr
    assert "[" not in proc.stderr.split("BOUND")[0]  # no progress bar on a pipe
    summary = (out / "summary.md").read_text()
    assert "| no deviation at all |" in summary and "**no**" in summary
    for name in ("log.npz", "outputs.png", "forces.png", "path.png"):
        assert (out / name).stat().st_size > 0


def test_progress_only_on_a_terminal() -> None:
    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    pipe, tty = io.StringIO(), Tty()
    for stream in (pipe, tty):
        p = Progress("exp", stream=stream)
        p.note("building")
        for k in range(0, 1001, 100):
            p(k, 1000)
    assert pipe.getvalue() == ""
    assert "building" in tty.getvalue() and "100.0%" in tty.getvalue()
    assert tty.getvalue().endswith("\n")
    quiet = Tty()
    Progress("exp", enabled=False, stream=quiet)(1000, 1000)
    assert quiet.getvalue() == ""


def test_the_api_returns_a_log_with_names_figures_and_plots(tmp_path: Path) -> None:
    log = simulate(CYLINDER_SPEC, scenario_path(1), backend="casadi", duration=1.0)
    assert log.t.size == 1000 and log["y"].shape == (1000, 6)
    np.testing.assert_array_equal(log.output("cyl.h"), log.y[:, 0])
    np.testing.assert_array_equal(log.output("theta", "y_d"), log.y_d[:, 1])
    with pytest.raises(KeyError, match=r"cyl\.h, cyl\.theta"):
        log.output("height")
    assert log.figures[0].name.startswith("not measured")  # the windows end after 1 s
    assert [p.name for p in log.plot(tmp_path)] == ["outputs.png", "forces.png", "path.png"]
    saved = np.load(log.save(tmp_path / "log.npz"))
    assert list(saved["labels"]) == list(log.labels)


def test_a_scenario_is_refused_on_another_spec() -> None:
    from itasc_spec.errors import SpecError

    with pytest.raises(SpecError, match="written for spec 'cylinder_lwr'"):
        simulate(ROOT / "specs/examples/panda_press.yaml", scenario_path(1))
    sc = replace(load_scenario(scenario_path(1)), modes={})
    assert simulate(_model(), sc, backend="casadi", duration=0.05).t.size == 50


def test_a_surface_taken_away_is_a_loss_of_contact() -> None:
    from runtime.api import make_plant_for, prepare, run_prepared

    path = ROOT / "specs/examples/scenarios/panda_press.yaml"
    lost = Fault("surface", "remove", 4.0, 4.3, loc=Location("test"), object="table")
    model, sc = prepare(None, path)
    sc = replace(sc.shortened(5.0), faults=(lost,))
    plant = make_plant_for(model, sc)
    log = run_prepared(model, sc, "casadi", plant=plant)
    force = log.f_contact[:, 2]
    assert (force[3500:4000] > 9.0).all()  # pressing before
    assert not force[4005:4300].any()  # nothing to press on
    assert (force[4700:] > 5.0).all()  # the pad is back on the mat
    assert plant.model.geom("surface_table_geom").conaffinity == 1  # put back after the run
