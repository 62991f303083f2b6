"""What the FMU backend's tests share: the cylinder's FMU and C library, built once per session,
and experiment 6 run with the FMU and the C library stepped side by side (:class:`Tee`)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends.fmu import emit_and_build
from itasc_spec.backends.fmu.controller import FmuController
from itasc_spec.model import Model
from runtime.loop import run
from runtime.plant import LwrPlant
from runtime.scenario import load_scenario, scenario_path
from tests.conftest import CYLINDER_SPEC

TOL = 1e-12


@dataclass
class Built:
    model: Model
    fmu: Path
    c: cbackend.CLibrary
    folder: Path


@pytest.fixture(scope="session")
def cyl(tmp_path_factory: pytest.TempPathFactory) -> Built:
    root = tmp_path_factory.mktemp("fmu")
    model = itasc_spec.load(CYLINDER_SPEC)
    files, result = emit_and_build(model, root / "fmu")
    assert result is not None and files[0].name == "cylinder_lwr.fmu"
    cbackend.emit(model, root / "c")
    return Built(model, files[0], cbackend.load(root / "c"), root)


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    if a.size == 0:
        return 0.0
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0
    return float(np.max(np.abs(a - b)[~same] / np.maximum(1.0, np.abs(b)[~same])))


def inputs_at(model: Model, q: np.ndarray | None = None) -> dict[str, np.ndarray]:
    base = model.default_inputs(q)
    return {k: base[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")}


class Tee:
    """Drives the loop with the FMU and steps the C library's controller on the same inputs,
    recording the inputs, the w the loop sets, and the worst difference of every output."""

    def __init__(self, fmu: FmuController, c: cbackend.CController, w: np.ndarray) -> None:
        self.fmu, self.c, self.w = fmu, c, np.array(w, dtype=float)
        self.inputs: list[np.ndarray] = []
        self.c_outputs: list[dict[str, np.ndarray]] = []
        self.worst: dict[str, float] = {}
        self.status_differs = 0

    def reset(self, q0: np.ndarray, chi_f: np.ndarray | None = None) -> dict[str, np.ndarray]:
        self.c.init(q0)  # what the FMU's initialisation runs: NAME_init at q0
        return self.fmu.reset(q0, chi_f)

    def set_parameters(self, params: dict[str, np.ndarray]) -> None:
        self.fmu.set_parameters(params)
        self.c.set_params(params)
        if "w" in params:
            self.w = np.array(params["w"], dtype=float)

    def step(self, *args: np.ndarray) -> dict[str, np.ndarray]:
        a, b = self.fmu.step(*args), self.c.step(*args)
        self.inputs.append(np.concatenate([np.ravel(v) for v in (*args, self.w)]))
        self.c_outputs.append(b)
        self.status_differs += int(a["status"]) != int(b["status"])
        for name, value in b.items():
            self.worst[name] = max(self.worst.get(name, 0.0), rel_diff(a[name], value))
        return a


@pytest.fixture(scope="session")
def exp6(cyl: Built) -> Tee:
    sc = load_scenario(scenario_path(6))
    model = itasc_spec.load(sc.spec, sc.modes)
    params = model.default_parameters()
    plant = LwrPlant.for_robot(model.spec.robot)
    tee = Tee(FmuController(cyl.fmu, params), cyl.c.controller(params), params["w"])
    log = run(model, sc, tee, plant)
    tee.fmu.close()
    assert log.t.size == len(tee.inputs) == round(sc.duration / plant.dt)
    assert log.tau_y[:, 0].min() < -19.0  # it pressed on the table, after the w switch
    return tee
