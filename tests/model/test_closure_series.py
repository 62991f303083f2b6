"""The per-step closure's later Newton steps: sine and cosine by angle addition, not libm."""

from __future__ import annotations

import casadi as ca
import numpy as np

import itasc_spec
from itasc_spec.model.closure import SERIES_STEP, _advance, _small_angle, close_loop
from itasc_spec.spec.schema import PrimitiveType
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, ref_problem

ULP1 = np.spacing(1.0)


def test_small_angle_series_are_libm_to_rounding() -> None:
    """Exact to rounding up to 3e-3 rad (4e-9 rad: a later step at the velocity limits),
    within 2e-13 up to the limit SERIES_STEP."""
    d = ca.SX.sym("d")
    f = ca.Function("f", [d], list(_small_angle(d)))
    for grid, tol in (
        (np.linspace(-3e-3, 3e-3, 2001), 0.0),
        (np.linspace(-0.05, 0.05, 2001), 2e-13),
    ):
        for x in np.concatenate([grid, [1e-300, -4e-9, 0.0]]):
            c, s = (float(v) for v in f(x))
            assert abs(c - np.cos(x)) <= max(tol, ULP1), x
            assert abs(s - np.sin(x)) <= max(tol, np.spacing(abs(np.sin(x))) + 1e-300), x
    assert SERIES_STEP == 0.05


def _closure(model: itasc_spec.Model) -> tuple[ca.Function, list[str]]:
    q, guess = ca.SX.sym("q", model.n), ca.SX.sym("guess", 6)
    task = model.spec.loop_tasks[0]
    t_rob = model._task_pose(task, model.kinematics(q, task.o2))
    prims = [p.type for p in task.vkc]
    c = close_loop(prims, t_rob, guess, model.spec.solver.closure_iterations)
    trig = [t for t in c.trig if t is not None]
    outs = [c.chi, c.residual, ca.vertcat(*[t[0] for t in trig]), ca.vertcat(*[t[1] for t in trig])]
    return ca.Function("closure", [q, guess], outs), [p.value for p in prims]


def test_closure_trig_and_residual_are_those_of_chi_f() -> None:
    """At random configurations and warm starts from rounding to 0.3 rad off: the cosines and
    sines the closure carries are those of χ_f to rounding, and its residual is χ_f's own (the
    NumPy/Pinocchio reference at the returned χ_f), also when a later step was limited."""
    model = itasc_spec.load(CYLINDER_SPEC)
    problem = ref_problem(model)
    f, prims = _closure(model)
    rot = np.array([p.startswith("rot") for p in prims])
    q0 = np.array(model.spec.robot.nominal_q)
    chi0 = model.closed_chi(q0)
    rng = np.random.default_rng(5)
    limited = 0
    for spread in (1e-9, 1e-3, 3e-2, 0.1, 0.3):
        for _ in range(15):
            q = q0 + rng.uniform(-0.3, 0.3, model.n)
            exact = ref.solve_closure(problem, 0, q, chi0)
            guess = exact + rng.uniform(-spread, spread, 6)
            chi, residual, cos, sin = (np.asarray(v).ravel() for v in f(q, guess))
            atol = 8 * ULP1 if spread <= 3e-2 else 1e-12  # a later step beyond 3e-3 rad: 2e-13
            np.testing.assert_allclose(cos, np.cos(chi[rot]), rtol=0, atol=atol)
            np.testing.assert_allclose(sin, np.sin(chi[rot]), rtol=0, atol=atol)
            t_rob = ref.task_T_rob(problem, 0, q)
            want = ref.closure_residual(problem.tasks[0].primitives, chi, t_rob)
            assert abs(residual[0] - want) <= 1e-12 + 1e-9 * want, (spread, residual, want)
            if spread <= 3e-2:
                assert residual[0] <= 1e-10, (spread, residual)
            limited += residual[0] > 1e-6
    assert limited > 0  # some warm starts 0.3 rad off are limited, and their residual says so


def test_a_later_step_is_limited_and_a_non_finite_one_stays_non_finite() -> None:
    prims = [PrimitiveType.ROT_Z]
    chi, step = ca.SX.sym("chi"), ca.SX.sym("step")
    new_chi, trig = _advance(prims, chi, [(ca.cos(chi), ca.sin(chi))], step)
    f = ca.Function("f", [chi, step], [new_chi, *trig[0]])  # type: ignore[misc]
    x = 0.7
    for d in (0.0, -0.0, 1e-3, -0.05, 0.05):
        moved, c, s = (float(v) for v in f(x, d))
        assert moved == x + d  # within the limit: the step itself
        tol = 4 * ULP1 if abs(d) <= 3e-3 else 2e-13
        assert abs(c - np.cos(x + d)) <= tol and abs(s - np.sin(x + d)) <= tol
    for d in (0.3, -7.0, 1e300):
        moved, c, s = (float(v) for v in f(x, d))
        if abs(d) < 1e3:  # limited (a step beyond 2^52 times the limit rounds to no move)
            assert abs(abs(moved - x) - SERIES_STEP) <= 1e-15
        assert abs(moved - x) <= SERIES_STEP + 1e-15  # and the trig is that of the χ reached
        assert abs(c - np.cos(moved)) <= 1e-12 and abs(s - np.sin(moved)) <= 1e-12
    for d in (np.nan, np.inf, -np.inf):
        assert all(np.isnan(float(v)) for v in f(x, d)), d
