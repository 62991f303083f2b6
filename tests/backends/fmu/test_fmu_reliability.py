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
from tests.conftest import CYLINDER_SPEC, plausible_torque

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


# --- items 1 and 4: an absurd sample, parameters that cannot work --------------------------------


def _same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def test_an_absurd_torque_sample_is_held_and_a_large_one_slowed_by_the_fmu(cyl: Built) -> None:
    """A torque sample beyond the plausible ones is held (IMPLAUSIBLE_MEASUREMENT) and the next
    regular steps are a twin's again, as if it had not come; a plausible but large one asks for
    a large velocity: the limit handling keeps the step within the joints' velocity limits
    (SATURATED, TASK_SCALED; with solver.limits: off it is held as IMPLAUSIBLE_RESULT,
    tests/backends/test_status_parity.py)."""
    x = inputs_at(cyl.model)
    limits = np.array([j.velocity for j in cyl.model.spec.robot.joints])
    with FmuController(cyl.fmu) as f, FmuController(cyl.fmu) as twin:
        _same(f.step(**x), twin.step(**x))
        before = f.outputs_now()["q_cmd_next"]
        bad = dict(x, tau_ext=np.where(np.arange(cyl.model.n) == 6, 1e300, 0.0))
        out = f.step(**bad)
        assert int(out["status"]) == 4096, out["status"]  # IMPLAUSIBLE_MEASUREMENT: held
        np.testing.assert_array_equal(out["q_cmd_next"], before)
        held = [m.message for m in f.messages if "held" in m.message]
        assert any("IMPLAUSIBLE_MEASUREMENT" in m for m in held), held
        for _ in range(10):
            _same(f.step(**x), twin.step(**x))
        # a plausible but large one asks for a velocity the limit handling slows down
        before = f.outputs_now()["q_cmd_next"]
        big = np.where(np.arange(cyl.model.n) == 1, 0.9 * plausible_torque(cyl.model), 0.0)
        out = f.step(**dict(x, tau_ext=big))  # joint 2: 1584 N.m
        status = int(out["status"])
        assert status & (256 | 512) == 256 | 512 and not status & 1024, status
        assert np.all(np.abs(out["qdot_d"]) <= limits) and 0 <= out["task_scale"][0] < 1
        step = np.abs(out["q_cmd_next"] - before)
        assert np.all(step <= limits * cyl.model.spec.control.period * (1 + 1e-12))


@pytest.mark.parametrize(
    ("params", "fragment"),
    [
        ({"kp": [1e300] * 6}, "kp[1] = 1.0000000000000001e+300 refused: kp must be >= 0 with"),
        ({"conflict_weights": [5e-324] * 6}, "conflict_weights[1] = 4.9406564584124654e-324"),
        ({"joint_stiffness": [1e-310] * 7}, "joint_stiffness[1]"),
        ({"damping": [1e300]}, "damping = 1.0000000000000001e+300 refused: damping must lie in"),
        ({"compliance_cylinder": np.diag([0, 0, 0, 3.0, 0, 0])}, "compliance_cylinder[4,4]"),
        ({"kp": [2.0] * 6, "w": [0.5, 0.5, 0.5, 0.5, 0.5, 1.5]}, "w[6] = 1.5 refused"),
    ],
)
def test_parameters_that_cannot_work_are_refused_all_or_nothing(
    cyl: Built, params: dict, fragment: str
) -> None:
    x = inputs_at(cyl.model)
    x["tau_ext"] = np.full(cyl.model.n, 0.5)
    with FmuController(cyl.fmu) as f, FmuController(cyl.fmu) as twin:
        _same(f.step(**x), twin.step(**x))
        with pytest.raises(ValueError, match="nothing was changed") as err:
            f.set_parameters(params)
        assert fragment in str(err.value), str(err.value)
        for _ in range(5):
            _same(f.step(**x), twin.step(**x))


def test_kp_and_period_are_checked_together(cyl: Built) -> None:
    x = inputs_at(cyl.model)
    with pytest.raises(ValueError, match=r"kp\[1\] = 5000 refused"):
        FmuController(cyl.fmu, {"kp": [5000.0] * 6})  # 5000 * 1 ms > 1
    with FmuController(cyl.fmu, {"period": [1e-4], "kp": [5000.0] * 6}) as f:  # one call
        assert f.period == 1e-4
        out = f.step(**x)
        assert np.all(np.isfinite(out["q_cmd_next"]))
        saved = f.snapshot()
    with FmuController(cyl.fmu) as g:  # its period is 1 ms; the state brings its own
        g.restore(saved)
        assert g.period == 1e-4
        assert np.all(np.isfinite(g.step(**x)["y"]))
