"""SNS on eq. 8 (model/sns.py): today's solution bit for bit when no bound is active; otherwise
against the LP-then-QP reference (reference/limits_qp.py), and its properties: never a
bound violated, the task scaled along ẏ* (not distorted), absurd inputs safe."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import itasc_spec
from itasc_spec.model.sns import null_space_joints, sns_joint_velocity
from itasc_spec.spec.schema import DEFAULT_MOTION_RATIO
from reference import limits_qp as ref
from sampling.limit_cases import Case, Problems
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, random_state, ref_problem

SPECS = [CYLINDER_SPEC, TWO_TASK_SPEC]
IDS = ["cylinder", "two_task"]
DBL_MAX = 1.7976931348623157e308
MOTION_RATIO = DEFAULT_MOTION_RATIO  # the spec's default κ, which Problems' SNS is built with


def problems(spec_path, accel: float = math.inf) -> Problems:  # type: ignore[no-untyped-def]
    model = itasc_spec.load(spec_path)
    return Problems(model, ref_problem(model), accel)


def direction_error(case: Case, qdot: np.ndarray, s: float) -> float:
    """|A q̇ − s ẏ*|₁ / (s |ẏ*|₁), ẏ* = A q̇⁰ the task velocity eq. 8 achieves."""
    target = case.a @ case.eq8()
    return float(np.abs(case.a @ qdot - s * target).sum() / (s * np.abs(target).sum()))


@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
def test_inactive_bounds_give_todays_solution_bit_for_bit(spec_path) -> None:  # type: ignore[no-untyped-def]
    """The step's own A and ẏ_d° (one Function with SNS on them), at the reference states:
    with bounds that q̇⁰ is inside of (huge, the URDF's velocity limits where q̇⁰ is within them,
    and boxes that q̇⁰ touches exactly), q̇ is today's q̇_d in every bit, s = 1, no joint
    saturated (today's: the step with ``solver.limits: off``; the wired step in
    test_limits_wired.py)."""
    model = itasc_spec.load(spec_path, limits=False)
    problem = ref_problem(model)
    syms, expr = model._symbols, model._expressions
    lb, ub = ca.SX.sym("lb", model.n), ca.SX.sym("ub", model.n)
    a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])
    res = sns_joint_velocity(
        expr["A"], expr["ydot_d"], syms["joint_weights"], syms["conflict_weights"],
        syms["damping"], lb, ub, null_space_joints(a0),
    )  # fmt: skip
    ins = [syms[x.name] for x in model.inputs]
    f = ca.Function("limited", [*ins, lb, ub], [res.qdot, res.scale, res.saturation])
    step = model.step_function()
    vel = np.array([j.velocity for j in model.spec.robot.joints])
    rng = np.random.default_rng(2026)
    for k in range(60):
        inputs = random_state(model, problem, rng)
        if k == 0:
            inputs = model.default_inputs()  # at rest: q̇⁰ = 0, signed zeros included
        elif k < 20:
            inputs["y_d"] = inputs["y_d"] * 0.01  # q̇⁰ mostly within the velocity limits
        today = np.asarray(step(**inputs)["qdot_d"]).ravel()
        args = [inputs[x.name] for x in model.inputs]
        edge = np.abs(today)
        boxes = [
            (np.full(model.n, -1e300), np.full(model.n, 1e300)),
            (-edge, edge),  # every joint on a bound
            (-edge * (1 + 1e-9), edge * (1 + 1e-9)),
        ]
        if np.all(edge <= vel):
            boxes.append((-vel, vel))
        for box_lb, box_ub in boxes:
            q, s, sat = (np.asarray(v).ravel() for v in f(*args, box_lb, box_ub))
            assert q.tobytes() == today.tobytes()
            assert s[0] == 1.0 and not sat.any()


@pytest.mark.parametrize("accel", [math.inf, 50.0], ids=["velocity+position", "acceleration"])
@pytest.mark.parametrize("damping", [0.0, None], ids=["undamped", "spec-damping"])
@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
def test_scaling_against_the_lp_and_qp(spec_path, damping, accel: float) -> None:  # type: ignore[no-untyped-def]
    """s_SNS / s_opt, s_opt the LP's largest s with A q̇ = s ẏ in the box, never a bound
    violated. SNS scales ẏ* = A q̇⁰ (= ẏ_d° when λ = 0); with one degree of redundancy left it
    is the LP's optimum, and q̇ the QP's (least W_q-norm at that s), both held to the motion
    cap κ (``ref.capped``: the rule is part of the problem, docs/math.md "A blocked task").
    The issue's comparison with ẏ = ẏ_d° under damping (SNS is not the optimum there:
    ẏ* ≠ ẏ_d°) is in
    ``benchmarks/limits_soak.py``; here it is checked for λ = 0, where the two agree."""
    p = problems(spec_path, accel)
    rng = np.random.default_rng(17)
    ratios, q_err, qp_failed, infeasible, capped = [], [], 0, 0, 0
    for _ in range(45):
        case = p.case(rng, damping)
        qdot, s, _ = p.solve(case)
        assert np.all(qdot >= case.lb) and np.all(qdot <= case.ub)
        target = case.ydot if case.damping == 0.0 else case.a @ case.eq8()
        opt = ref.capped(case.a, target, case.joint_weights, case.lb, case.ub, MOTION_RATIO)
        if opt is None:  # no q̇ in the box keeps A q̇ ∥ ẏ (a joint must brake, the others
            infeasible += 1  # cannot make up for it within their acceleration)
            assert s == 0.0
            continue
        capped += opt.capped
        ratios.append(s / opt.s if opt.s > 0 else (1.0 if s == 0 else math.inf))
        if abs(s - opt.s) <= 1e-6 * max(opt.s, 1e-3):
            if np.all(np.isfinite(opt.qdot)):
                q_err.append(float(np.abs(qdot - opt.qdot).max()))
            else:
                qp_failed += 1
    r = np.array(ratios)
    summary = (
        f"min={r.min():.6f} p1={np.quantile(r, 0.01):.6f} median={np.median(r):.6f} "
        f"max={r.max():.6f} share>=0.95={np.mean(r >= 0.95):.4f} qp_failed={qp_failed} "
        f"infeasible={infeasible} capped={capped}"
    )
    print(summary)  # shown with pytest -s
    assert len(ratios) >= 30, summary
    assert np.mean(r >= 0.95) >= 0.99, summary  # the requirement
    assert r.min() >= 0.999 and r.max() <= 1.001, summary  # one degree of redundancy: optimal
    assert qp_failed <= 0.05 * r.size, summary
    assert np.median(q_err) <= 1e-6, (summary, np.quantile(q_err, [0.5, 0.9, 1]))


@pytest.mark.parametrize("accel", [math.inf, 50.0], ids=["velocity+position", "acceleration"])
@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
def test_the_task_is_scaled_not_distorted(spec_path, accel: float) -> None:  # type: ignore[no-untyped-def]
    """When the task is scaled (0 < s < 1): A q̇ = s ẏ* to 1e-9 (ẏ* = A q̇⁰; with λ = 0 that is
    ẏ_d° itself), the saturation mask names joints at their bounds, and only those."""
    p = problems(spec_path, accel)
    rng = np.random.default_rng(23)
    scaled = 0
    for k in range(70):
        case = p.case(rng, 0.0 if k % 2 else None)
        qdot, s, sat = p.solve(case)
        assert 0.0 <= s <= 1.0
        if 0 < s < 1:
            scaled += 1
            assert direction_error(case, qdot, s) <= 1e-9
            if case.damping == 0.0:
                err = np.abs(case.a @ qdot - s * case.ydot).sum() / (s * np.abs(case.ydot).sum())
                assert err <= 1e-9
            width = np.minimum(case.ub - case.lb, 1e6)
            at_ub = qdot >= case.ub - 1e-9 * width
            at_lb = qdot <= case.lb + 1e-9 * width
            np.testing.assert_array_equal(sat, np.where(at_ub, 1.0, np.where(at_lb, -1.0, 0.0)))
            assert np.any(sat != 0)  # something limits s
    assert scaled >= 40


def test_saturation_starts_continuously() -> None:
    """Bringing one joint's bound down through q̇⁰_j: at the bound q̇ is q̇⁰, just below it q̇
    moves away from q̇⁰ in proportion to the overshoot (no jump where the bound becomes
    active), and further down it changes with the bound, not in steps."""
    p = problems(CYLINDER_SPEC)
    for seed in range(4):
        case = p.case(np.random.default_rng(seed), 0.0)
        case.ydot = case.ydot / np.abs(case.eq8()).max() * 0.5  # q̇⁰ well inside ±vel
        q0 = case.eq8()
        case.lb, case.ub = np.full(p.n, -10.0), np.full(p.n, 10.0)
        j = int(np.argmax(np.abs(q0)))

        def at(bound: float, case: Case = case, j: int = j, q0: np.ndarray = q0) -> np.ndarray:
            if q0[j] > 0:
                case.ub[j] = bound
            else:
                case.lb[j] = -bound
            return p.solve(case)[0]

        edge = abs(q0[j])
        np.testing.assert_allclose(at(edge), q0, rtol=0, atol=1e-12)
        shrink = (1e-4, 1e-6, 1e-8)
        gains = [np.abs(at(edge * (1 - eps)) - q0).max() / (eps * edge) for eps in shrink]
        assert max(gains) <= 1.05 * min(gains) + 1e-3  # linear in the overshoot: no jump
        path = np.array([at(b) for b in np.linspace(edge, 0.8 * edge, 101)])
        steps = np.abs(np.diff(path, axis=0)).max(axis=1)
        assert steps.max() <= 3 * np.median(steps) + 1e-12  # no step larger than the rest


@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
def test_seeded_property_loop(spec_path) -> None:  # type: ignore[no-untyped-def]
    """Thousands of random problems (the 100,000 of the issue: ``make limits-soak``): boxes of
    every kind (around 0, excluding 0, collapsed to a point, unbounded), task velocities from
    1e-6 to 1e300, NaN and inf in ẏ or A: q̇ always finite and inside [lb, ub], s ∈ [0, 1],
    the direction kept whenever 0 < s < 1."""
    p = problems(spec_path)
    rng = np.random.default_rng(99)
    pool = [p.case(rng) for _ in range(20)]
    batch = 4000
    m, n = p.m, p.n
    cases = []
    for k in range(batch):
        base = pool[k % len(pool)]
        y = base.ydot * 10 ** rng.uniform(-6, 3)
        a = base.a.copy()
        kind = k % 10
        if kind == 0:
            y = y * 1e297  # up to 1e300
        elif kind == 1:
            y[rng.integers(m)] = rng.choice([np.nan, np.inf, -np.inf])
        elif kind == 2:
            a[rng.integers(m), rng.integers(n)] = np.nan
        centre = rng.uniform(-1, 1, n) * rng.choice([0.0, 0.5, 3.0])
        half = rng.uniform(0, 2, n) * rng.choice([1.0, 0.01, 0.0], n, p=[0.8, 0.15, 0.05])
        free = rng.random(n) < 0.05
        lb = np.where(free, -DBL_MAX, centre - half)
        ub = np.where(free, DBL_MAX, centre + half)
        cases.append(Case(a, y, base.joint_weights, base.conflict_weights, base.damping, lb, ub))
    args = [
        np.hstack([np.reshape(c.args()[i], (-1, n) if i == 0 else (-1, 1)) for c in cases])
        for i in range(7)
    ]
    q, s, _ = (np.asarray(v) for v in p.sns.map(batch)(*args))
    lb, ub = args[5], args[6]
    # a q̇⁰ that is not finite (NaN/Inf in A or ẏ, an overflow) is passed on as it is, for the
    # step's status to hold (NONFINITE_RESULT); every other result is finite and in the box
    with np.errstate(all="ignore"):
        today = np.stack([c.eq8() for c in cases], axis=1)
    passed_on = ~np.all(np.isfinite(q), axis=0)
    not_finite = ~np.all(np.isfinite(today), axis=0) | (np.abs(today).max(0) > 1e300)
    assert np.all(not_finite[passed_on]) and np.all(s[0, passed_on] == 1.0)
    assert passed_on.sum() >= batch // 10  # the NaN/Inf kinds
    kept = np.flatnonzero(~passed_on)
    assert np.all(q[:, kept] >= lb[:, kept]) and np.all(q[:, kept] <= ub[:, kept])
    assert np.all((s >= 0) & (s <= 1))
    scaled = 0
    for k in kept:
        case = cases[k]
        if k % 10 in (0, 1, 2) or not 0 < s[0, k] < 1:
            continue
        scaled += 1
        target = case.a @ case.eq8()
        err = np.abs(case.a @ q[:, k] - s[0, k] * target).sum()
        rounding = 1e-12 * (np.abs(case.a) @ np.abs(q[:, k])).sum()  # tiny task velocities
        assert err <= 1e-9 * s[0, k] * np.abs(target).sum() + rounding, k
    assert scaled >= batch // 8


@pytest.mark.parametrize(("m", "rows"), [(7, None), (8, None), (3, [0, 1, 2])])
def test_other_redundancy_degrees(m: int, rows: list[int] | None) -> None:
    """No redundancy (m = n: uniform scaling only), conflicting rows (m > n: A has no full row
    rank, the damped solution is scaled), and several degrees (SNS iterations, then the exact
    last stage): never a bound violated, the direction kept."""
    model = itasc_spec.load(CYLINDER_SPEC)
    n = model.n
    rng = np.random.default_rng(m)
    a_sym = ca.SX.sym("A", m, n)
    y, wq, wy = ca.SX.sym("ydot", m), ca.SX.sym("wq", n), ca.SX.sym("wy", m)
    lam, lb, ub = ca.SX.sym("damping"), ca.SX.sym("lb", n), ca.SX.sym("ub", n)
    base = rng.normal(size=(m, n)) if rows is None else None
    if base is None:
        a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])[rows]
        null = null_space_joints(a0)
    else:
        null = null_space_joints(base)
    res = sns_joint_velocity(a_sym, y, wq, wy, lam, lb, ub, null)
    f = ca.Function("sns", [a_sym, y, wq, wy, lam, lb, ub], [res.qdot, res.scale])
    p = problems(CYLINDER_SPEC) if rows is not None else None
    lp_ratio = []
    for _ in range(100):
        if p is not None:
            c = p.case(rng, 0.0)
            a, ydot = c.a[rows], c.ydot[rows]
        else:
            a = base + 0.1 * rng.normal(size=(m, n))
            ydot = rng.normal(size=m) * 10
        lo, hi = -rng.uniform(0.2, 2, n), rng.uniform(0.2, 2, n)
        damping = 0.01 if m > n else 0.0
        case = Case(a, ydot, np.ones(n), np.ones(m), damping, lo, hi)
        q, s = (np.asarray(v).ravel() for v in f(*case.args()))
        assert np.all(q >= lo) and np.all(q <= hi)
        if 0 < s[0] < 1:
            assert direction_error(case, q, s[0]) <= 1e-9
        if m < n:
            s_opt = ref.max_scaling(a, ydot, lo, hi)
            assert s_opt is not None
            lp_ratio.append(s[0] / s_opt if s_opt > 0 else 1.0)
    if lp_ratio:
        # several degrees: SNS proper, not always the optimum (99.2 % ≥ 0.95 over 600 cases in
        # benchmarks/limits_soak.py); a loose check on 100
        assert np.mean(np.array(lp_ratio) >= 0.95) >= 0.94, np.quantile(lp_ratio, [0, 0.01, 0.05])


def test_null_space_joints_avoid_joints_the_task_fixes() -> None:
    """The LWR's elbow (joint 4) does not move in a 6-D task's null space; a joint output's
    joint (the two-task spec's lwr_joint_3) neither."""
    for spec_path, fixed in ((CYLINDER_SPEC, 3), (TWO_TASK_SPEC, 2)):
        model = itasc_spec.load(spec_path)
        a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])
        joints = null_space_joints(a0)
        kernel = np.linalg.svd(a0)[2][-1]
        assert len(joints) == 2 and fixed not in joints
        assert abs(kernel[fixed]) < 1e-9
        assert all(abs(kernel[j]) >= np.sort(np.abs(kernel))[-2] for j in joints)
    assert null_space_joints(np.eye(3)) == ()
