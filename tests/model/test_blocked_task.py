"""A task the joint limits block (experiment 8's state, docs/math.md "A blocked task"): the
two-task spec with lwr_joint_6 at its position bound and lwr_joint_3's set-point beyond what the
other joints can reach without it. Without the motion cap SNS takes s ≈ 1e-2 with lwr_joint_7 at
its velocity limit; with it (solver.motion_ratio, default 10) the task is held: q̇_d = 0 at every
step while the set-point moves on, and it resumes at the first step the set-point comes back."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

import itasc_spec
from itasc_spec.model import Model
from itasc_spec.model.limits import joint_limits
from tests.conftest import TWO_TASK_SPEC

# exp. 8's command at t = 7 s (runs/exp8/log.npz, rounded), lwr_joint_6 put on its band's end
Q_BLOCKED = np.array([-0.6708, 1.2332, 1.9956, -1.2771, -1.3323, 2.0444, -0.0387])
Y_D = np.array([-0.0486436, 1.5707963267948966, -0.4493799, -0.0015926535897933, np.pi, 3.3])
JOINT_3 = 5  # lwr_joint_3's output row


def model_with(ratio: float, acceleration: float | None = None) -> Model:
    spec = itasc_spec.load(TWO_TASK_SPEC).spec
    robot = spec.robot
    if acceleration is not None:
        robot = replace(
            robot, joints=tuple(replace(j, acceleration=acceleration) for j in robot.joints)
        )
    return Model(replace(spec, robot=robot, solver=replace(spec.solver, motion_ratio=ratio)))


def loop(model: Model, set_points: list[np.ndarray]) -> list[dict[str, np.ndarray]]:
    """A kinematic loop (q = q_cmd) from the blocked pose at rest, one step per set-point."""
    step = model.step_function()
    q = Q_BLOCKED.copy()
    q[5] = joint_limits(model.spec.robot).band(5)[1]
    inputs = model.default_inputs()
    inputs["q"] = inputs["q_cmd"] = q.reshape(-1, 1)
    out = []
    for y_d in set_points:
        inputs["y_d"] = y_d.reshape(-1, 1)
        res = {k: np.asarray(v).ravel() for k, v in step(**inputs).items()}
        out.append(res)
        inputs["q"] = inputs["q_cmd"] = res["q_cmd_next"].reshape(-1, 1)
        inputs["qdot_d_prev"] = res["qdot_d"].reshape(-1, 1)
        inputs["chi_f_guess"] = res["chi_f"].reshape(-1, 1)
    return out


def motion_ratio(res: dict[str, np.ndarray], weights: np.ndarray) -> float:
    """‖q̇‖_W / (s ‖q̇⁰‖_W), q̇⁰ the least-norm solution of A q̇ = ẏ* (NumPy, from A and q̇)."""
    a, qdot, s = res["A"].reshape(-1, len(weights)), res["qdot_d"], res["task_scale"][0]
    root = np.sqrt(weights)
    q0 = np.linalg.lstsq(a / root, a @ qdot / s, rcond=None)[0] / root
    return float(np.sqrt(weights @ qdot**2) / (s * np.sqrt(weights @ q0**2)))


def set_points(further: int, back: int) -> list[np.ndarray]:
    """lwr_joint_3's set-point moving on beyond the limit for ``further`` steps, then at 1 rad."""
    out = []
    for k in range(further):
        y = Y_D.copy()
        y[JOINT_3] += 2e-4 * k
        out.append(y)
    y = Y_D.copy()
    y[JOINT_3] = 1.0
    return out + [y] * back


def test_without_the_cap_a_null_space_joint_is_driven_to_its_velocity_limit() -> None:
    """The defect the cap removes (solver.motion_ratio 1e6: the lexicographic optimum)."""
    model = model_with(1e6)
    weights = np.array(model.spec.solver.joint_weights)
    vel = np.array([j.velocity for j in model.spec.robot.joints])
    for res in loop(model, set_points(5, 0)):
        s = res["task_scale"][0]
        assert 0 < s < 0.02
        assert np.abs(res["qdot_d"][6]) >= 0.999 * vel[6]  # lwr_joint_7 at its limit
        assert motion_ratio(res, weights) > 50  # joint motion per unit of task motion: 86


def test_a_blocked_task_is_held_until_the_set_point_comes_back() -> None:
    model = itasc_spec.load(TWO_TASK_SPEC)
    assert model.spec.solver.motion_ratio == 10.0  # the default
    run = loop(model, set_points(200, 20))
    for res in run[:200]:  # held at every step: no chattering at the threshold
        assert res["task_scale"][0] == 0.0
        assert not np.any(res["qdot_d"])  # 0 is in the box: the joints stand still
        np.testing.assert_array_equal(res["saturation"], [0, 0, 0, 0, 0, 1, 0])
    resumed = run[200]
    assert resumed["task_scale"][0] == 1.0 and resumed["qdot_d"][5] < 0  # away from the limit
    assert all(res["task_scale"][0] == 1.0 for res in run[200:])


def test_with_acceleration_limits_the_held_task_stays_still() -> None:
    """With robot.acceleration_limits 10 rad/s² (exp. 8's variant) the uncapped step starts
    lwr_joint_7 moving (within the acceleration bound); the capped one holds."""
    capped, uncapped = model_with(10.0, 10.0), model_with(1e6, 10.0)
    points = set_points(100, 0)
    assert all(not np.any(res["qdot_d"]) for res in loop(capped, points))
    wander = max(abs(res["qdot_d"][6]) for res in loop(uncapped, points))
    assert wander > 0.5  # 100 steps at 10 rad/s² · 1 ms: up to 1 rad/s
