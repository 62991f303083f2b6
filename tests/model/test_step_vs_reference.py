"""Every output of the step Function against the independent NumPy + Pinocchio reference."""

from __future__ import annotations

import numpy as np
import pytest

import itasc_spec
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, evaluate, random_state, ref_problem

OUTPUTS = ("qdot_d", "q_cmd_next", "chi_f", "closure_residual", "y", "ydot_d", "tau_y", "C_y")


@pytest.mark.parametrize("spec_path", [CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two_task"])
def test_step_matches_reference(spec_path) -> None:  # type: ignore[no-untyped-def]
    # eq. 8 itself: the joint limit handling is checked in test_limits_wired.py
    model = itasc_spec.load(spec_path, limits=False)
    problem = ref_problem(model)
    rng = np.random.default_rng(2026)
    iters = model.spec.solver.closure_iterations
    worst = dict.fromkeys(OUTPUTS, 0.0)
    for _ in range(60):
        inputs = random_state(model, problem, rng)
        got = evaluate(model, inputs)
        want = ref.reference_step(problem, inputs, closure_iterations=iters)
        for name in OUTPUTS:
            g = got[name].reshape(np.shape(want[name]))
            scale = max(1.0, float(np.abs(want[name]).max()))
            err = float(np.abs(g - want[name]).max()) / scale
            worst[name] = max(worst[name], err)
    # the closure residual is ~1e-16 in both: compare it absolutely
    assert all(v <= 1e-9 for v in worst.values()), worst


def test_two_task_spec_has_a_joint_output() -> None:
    model = itasc_spec.load(TWO_TASK_SPEC)
    assert model.n_tasks == 2
    assert any(r.joint is not None for r in model.rows)


@pytest.mark.parametrize("spec_path", [CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two_task"])
def test_weight_zero_is_eq9_and_weight_one_is_eq22(spec_path) -> None:  # type: ignore[no-untyped-def]
    model = itasc_spec.load(spec_path)
    problem = ref_problem(model)
    rng = np.random.default_rng(5)
    for _ in range(10):
        inputs = random_state(model, problem, rng)
        pos = evaluate(model, {**inputs, "w": np.zeros(model.m)})
        kp = inputs["kp"]
        eq9 = kp * (inputs["y_d"] - pos["y"].ravel()) + inputs["y_d_dot"]
        np.testing.assert_array_equal(pos["ydot_d"].ravel(), eq9)
        force = evaluate(model, {**inputs, "w": np.ones(model.m)})
        c_y = force["C_y"]
        eq22 = (
            kp * (c_y @ (inputs["tau_y_d"] - force["tau_y"].ravel())) + c_y @ inputs["tau_y_d_dot"]
        )
        np.testing.assert_allclose(force["ydot_d"].ravel(), eq22, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("spec_path", [CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two_task"])
def test_output_compliance_is_exactly_symmetric(spec_path) -> None:  # type: ignore[no-untyped-def]
    model = itasc_spec.load(spec_path)
    problem, rng = ref_problem(model), np.random.default_rng(11)
    for _ in range(20):
        c_y = evaluate(model, random_state(model, problem, rng))["C_y"]
        np.testing.assert_array_equal(c_y, c_y.T)


def test_a_run_time_compliance_acts_through_its_symmetric_part() -> None:
    """The spec demands a symmetric compliance; one set at run time that is not acts as
    (𝔆 + 𝔆ᵀ)/2 (its antisymmetric part does no work), and a symmetric one as itself."""
    model = itasc_spec.load(CYLINDER_SPEC)
    problem, rng = ref_problem(model), np.random.default_rng(12)
    inputs = random_state(model, problem, rng)
    key = "compliance_cylinder"
    skew = rng.normal(size=(6, 6)) * 1e-4
    skew -= skew.T
    plain = evaluate(model, inputs)
    tilted = evaluate(model, {**inputs, key: inputs[key] + skew})
    for name in OUTPUTS:
        np.testing.assert_allclose(tilted[name], plain[name], rtol=1e-12, atol=1e-15)
