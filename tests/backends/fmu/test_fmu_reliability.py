"""The FMU against a wrong clock and bad parameters (issue 12, items 1, 4 and 6).

``fmi2DoStep``'s ``currentCommunicationPoint`` must be the FMU's time (within
1e-6 period + 16 eps |t|), and a step may hold at most ``max_steps_per_call`` periods; anything
else is refused with fmi2Error, a logged reason, and nothing changed.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.fmu import FmuConfig, emit_and_build
from itasc_spec.backends.fmu.controller import FmuController
from itasc_spec.model import Model
from tests.conftest import CYLINDER_SPEC

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)

_ERROR = 3
_LAST_SUCCESSFUL_TIME = 2


@dataclass
class Built:
    model: Model
    fmu: Path
    manifest_max: int


@pytest.fixture(scope="module")
def cyl(tmp_path_factory: pytest.TempPathFactory) -> Built:
    import json

    model = itasc_spec.load(CYLINDER_SPEC)
    out = tmp_path_factory.mktemp("fmu_rel") / "fmu"
    (fmu, _), _ = emit_and_build(model, out)
    manifest = json.loads((out / "manifest.json").read_text())
    return Built(model, fmu, int(manifest["fmu"]["max_steps_per_call"]))


def inputs_at(model: Model) -> dict[str, np.ndarray]:
    base = model.default_inputs()
    return {k: base[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")}


def _time(f: FmuController) -> float:
    return float(f.slave.getRealStatus(_LAST_SUCCESSFUL_TIME))


def _do_step(f: FmuController, t: float, h: float) -> int:
    return int(f._do_step(f.slave.component, t, h, 1))


def test_communication_point_must_be_the_fmus_time(cyl: Built) -> None:
    x = inputs_at(cyl.model)
    x["tau_ext"] = np.linspace(-1, 1, cyl.model.n)
    with FmuController(cyl.fmu) as f:
        for _ in range(3):
            f.step(**x)
        period, now = f.period, _time(f)
        assert now == pytest.approx(3 * period, abs=1e-15)
        before = f.outputs_now()
        for t in (float("nan"), -float("nan"), float("inf"), -float("inf"), now - period,
                  now + period, now - 1e-5 * period, now + 1e-5 * period, 0.0):  # fmt: skip
            n_msgs = len(f.messages)
            assert _do_step(f, t, period) == _ERROR, t
            assert _time(f) == now
            after = f.outputs_now()
            for name in before:
                np.testing.assert_array_equal(before[name], after[name])
            new = [m for m in list(f.messages)[n_msgs:] if m.status == _ERROR]
            assert len(new) == 1 and "communication point" in new[0].message, new
            assert "nothing was stepped" in new[0].message
        # the importer's rounding is accepted, and the FMU then follows the importer's clock
        assert _do_step(f, now + 5e-7 * period, period) == 0
        assert _time(f) == now + 5e-7 * period + period


def test_communication_point_tolerance_grows_with_the_time(cyl: Built) -> None:
    """At t = 1e8 s an ulp is 1.5e-8 s, more than 1e-6 period: a clock computed as start + k h
    (not t + h) still matches."""
    x = inputs_at(cyl.model)
    with FmuController(cyl.fmu) as f:
        f._start = 1e8  # the next reset's fmi2SetupExperiment start time
        f.reset(x["q"], None)
        period, t = f.period, 1e8
        for k in range(1, 50):
            assert _do_step(f, t, period) == 0, k
            t = 1e8 + k * period  # the importer's clock: not t + period, rounding differs
        assert _do_step(f, t + 1e-3 * period, period) == _ERROR


def test_steps_of_more_than_the_maximum_periods_are_refused(cyl: Built) -> None:
    assert cyl.manifest_max == FmuConfig().max_steps_per_call == 1000
    x = inputs_at(cyl.model)
    with FmuController(cyl.fmu) as f:
        f.step(**x)
        now = _time(f)
        for periods in (cyl.manifest_max + 1, 1e7):  # 1e7: the 1e4 s step of the issue
            assert _do_step(f, now, periods * f.period) == _ERROR
            assert _time(f) == now
            assert "at most 1000 controller periods" in f.messages[-1].message
        out = f.step(**x, periods=cyl.manifest_max)  # the maximum itself is a step
        assert _time(f) == pytest.approx(now + 1000 * f.period, rel=1e-12)
        assert np.all(np.isfinite(out["q_cmd_next"]))
