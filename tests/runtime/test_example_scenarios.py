"""The examples run (issue 13 §4): every spec of specs/examples/ has its scenarios in
specs/examples/scenarios/; each runs for a short time with its files written; each meets its
bounds over its whole duration with the C controller; the CasADi and FMU controllers give the
same metrics as the C one (within 1e-9 relative) over a short run. ``make examples`` runs
them in full and writes their reports."""

from __future__ import annotations

import math
import shutil
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from itasc_spec.model.status import HOLDS
from runtime.api import simulate
from runtime.commands import simulate as simulate_to
from runtime.scenario import EXAMPLE_SCENARIOS, Scenario
from runtime.scenario_read import load_scenario
from tests.conftest import SPECS

SCENARIOS = sorted(EXAMPLE_SCENARIOS.glob("*.yaml"))
IDS = [p.stem for p in SCENARIOS]
needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="the C backend needs gcc")


@pytest.fixture(autouse=True)
def _quiet_plants() -> None:
    warnings.filterwarnings("ignore", message=".*capsules.*")


def test_every_example_spec_has_its_scenarios() -> None:
    specs = sorted((SPECS / "examples").glob("*.yaml"))
    for spec in specs:
        mine = [p for p in SCENARIOS if p.stem.startswith(spec.stem)]
        assert mine, f"{spec.name} has no scenario in {EXAMPLE_SCENARIOS}"
        for p in mine:
            sc = load_scenario(p)
            assert sc.spec == spec.resolve() and sc.metrics
            assert any(m.bound is not None for m in sc.metrics), p.name


@needs_gcc
@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_every_example_runs_for_a_short_time(path: Path, tmp_path: Path) -> None:
    sc = load_scenario(path).shortened(1.0)
    summary = simulate_to(None, sc, "c", tmp_path, quiet=True)
    with np.load(tmp_path / "log.npz") as log:
        assert log["t"].size == round(1.0 / (log["t"][1] - log["t"][0]))
        assert np.isfinite(log["q_cmd"]).all() and np.isfinite(log["y"]).all()
        assert not (log["status"] & int(HOLDS)).any()
    assert summary.figures[0].name.startswith("not measured")  # its windows come later
    for name in ("summary.md", "outputs.png", "forces.png", "path.png"):
        assert (tmp_path / name).stat().st_size > 0


@needs_gcc
@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_every_example_meets_its_bounds_with_the_c_controller(path: Path) -> None:
    log = simulate(None, path, backend="c")
    failed = [f for f in log.figures if f.passed is False]
    assert not failed, failed
    assert sum(f.passed is True for f in log.figures) >= 3
    assert not (log.status & int(HOLDS)).any()


def _short(sc: Scenario, duration: float) -> Scenario:
    """The scenario cut at ``duration`` with every metric measured in its last three quarters
    (the same kinds, windows that the short run has)."""
    window = (duration / 4, duration)
    metrics = tuple(replace(m, window=window, window_name=None, since=None) for m in sc.metrics)
    return replace(sc.shortened(duration), windows={}, metrics=metrics)


def _same(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b)) or abs(a - b) <= 1e-15


@needs_gcc
@pytest.mark.parametrize("path", SCENARIOS, ids=IDS)
def test_the_backends_give_the_same_metrics(path: Path) -> None:
    sc = _short(load_scenario(path), 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", np.exceptions.RankWarning)  # fits on short windows
        logs = {b: simulate(None, sc, backend=b) for b in ("c", "casadi", "fmu")}
    reference = logs["c"].figures
    assert len(reference) == len(sc.metrics) + 2  # the limit margins
    for backend in ("casadi", "fmu"):
        for want, got in zip(reference, logs[backend].figures, strict=True):
            assert want.name == got.name
            assert _same(want.measured, got.measured), (backend, want, got)
            if want.predicted is not None:
                assert got.predicted is not None and _same(want.predicted, got.predicted)
        worst = float(np.max(np.abs(logs[backend].y - logs["c"].y)))
        assert worst <= 1e-9, (backend, worst)
