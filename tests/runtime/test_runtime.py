"""The six experiments of Table I on the simulated LWR: what the paper's equations predict."""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from runtime.commands import simulate
from runtime.metrics import Figure
from runtime.report import RunSummary
from runtime.scenario import load_scenario, scenario_path
from tests.conftest import CYLINDER_SPEC, ROOT

BACKEND = "casadi"


@pytest.fixture(scope="module")
def run_experiment(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    cache: dict[tuple[int, str | None], RunSummary] = {}

    def get(number: int, sensing: str | None = None) -> RunSummary:
        key = (number, sensing)
        if key not in cache:
            sc = load_scenario(scenario_path(number))
            if sensing is not None:
                sc = replace(sc, sensing=sensing)
            out = tmp_path_factory.mktemp(f"exp{number}")
            cache[key] = simulate(None, sc, BACKEND, out, quiet=True)
        return cache[key]

    return get


def _figure(run: RunSummary, prefix: str) -> Figure:
    return next(f for f in run.figures if f.name.startswith(prefix))


def _log(run: RunSummary) -> dict[str, np.ndarray]:
    with np.load(run.folder / "log.npz") as data:
        return dict(data)


@pytest.mark.parametrize("number", [1, 4])
def test_position_control_has_no_steady_state_error(run_experiment, number: int) -> None:  # type: ignore[no-untyped-def]
    run = run_experiment(number)
    ss = _figure(run, "steady-state tool error")
    assert ss.measured < 1.0 and ss.passed
    tracking = _figure(run, "max tool")
    assert np.isfinite(tracking.measured) and tracking.measured > 0.0


def test_exp2_static_displacement_is_eq26_and_return_is_first_order(run_experiment) -> None:  # type: ignore[no-untyped-def]
    run = run_experiment(2)
    for name in ("static displacement of h", "static displacement of theta"):
        f = _figure(run, name)
        assert f.predicted is not None and abs(f.predicted) > 1e-3
        assert abs(f.measured - f.predicted) <= 0.10 * abs(f.predicted), f
    tau = _figure(run, "return time constant of h")
    assert tau.passed, tau
    log = _log(run)
    # impedance, not position: the displacement is held while the push lasts
    h = list(log["row_names"]).index("h")
    assert abs(log["y"][6500, h] - log["y_d"][6500, h]) > 0.01


def test_exp3_force_outputs_are_dampers_and_r_stays_on_the_cylinder(run_experiment) -> None:  # type: ignore[no-untyped-def]
    run = run_experiment(3)
    for name in ("velocity of h", "velocity of theta"):
        f = _figure(run, name)
        assert f.predicted is not None and abs(f.predicted) > 1e-3
        assert abs(f.measured - f.predicted) <= 0.10 * abs(f.predicted), f
    assert _figure(run, "max deviation of r from the cylinder under the push").measured < 1.0


def test_exp5_impedance_lags_as_eq25_predicts_and_the_estimate_sees_inertia(run_experiment) -> None:  # type: ignore[no-untyped-def]
    est, true = run_experiment(5), run_experiment(5, "true")
    for run in (est, true):
        lag = _figure(run, "time lag")
        assert lag.predicted is not None
        assert abs(lag.measured - lag.predicted) <= 0.15 * lag.predicted, lag
    leak_est = _figure(est, "RMS of the sensed").measured
    leak_true = _figure(true, "RMS of the sensed").measured
    assert leak_true < 1e-9 < leak_est


def test_exp6_force_tracking_in_contact(run_experiment) -> None:  # type: ignore[no-untyped-def]
    run = run_experiment(6)
    rms = _figure(run, "RMS force-tracking error")
    assert rms.measured < 0.5, rms
    assert _figure(run, "max tool motion").measured < 1.0  # the robot barely moves
    log = _log(run)
    h = list(log["row_names"]).index("h")
    assert log["tau_y"][:, h].min() < -19.0  # it did press with about 21 N


def test_simulate_command_writes_log_figures_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "exp1"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "cli.py"),
            "simulate",
            str(CYLINDER_SPEC),
            "--experiment",
            "1",
            "--duration",
            "1.0",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    with np.load(out / "log.npz") as log:
        assert log["t"].size == 1000 and log["q"].shape == (1000, 7)
        for key in ("q_cmd", "y", "y_d", "tau_y", "tau_y_d", "ydot_d", "status"):
            assert key in log
    for name in ("outputs.png", "forces.png", "path.png", "summary.md"):
        assert (out / name).stat().st_size > 0
