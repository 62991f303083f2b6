"""The joint limit handling wired into the step (issue 11, items 3 and 6).

- With every bound inactive the step's q̇_d is today's (``solver.limits: off``) in every bit, at
  the reference states of test_step_vs_reference.py; the other outputs always are.
- ``solver.limits: off`` is today's controller: s = 1, no joint saturated, q̇_d of eq. 8.
- Properties of the wired step in a closed loop (a robot that follows q_cmd) with random and
  absurd set-points (y_d = 1e300, NaN on one step), with and without acceleration limits, driven
  through the CasADi controller: every taken step has |q̇_d,i| within its velocity limit and
  inside the bounds the NumPy reference (reference/limits_qp.py) computes for its q_cmd and
  previous q̇_d, q_cmd within its position limits less the margin, and A q̇_d = s ẏ* (ẏ* = A q̇⁰,
  q̇⁰ the limits-off step at the same inputs) within 1e-9 where the task is scaled; a held step
  leaves the command at rest (the next step accelerates from 0).

The same properties of the C library, under ASan/UBSan: tests/backends/test_hostile_inputs.py;
100,000 per spec: ``make limits-soak``.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.casadi.controller import CasadiController
from itasc_spec.model import Model
from itasc_spec.model.limits import joint_limits
from itasc_spec.model.status import HOLDS, Status
from reference import limits_qp as lq
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, random_state, ref_problem

SPECS = [CYLINDER_SPEC, TWO_TASK_SPEC]
IDS = ["cylinder", "two_task"]
LIMITED = ("qdot_d", "q_cmd_next", "task_scale", "saturation")


def bits(x: np.ndarray) -> bytes:
    return np.ascontiguousarray(x, dtype=float).tobytes()


@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
def test_inactive_bounds_give_todays_step_bit_for_bit(spec_path: Path) -> None:
    on, off = itasc_spec.load(spec_path), itasc_spec.load(spec_path, limits=False)
    assert on.spec.solver.limits and not off.spec.solver.limits
    problem = ref_problem(on)
    rng = np.random.default_rng(2026)  # test_step_vs_reference.py's states
    inactive = active = 0
    for k in range(60):
        inputs = random_state(on, problem, rng)
        if k % 2:  # the set-point near the outputs: q̇⁰ well inside every bound
            y = off.step(**inputs)["y"]
            inputs["y_d"] = y + 1e-4 * rng.uniform(-1, 1, on.m)
            inputs["tau_y_d"] = off.step(**inputs)["tau_y"]
        got, want = on.step(**inputs), off.step(**inputs)
        for name, value in want.items():
            if name not in LIMITED:
                assert bits(got[name]) == bits(value), name
        assert want["task_scale"] == 1.0 and not want["saturation"].any()
        if got["task_scale"] == 1.0 and not got["saturation"].any():
            inactive += 1
            assert bits(got["qdot_d"]) == bits(want["qdot_d"])
            assert bits(got["q_cmd_next"]) == bits(want["q_cmd_next"])
        else:
            active += 1
            assert k % 2 == 0, k  # only where the set-point is far
    assert inactive >= 30 and active >= 10, (inactive, active)


def limited_spec(tmp_path: Path, spec_path: Path, extra: str) -> Path:
    """``spec_path`` with ``extra`` lines added to its robot (margins, acceleration limits); its
    own ``position_margins`` line dropped if ``extra`` gives one."""
    text = spec_path.read_text(encoding="utf-8")
    if "position_margins:" in extra:
        lines = text.splitlines(keepends=True)
        text = "".join(ln for ln in lines if not ln.startswith("  position_margins:"))
    anchor = "  nominal_q:"
    assert anchor in text
    path = tmp_path / spec_path.name
    path.write_text(text.replace(anchor, extra + anchor, 1), encoding="utf-8")
    return path


def run_properties(model: Model, steps: int, seed: int) -> dict[str, int]:
    """The closed loop of the module doc; counts of what happened."""
    spec = model.spec
    off = Model(replace(spec, solver=replace(spec.solver, limits=False)))  # today's step
    c = CasadiController.of(model)
    lim = joint_limits(model.spec.robot)
    lower, upper, vel, acc, margin = map(
        np.array, (lim.lower, lim.upper, lim.velocity, lim.acceleration, lim.margin)
    )
    period = float(model.spec.control.period)
    rng = np.random.default_rng(seed)
    q = np.array(model.spec.robot.nominal_q)
    out = c.reset(q)
    y0 = out["y"].copy()
    prev = np.zeros(model.n)
    counts = {"taken": 0, "held": 0, "scaled": 0, "saturated": 0, "checked": 0}
    y_d = y0.copy()
    for k in range(steps):
        kind = k % 50
        if kind == 0:  # a new set-point: near, far, absurdly far (1e3: beyond the plausible
            # set-points, held as IMPLAUSIBLE_SETPOINT since issue 12)
            y_d = y0 + rng.uniform(-1, 1, model.m) * rng.choice([0.01, 0.3, 1.0, 3.0, 1e3])
        given = y_d.copy()
        if kind == 17:
            given = np.full(model.m, 1e300)
        elif kind == 33:
            given[rng.integers(model.m)] = np.nan
        q_cmd, chi = c.q_cmd, c.chi_f
        lb, ub = lq.joint_velocity_bounds(lower, upper, vel, acc, margin, q_cmd, prev, period)
        out = c.step(q, np.zeros(model.n), given)
        status = Status(int(out["status"]))
        if status & HOLDS:
            counts["held"] += 1
            prev = np.zeros(model.n)  # the held command stands still
            assert not out["qdot_d"].any()
            continue
        counts["taken"] += 1
        qd, s = out["qdot_d"], float(out["task_scale"][0])
        tol = 1e-12 * np.maximum(1.0, np.abs(ub))
        assert np.all(np.abs(qd) <= vel), (k, qd)
        assert np.all(qd >= lb - tol) and np.all(qd <= ub + tol), (k, qd, lb, ub)
        q_next = out["q_cmd_next"]
        assert np.all(q_next >= lower + margin) and np.all(q_next <= upper - margin), k
        assert (Status.TASK_SCALED in status) == (s < 1.0)
        assert (Status.SATURATED in status) == bool(out["saturation"].any())
        counts["scaled"] += s < 1.0
        counts["saturated"] += bool(out["saturation"].any())
        if 0.0 < s < 1.0:  # the direction: A q̇_d = s A q̇⁰
            inputs = {
                "q": q, "q_cmd": q_cmd, "tau_ext": np.zeros(model.n), "chi_f_guess": chi,
                "qdot_d_prev": prev, "y_d": given, "y_d_dot": np.zeros(model.m),
                "tau_y_d": np.zeros(model.m), "tau_y_d_dot": np.zeros(model.m),
            }  # fmt: skip
            today = off.step(**inputs)
            a = today["A"]
            target = a @ today["qdot_d"]
            err = np.abs(a @ qd - s * target).sum()
            weights = np.asarray(model.spec.solver.joint_weights)
            floor = (
                1e-13
                * np.sqrt(model.m * np.sum(a**2 / weights))
                * np.linalg.norm(np.sqrt(weights) * qd)
            )
            assert max(err - floor, 0.0) <= 1e-9 * s * np.abs(target).sum(), (k, err, s)
            counts["checked"] += 1
        prev = qd
        q = q_next  # the robot follows its command
    return counts


@pytest.mark.parametrize("spec_path", SPECS, ids=IDS)
@pytest.mark.parametrize(
    "extra", ["  position_margins: 0\n", "  position_margins: 0.05\n  acceleration_limits: 20\n"]
)
def test_every_taken_step_is_within_the_limits(tmp_path: Path, spec_path: Path, extra: str) -> None:
    model = itasc_spec.load(limited_spec(tmp_path, spec_path, extra))
    counts = run_properties(model, 600, seed=len(extra) + len(spec_path.name))
    assert counts["held"] >= 10 and counts["scaled"] >= 100 and counts["checked"] >= 100, counts


def test_a_held_step_leaves_the_command_at_rest(tmp_path: Path) -> None:
    """With an acceleration limit: a hold mid-motion, then the command accelerates from 0
    (q̇_d,prev is 0 after the hold, as the held q_cmd stood still), not from the old velocity."""
    path = limited_spec(tmp_path, CYLINDER_SPEC, "  acceleration_limits: 5\n")
    model = itasc_spec.load(path)
    c = CasadiController.of(model)
    q = np.array(model.spec.robot.nominal_q)
    y_d = c.reset(q)["y"] + np.array([0.0, 0.5, 0.0, 0.0, 0.0, 0.0])
    for _ in range(300):  # accelerate the task towards a far θ
        out = c.step(q, np.zeros(model.n), y_d)
        q = out["q_cmd_next"]
    moving = out["qdot_d"].copy()
    assert np.abs(moving).max() > 0.5
    bad = q.copy()
    bad[0] = np.nan
    held = c.step(bad, np.zeros(model.n), y_d)
    assert int(held["status"]) & Status.NONFINITE_INPUT and not held["qdot_d"].any()
    after = c.step(q, np.zeros(model.n), y_d)
    step = 5.0 * model.spec.control.period
    assert np.all(np.abs(after["qdot_d"]) <= step * (1 + 1e-12)), after["qdot_d"]


def _trapezoid(u: float, duration: float) -> tuple[float, float]:
    """The share of a move done at time u and its rate [1/s]: a trapezoidal velocity profile
    accelerating and decelerating for a quarter of ``duration`` each (the scenarios' moves)."""
    ta = 0.25 * duration
    top = 1.0 / (duration - ta)
    if u <= 0.0 or u >= duration:
        return (0.0 if u <= 0.0 else 1.0), 0.0
    if u < ta:
        return 0.5 * top * u * u / ta, top * u / ta
    if u > duration - ta:
        v = duration - u
        return 1.0 - 0.5 * top * v * v / ta, top * v / ta
    return 0.5 * top * ta + top * (u - ta), top


def test_a_move_too_fast_for_the_joints_keeps_the_tool_on_its_path() -> None:
    """Experiment 7's moves (θ to 2 rad in 0.2 s, then by 1 rad in 0.5 s: ten times exp. 4's
    speed) on a robot that follows q_cmd exactly: the task is slowed down (θ lags its
    set-point), h and r stay on the circle within 1 mm, no joint is commanded beyond its
    velocity limit, and θ arrives. (In the MuJoCo loop, specs/experiments/exp7.yaml, the joint
    impedance's lag adds to it.)"""
    model = itasc_spec.load(CYLINDER_SPEC, {"cyl.h": "position", "cyl.theta": "position"})
    f = model.step_function()
    state = model.default_inputs()
    names = [r.name for r in model.rows]
    h, r, th = names.index("h"), names.index("r"), names.index("theta")
    y0 = state["y_d"].copy()
    vel = np.array([j.velocity for j in model.spec.robot.joints])
    path, lag, scaled = 0.0, 0.0, 0
    for k in range(2800):
        first, rate1 = _trapezoid(k * 1e-3, 0.2)
        second, rate2 = _trapezoid(k * 1e-3 - 1.0, 0.5)
        state["y_d"], state["y_d_dot"] = y0.copy(), np.zeros(model.m)
        state["y_d"][th] = y0[th] + first * (2.0 - y0[th]) - second
        state["y_d_dot"][th] = rate1 * (2.0 - y0[th]) - rate2
        out = {name: np.asarray(v).ravel() for name, v in f(**state).items()}
        assert np.all(np.abs(out["qdot_d"]) <= vel * (1 + 1e-12))
        y = out["y"]
        path = max(path, abs(y[h] - y0[h]), abs(y[r] - y0[r]))
        lag = max(lag, abs(y[th] - state["y_d"][th]))
        scaled += bool(out["task_scale"][0] < 1.0)
        q = out["q_cmd_next"]
        state.update(q=q, q_cmd=q, chi_f_guess=out["chi_f"], qdot_d_prev=out["qdot_d"])
    assert scaled > 50 and lag > 0.05, (scaled, lag)  # slowed down: θ behind its set-point
    assert path < 1e-3, path  # the tool on the circle
    assert abs(y[th] - 1.0) < 1e-3  # and θ arrives
