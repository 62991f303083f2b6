"""The FMU's fmi2 behaviour: step sizes, FMU state, parameter ranges, tunable and fixed
parameters, reset, terminate and re-instantiation, refused start, the batch, the step rate."""

from __future__ import annotations

import re
import shutil

import numpy as np
import pytest

from itasc_spec.backends.fmu.controller import FmuController, FmuError, step_rate
from tests.backends.fmu.conftest import TOL, Built, inputs_at, rel_diff

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)


# --- fmi2 behaviour -------------------------------------------------------------------------


def test_step_sizes_whole_multiples_and_fmu_state(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.linspace(-2, 2, model.n)
    with FmuController(cyl.fmu) as f:
        for _ in range(5):
            f.step(**x)
        saved = f.snapshot()
        three = f.step(**x, periods=3)
        f.restore(saved)
        singles = [f.step(**x) for _ in range(3)]
        for name in three:
            if name != "status":
                np.testing.assert_array_equal(three[name], singles[-1][name])
        # whole multiples within rounding, anything else refused with the reason logged
        f.do_step(f.period * (1 + 1e-9))
        for h in (1.5 * f.period, 0.5 * f.period, 0.0, -f.period, float("nan")):
            f.restore(saved)
            before = f.outputs_now()
            with pytest.raises(FmuError, match=r"fmi2DoStep failed: .* refused"):
                f.do_step(h)
            after = f.outputs_now()
            for name in before:
                np.testing.assert_array_equal(before[name], after[name])
        assert any("not a whole multiple of the controller period" in m.message for m in f.messages)
        # a state restored into another instance continues identically
        f.restore(saved)
        want = [f.step(**x) for _ in range(20)]
    with FmuController(cyl.fmu, instance_name="other") as g:
        g.restore(saved)
        for w in want:
            got = g.step(**x)
            for name in w:
                np.testing.assert_array_equal(got[name], w[name])
        for broken in (saved[:-8] + b"garbage!", saved[:300] + b"\x01" + saved[301:], saved[:-1]):
            with pytest.raises(Exception, match=r"fmi2DeSerializeFMUstate"):
                g.restore(broken)
        assert "not a serialised state of this FMU" in g.messages[-1].message


@pytest.mark.parametrize(
    ("name", "index", "value", "reason"),
    [
        ("w", 0, 1.5, "w must lie in [0, 1]"),
        ("w", 2, -0.1, "w must lie in [0, 1]"),
        ("joint_stiffness", 3, -100.0, "joint_stiffness must lie in [0.001, 1e+08]"),
        ("joint_weights", 1, 0.0, "joint_weights must lie in [1e-06, 1e+06]"),
        ("conflict_weights", 0, -1.0, "conflict_weights must lie in [1e-06, 1e+06]"),
        ("damping", 0, -0.01, "damping must lie in [0, 10]"),
        ("kp", 5, float("nan"), "kp must be >= 0 with kp * period <= 1"),
        ("compliance_cylinder", 7, -1e-4, "[0, 1] on the diagonal"),
        ("compliance_cylinder", 1, float("inf"), "[-1, 1] off it"),
    ],
)
def test_out_of_range_parameters_are_refused_and_change_nothing(
    cyl: Built, name: str, index: int, value: float, reason: str
) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.full(model.n, 1.0)
    with FmuController(cyl.fmu) as f, FmuController(cyl.fmu) as twin:
        good = np.array(model.default_parameters()[name], dtype=float)
        bad = good.copy()
        bad.flat[index] = value
        f.step(**x), twin.step(**x)
        with pytest.raises(ValueError, match=re.escape(reason)) as err:
            f.set_parameters({name: bad})
        assert "refused" in str(err.value) and "nothing was changed" in str(err.value)
        for _ in range(3):
            a, b = f.step(**x), twin.step(**x)
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])


def test_tunable_parameters_match_the_c_library_and_period_is_fixed(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.full(model.n, -0.7)
    c = cyl.c.controller()
    with FmuController(cyl.fmu) as f:
        for k in range(60):
            if k == 20:
                p = {"w": [1.0, 0.3, 0, 0, 0, 0], "kp": np.full(6, 2.0), "damping": [0.05]}
                p["joint_stiffness"] = np.linspace(500, 1500, model.n)
                p["compliance_cylinder"] = np.diag([1e-4] * 3 + [0] * 3)
                f.set_parameters(p)
                c.set_params(p)
            a, b = f.step(**x), c.step(**x)
            assert max(rel_diff(a[n], b[n]) for n in b) <= TOL
        with pytest.raises(ValueError, match="fixed parameter"):
            f.set_parameters({"period": [0.002]})
        with pytest.raises(KeyError, match="parameters: w, kp"):
            f.set_parameters({"gain": [1.0]})


def test_reset_terminate_and_reinstantiate_in_one_process(cyl: Built) -> None:
    model = cyl.model
    q0 = np.array(model.spec.robot.nominal_q)
    x = inputs_at(model)

    def run_steps(f: FmuController) -> list[dict[str, np.ndarray]]:
        outs = []
        for k in range(30):
            x["tau_ext"] = np.full(model.n, 0.2 * k)
            outs.append(f.step(**x))
        return outs

    with FmuController(cyl.fmu, {"w": np.full(6, 0.5)}) as f:
        first = run_steps(f)
        f.reset(q0, None)  # the parameters set survive the reset
        again = run_steps(f)
        other = FmuController(cyl.fmu)  # a second instance, interleaved
        other.step(**x)
    fresh = FmuController(cyl.fmu, {"w": np.full(6, 0.5)})
    third = run_steps(fresh)
    fresh.close()
    other.close()
    for outs in (again, third):
        for a, b in zip(first, outs, strict=True):
            for name in a:
                np.testing.assert_array_equal(a[name], b[name])


def test_step_rate_for_the_benchmark(cyl: Built) -> None:
    rate = step_rate(cyl.fmu, steps=500, repeat=1)
    assert rate["period"] == cyl.model.spec.control.period
    assert rate["steps_per_s"] > 0 and rate["real_time_factor"] == pytest.approx(
        rate["steps_per_s"] * rate["period"]
    )


def test_refused_init_is_an_fmu_error(cyl: Built) -> None:
    with FmuController(cyl.fmu) as f, pytest.raises(FmuError, match="cannot start"):
        f.reset(np.full(cyl.model.n, np.nan), None)


def test_batch_rows_equal_single_steps(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    with FmuController(cyl.fmu) as a, FmuController(cyl.fmu) as b:
        batch = a.batch(40)
        for k in range(40):
            x["tau_ext"] = np.full(model.n, 0.1 * k)
            for name, value in x.items():
                batch.inputs[name][k] = value
            status = batch.step(k)
            want = b.step(**x)
            assert status == int(want["status"])
            for name, value in want.items():
                if name != "status":
                    assert batch.shapes[name][0] * batch.shapes[name][1] == value.size
                    np.testing.assert_array_equal(batch.outputs[name][k], value.ravel(order="F"))
        with pytest.raises(IndexError):
            batch.step(40)
