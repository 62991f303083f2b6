"""J_vkc (J_f = −J_vkc) against central finite differences of the VKC pose; loop closure."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import itasc_spec
from itasc_spec.model.vkc import vkc_pose_and_jacobian
from itasc_spec.spec.schema import PrimitiveType
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, ref_problem

CYLINDER = [PrimitiveType(t) for t in ("trans_z", "rot_z", "trans_y", "rot_x", "rot_y", "rot_z")]


def _body_twist_fd(pose_fn, chi: np.ndarray, h: float = 1e-6) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Columns vee(T⁻¹ ∂T/∂χ_i) by central differences: the twist of o2 in o2."""
    t = pose_fn(chi)
    cols = []
    for i in range(chi.size):
        d = np.zeros_like(chi)
        d[i] = h
        dt = (pose_fn(chi + d) - pose_fn(chi - d)) / (2 * h)
        m = np.linalg.inv(t) @ dt
        cols.append(np.r_[m[:3, 3], m[2, 1], m[0, 2], m[1, 0]])
    return np.array(cols).T


def _fns(prims: list[PrimitiveType]):  # type: ignore[no-untyped-def]
    chi = ca.SX.sym("chi", len(prims))
    pose, jac = vkc_pose_and_jacobian(prims, chi)
    f = ca.Function("vkc", [chi], [pose, jac])
    return (lambda c: np.asarray(f(c)[0])), (lambda c: np.asarray(f(c)[1]))


@pytest.mark.parametrize(
    "prims",
    [[p] for p in PrimitiveType]
    + [
        CYLINDER,
        [PrimitiveType(t) for t in ("rot_y", "trans_x", "rot_x", "trans_z", "rot_z", "trans_y")],
    ],
    ids=[p.value for p in PrimitiveType] + ["cylinder", "mixed"],
)
def test_jacobian_matches_finite_differences(prims: list[PrimitiveType]) -> None:
    pose, jac = _fns(prims)
    rng = np.random.default_rng(3)
    for _ in range(20):
        chi = rng.uniform(-1.5, 1.5, len(prims))
        np.testing.assert_allclose(jac(chi), _body_twist_fd(pose, chi), atol=1e-8, rtol=0)


@pytest.mark.parametrize("spec_path", [CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two_task"])
def test_loop_closure_from_nearby_warm_starts(spec_path) -> None:  # type: ignore[no-untyped-def]
    model = itasc_spec.load(spec_path)
    problem = ref_problem(model)
    f = model.step_function()
    base = model.default_inputs()
    q0 = np.array(model.spec.robot.nominal_q)
    chi0 = model.closed_chi(q0)
    rng = np.random.default_rng(11)
    rot = np.array([p.type.is_rotation for t in model.spec.tasks for p in t.vkc])
    worst = 0.0
    for _ in range(50):
        q = q0 + rng.uniform(-0.3, 0.3, model.n)
        exact = np.concatenate(
            [
                ref.solve_closure(problem, t, q, chi0[6 * t : 6 * t + 6])
                for t in range(model.n_tasks)
            ]
        )
        offset = np.where(rot, rng.uniform(-0.1, 0.1, rot.size), rng.uniform(-0.05, 0.05, rot.size))
        out = f(**{**base, "q": q, "q_cmd": q, "chi_f_guess": exact + offset})
        # one step: far inside the closure tolerance (1e-6), so taken; the next step, warm
        # started from it as a controller runs, at rounding (the spec's iterations: 3 or 4)
        assert float(np.max(np.asarray(out["closure_residual"]))) <= 1e-8
        out = f(**{**base, "q": q, "q_cmd": q, "chi_f_guess": out["chi_f"]})
        worst = max(worst, float(np.max(np.asarray(out["closure_residual"]))))
        np.testing.assert_allclose(np.asarray(out["chi_f"]).ravel(), exact, atol=1e-11, rtol=0)
    assert worst <= 1e-12, worst
