"""Eqs. 26-28: the static stiffness and free-space damping that `inspect` reports."""

from __future__ import annotations

import numpy as np

import itasc_spec
from itasc_spec.model.analysis import analyse_rows
from itasc_spec.spec.schema import Mode
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, evaluate, ref_problem


def test_static_displacement_per_unit_force_is_the_reported_stiffness() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    problem = ref_problem(model)
    base = model.default_inputs()
    q = base["q"]
    _, j_r = ref.robot_pose_jacobian(problem, q)
    j_vkc = ref.vkc_jacobian(problem.tasks[0].primitives, base["chi_f_guess"][:6])
    c_y = evaluate(model, base)["C_y"]
    table = analyse_rows(model.rows, c_y, base["w"], base["kp"])
    checked = 0
    for row, info in zip(model.rows, table, strict=True):
        if row.mode is not Mode.IMPEDANCE:
            continue
        force = 3.0  # generalised force the environment exerts on the robot along this output
        # a wrench at o2 whose only feature-space component is `force` on this coordinate:
        # tau_y = −J_vkcᵀ w_ext = −force·e_i  ⇒  w_ext = J_vkc⁻ᵀ e_i force
        e = np.zeros(6)
        e[list(model.spec.tasks[0].coords).index(row.coord)] = force
        w_ext = np.linalg.solve(j_vkc.T, e)
        inputs = {**base, "tau_ext": j_r.T @ w_ext}
        out = evaluate(model, inputs)
        np.testing.assert_allclose(out["tau_y"].ravel()[row.index], -force, rtol=1e-9)
        # eq. 25 is affine in y_d with slope (1 − w) kp: find the static equilibrium setpoints
        ydot = out["ydot_d"].ravel()
        w, kp = inputs["w"], inputs["kp"]
        y_d = inputs["y_d"] - ydot / ((1 - w) * kp)
        still = evaluate(model, {**inputs, "y_d": y_d})
        np.testing.assert_allclose(still["ydot_d"].ravel(), 0.0, atol=1e-12)
        np.testing.assert_allclose(still["qdot_d"].ravel(), 0.0, atol=1e-12)
        displacement = still["y"].ravel()[row.index] - y_d[row.index]
        np.testing.assert_allclose(force / displacement, info.stiffness, rtol=1e-9)
        checked += 1
    assert checked == 2


def test_force_output_damping_is_eq28() -> None:
    model = itasc_spec.load(CYLINDER_SPEC, modes={"h": "force", "theta": "force"})
    base = model.default_inputs()
    c_y = evaluate(model, base)["C_y"]
    table = analyse_rows(model.rows, c_y, base["w"], base["kp"])
    for info in table[:2]:
        assert info.row.mode is Mode.FORCE and info.stiffness == 0.0
        np.testing.assert_allclose(
            info.damping, 1.0 / (info.kp * c_y[info.row.index, info.row.index])
        )
        # a constant external force F on the output alone gives ẏ = K_p 𝔆_y,ii F (eq. 22, τ_d = 0)
    for info in table[2:]:
        assert info.row.mode is Mode.POSITION and info.stiffness == np.inf
