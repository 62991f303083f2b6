"""Shared test glue: robot files, the CLI; random controller states: sampling/; the reference
problem: reference/."""

from __future__ import annotations

import importlib.metadata
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from itasc_spec.model import Model
from reference.numpy_controller import RefProblem
from reference.problem import ref_problem as ref_problem  # the tests import it from here
from sampling.states import CYLINDER_SPEC as CYLINDER_SPEC  # the tests import these from here
from sampling.states import ROOT
from sampling.states import SPECS as SPECS
from sampling.states import TWO_TASK_SPEC as TWO_TASK_SPEC
from sampling.states import random_spd as random_spd
from sampling.states import random_state as random_state

TESTS = ROOT / "tests"


def panda_urdf() -> Path:
    """The Franka Panda URDF shipped by the example-robot-data package (a test dependency)."""
    for f in importlib.metadata.files("example-robot-data") or ():
        if str(f).endswith("panda_description/urdf/panda.urdf"):
            return Path(str(f.locate())).resolve()
    pytest.skip("example-robot-data's panda.urdf not found")
    raise AssertionError


@pytest.fixture(scope="session")
def panda_path() -> Path:
    return panda_urdf()


def evaluate(model: Model, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = model.step_function()(**inputs)
    return {k: np.asarray(v) for k, v in out.items()}


def plausible_torque(model: Model) -> np.ndarray:
    """The largest |tau_ext| per joint the step takes (the signal table's plausible range)."""
    sig = next(s for s in model.inputs if s.name == "tau_ext")
    assert sig.plausible is not None
    return np.array([hi for _, hi in sig.plausible])


def implausible_or_far_state(
    model: Model, problem: RefProblem, rng: np.random.Generator, k: int
) -> dict[str, np.ndarray]:
    """A random state for the implausible-result tests: every fourth (k % 4 == 0) with torques
    beyond the plausible ones (held before the kernel runs), the others plausible with their
    set-points far within their ranges (a rotation up to 31 rad), so |qdot_d| has any size."""
    state = random_state(model, problem, rng)
    if k % 4 == 0:
        state["tau_ext"] = state["tau_ext"] * 10.0 ** rng.uniform(3, 30)
    else:
        angle = np.array([not r.linear for r in model.rows])
        state["y_d"] = state["y_d"] * np.where(angle, 10.0 ** rng.uniform(0, 1.5, model.m), 1)
    return state


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``python cli.py ARGS`` as a user runs it, output captured."""
    return subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), *args],
        capture_output=True,
        text=True,
        cwd=cwd,
        check=False,
        timeout=300,
    )


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--update-golden",
        action="store_true",
        help="rewrite tests/golden/ from the current generators instead of comparing with it",
    )
