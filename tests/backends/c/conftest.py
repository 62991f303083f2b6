"""What the C backend's tests share: the libraries built once per session (the two specs and
the r = 0 variant of the cylinder), random states, the CasADi reference evaluation."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CLibrary, emit_and_build, load
from itasc_spec.backends.c.build import BuildResult
from itasc_spec.model import Model
from tests.c_support import axis_model
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, random_state, ref_problem

SPECS = {"cylinder": CYLINDER_SPEC, "two_task": TWO_TASK_SPEC}
N_STATES = 1000  # random states compared with the CasADi Function, per spec


@dataclass
class Built:
    key: str
    model: Model
    folder: Path
    lib: CLibrary
    result: BuildResult


def _build(model: Model, folder: Path, key: str) -> Built:
    files, result = emit_and_build(model, folder)
    assert result is not None
    assert {p.name for p in files} >= {f"{model.spec.name}.c", f"{model.spec.name}.h"}
    return Built(key, model, folder, load(folder), result)


@pytest.fixture(scope="session")
def built_all(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Built]:
    root = tmp_path_factory.mktemp("c_backend")
    out = {k: _build(itasc_spec.load(p), root / k, k) for k, p in SPECS.items()}
    out["axis"] = _build(axis_model(root), root / "axis", "axis")
    return out


@pytest.fixture(params=list(SPECS))
def built(request: pytest.FixtureRequest, built_all: dict[str, Built]) -> Built:
    return built_all[request.param]


@pytest.fixture(scope="session")
def built_off(tmp_path_factory: pytest.TempPathFactory) -> Built:
    """The cylinder spec with solver.limits: off: today's controller (q̇_d of eq. 8, warned
    about or held beyond the limits, not kept within them)."""
    root = tmp_path_factory.mktemp("c_backend_off")
    model = itasc_spec.load(CYLINDER_SPEC, limits=False)
    return _build(model, root / "cylinder_off", "cylinder_off")


@functools.cache
def states(key: str) -> list[dict[str, np.ndarray]]:
    model = itasc_spec.load(SPECS[key])
    problem = ref_problem(model)
    rng = np.random.default_rng(31 + len(key))
    return [random_state(model, problem, rng) for _ in range(N_STATES)]


def casadi_eval(model: Model, inputs: dict[str, Any]) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in model.step_function()(**inputs).items()}


def rel_error(got: np.ndarray, want: np.ndarray) -> float:
    scale = max(1.0, float(np.abs(want).max()))
    return float(np.abs(np.asarray(got).reshape(want.shape) - want).max()) / scale
