"""The runtime's Python API: run a scenario on a spec's generated controller and get its log.

``runtime.simulate(spec_or_model, scenario, backend="c") -> RunLog``: the model (a spec's path or
a :class:`~itasc_spec.model.Model`) with the scenario's mode overrides, its controller built by
the backend (cached by spec hash in ``generated/_build``), the plant for its robot and the
scenario's environment, the closed loop, and the scenario's metrics on the log
(``log.figures``, ``log.passed``); ``log.plot(folder)`` draws it, ``log.save(path)`` keeps it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from itasc_spec.model import Model
from runtime.backends import make_controller
from runtime.fault_metrics import BASELINE_KINDS
from runtime.loop import RunLog, run
from runtime.metrics import figures
from runtime.plant import Plant, make_plant
from runtime.scenario import Scenario, model_for
from runtime.scenario_read import load_scenario

BUILD_CACHE = Path("generated") / "_build"  # backends' builds, by spec hash (relative to cwd)


def scenario_of(scenario: Scenario | str | Path) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load_scenario(scenario)


def prepare(
    spec_or_model: Model | str | Path | None,
    scenario: Scenario | str | Path,
    modes: dict[str, str] | None = None,
    duration: float | None = None,
    sensing: str | None = None,
    limits: bool | None = None,
) -> tuple[Model, Scenario]:
    """The scenario (cut at ``duration``, with ``sensing``) and the model it runs on (``limits``:
    the spec's ``solver.limits`` overridden), every name it uses checked against the spec
    (located errors) before anything runs or is written."""
    sc = scenario_of(scenario)
    if sensing is not None:
        sc = sc.with_sensing(sensing)
    if duration is not None:
        sc = sc.shortened(duration)
    if isinstance(spec_or_model, Model):
        model = spec_or_model
        if limits is not None and limits != model.spec.solver.limits:
            raise ValueError("limits: give a Model with the solver.limits wanted, or a path")
        if sc.modes or modes:  # the scenario's modes are the model's spec reloaded with them
            spec = model.spec
            earlier = dict(o.split("=", 1) for o in spec.overrides)
            kept = earlier.pop("solver.limits", None)  # not a mode: the solver.limits override
            again = None if kept is None else kept == "on"
            model = model_for(sc, Path(spec.source), {**earlier, **(modes or {})}, again)
        else:
            model_for_check(sc, model)
    else:
        path = None if spec_or_model is None else Path(spec_or_model)
        model = model_for(sc, path, modes, limits)
    model.require_regular_vkc()  # before anything is written: the start-up closure would stop
    return model, sc


def model_for_check(sc: Scenario, model: Model) -> None:
    from runtime.scenario import bind, check_spec_matches

    check_spec_matches(sc, model.spec.name, Path(model.spec.source))
    bind(sc, model.spec)


def make_plant_for(model: Model, sc: Scenario) -> Plant:
    """The simulated robot of ``model`` in the scenario's environment, with its sensing (a bad
    surface is a located error at its line of the scenario)."""
    return make_plant(model, sc.environment.surfaces, sc.sensing)


def simulate(
    spec_or_model: Model | str | Path | None,
    scenario: Scenario | str | Path,
    backend: str = "c",
    *,
    duration: float | None = None,
    sensing: str | None = None,
    modes: dict[str, str] | None = None,
    workdir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[..., None] | None = None,
    limits: bool | None = None,
) -> RunLog:
    """Run ``scenario`` (a file or a :class:`Scenario`) on the controller the ``backend``
    generates for ``spec_or_model`` (None: the spec the scenario names) and return its log,
    with the scenario's metrics in ``log.figures``. A bad scenario or spec raises the located
    :class:`~itasc_spec.errors.SpecError`; a bound that is not met is in the figures, not
    raised (``log.passed``). ``limits``: override the spec's ``solver.limits``."""
    model, sc = prepare(spec_or_model, scenario, modes, duration, sensing, limits)
    return run_prepared(model, sc, backend, workdir, progress, observer)


def run_prepared(
    model: Model,
    sc: Scenario,
    backend: str,
    workdir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[..., None] | None = None,
    plant: Plant | None = None,
) -> RunLog:
    """Run a prepared scenario (:func:`prepare`) and measure it. A scenario with faults whose
    metrics compare with the undisturbed run (:data:`BASELINE_KINDS`) is run twice with one
    controller: without its faults (``log.baseline``, on a plant of its own), then with them."""
    plant = plant or make_plant_for(model, sc)
    controller = make_controller(model, backend, Path(workdir or BUILD_CACHE))
    baseline = None
    if any(m.kind in BASELINE_KINDS for m in sc.metrics):
        clean = replace(sc, faults=())
        baseline = run(model, clean, controller, make_plant_for(model, clean))
    start = time.perf_counter()
    log = run(model, sc, controller, plant, progress=progress, observer=observer)
    log.wall_time = time.perf_counter() - start
    log.model, log.scenario, log.backend, log.baseline = model, sc, backend, baseline
    log.figures = figures(log, model, sc)
    return log
