"""The fast closed loop (issue 4, item 7) computes what the plain per-step loop computes.

``reference_run`` below is the loop as first written: every quantity evaluated step by step
through the public, checked APIs (``LwrPlant.step`` with the gains, ``tool_pose()`` by forward
kinematics, the set-points and pushes at each time, ``Controller.step``'s dict of outputs, the
applied force projected on the features at every step). :func:`runtime.loop.run` precomputes,
batches and logs in place; both must give the same log. Also: eq. 12 inside MuJoCo against eq.
12 in Python, the vectorised profiles against the scalar ones, and the controller batches
against ``step``. No timing is asserted anywhere.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import replace

import mujoco
import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.base import Controller, GenericBatch, make_batch
from itasc_spec.backends.casadi import CasadiController
from itasc_spec.model import Model
from runtime.loop import RunLog, Setpoints, joint_damping, row_index, run
from runtime.plant import LwrPlant
from runtime.profiles import Push, Trapezoid
from runtime.scenario import Scenario, load_scenario, scenario_path
from tests.conftest import CYLINDER_SPEC, ROOT

Q0 = np.array([0.3, 0.6, -0.4, -1.2, 0.5, 0.8, -0.3])


# ------------------------------------------------------------------ the loop as first written
def reference_run(
    model: Model, scenario: Scenario, controller: Controller, plant: LwrPlant
) -> RunLog:
    n, m = model.n, model.m
    params = model.default_parameters()
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    controller.reset(q0, model.closed_chi(q0))
    y0 = model.default_inputs(q0)["y_d"]
    setpoints = Setpoints(model, scenario, y0)
    stiffness = np.asarray(params["joint_stiffness"], dtype=float)
    damping = joint_damping(plant, q0, stiffness)
    w = np.asarray(params["w"], dtype=float).copy()
    controller.set_parameters({"w": w})
    switches = sorted(scenario.switches, key=lambda s: s.at)
    next_switch = 0
    task0 = model.spec.tasks[0]
    coord_rows = [
        (list(task0.coords).index(r.coord), r.index)
        for r in model.rows
        if r.task == task0.name and r.coord
    ]
    steps = round(scenario.duration / plant.dt)
    z = np.zeros
    log = RunLog(
        t=z(steps), q=z((steps, n)), q_cmd=z((steps, n)), y=z((steps, m)), y_d=z((steps, m)),
        ydot_d=z((steps, m)), tau_y=z((steps, m)), tau_y_d=z((steps, m)), w=z((steps, m)),
        status=z(steps, dtype=np.int32), closure_residual=z(steps), tool=z((steps, 3)),
        f_applied=z((steps, 3)), f_feature=z((steps, m)), f_contact=z((steps, 3)),
        C_y=z((steps, m, m)), row_names=tuple(r.name for r in model.rows),
        chi_f=z((steps, 6 * model.n_tasks)), f_contact_feature=z((steps, m)),
    )  # fmt: skip
    tau_ext = np.zeros(n)
    anchors: dict[int, np.ndarray] = {}
    for k in range(steps):
        t = k * plant.dt
        while next_switch < len(switches) and t >= switches[next_switch].at:
            sw = switches[next_switch]
            w[row_index(model, sw.output.name)] = sw.weight
            controller.set_parameters({"w": w})
            next_switch += 1
        tool_pose = plant.tool_pose()
        force = np.zeros(3)
        for push in scenario.pushes:
            force += push(t)
        tool_vel = (tool_pose[:3, 3] - log.tool[k - 1]) / plant.dt if k > 0 else np.zeros(3)
        for h, hand in enumerate(scenario.hands):
            if t >= hand.start and h not in anchors:
                anchors[h] = tool_pose[:3, 3].copy()
            if h in anchors:
                force += hand.force(t, anchors[h], tool_pose[:3, 3], tool_vel)
        for pad in scenario.environment.pads:
            force += pad.force(tool_pose[:3, 3], tool_vel)
        plant.set_external_wrench(force)
        y_d, y_d_dot, tau_d, tau_d_dot = setpoints(t)
        out = controller.step(plant.q, tau_ext, y_d, y_d_dot, tau_d, tau_d_dot)
        q_now = plant.q
        plant.step(out["q_cmd_next"], stiffness, damping)
        tau_ext = (
            plant.tau_ext_estimated() if scenario.sensing == "estimated" else plant.tau_ext_true()
        )
        j_vkc = out["J_vkc"][:6, :]
        f_feat = j_vkc.T @ np.concatenate([tool_pose[:3, :3].T @ force, np.zeros(3)])
        log.t[k] = t
        log.q[k] = q_now
        log.q_cmd[k] = out["q_cmd_next"]
        log.y[k] = out["y"]
        log.y_d[k] = y_d
        log.ydot_d[k] = out["ydot_d"]
        log.tau_y[k] = out["tau_y"]
        log.tau_y_d[k] = tau_d
        log.w[k] = w
        log.status[k] = int(np.asarray(out["status"]).ravel()[0]) if "status" in out else 0
        log.closure_residual[k] = float(np.max(out["closure_residual"]))
        log.tool[k] = tool_pose[:3, 3]
        log.f_applied[k] = force
        for c, r in coord_rows:
            log.f_feature[k, r] = f_feat[c]
        log.f_contact[k] = plant.contact_force_world()
        f_cf = j_vkc.T @ np.concatenate([tool_pose[:3, :3].T @ log.f_contact[k], np.zeros(3)])
        for c, r in coord_rows:
            log.f_contact_feature[k, r] = f_cf[c]
        log.C_y[k] = out["C_y"]
        log.chi_f[k] = out["chi_f"]
    return log


def _setup(number: int, duration: float, sensing: str | None = None) -> tuple[Model, Scenario]:
    sc = load_scenario(scenario_path(number)).shortened(duration)
    if sensing is not None:
        sc = replace(sc, sensing=sensing)
    return itasc_spec.load(sc.spec, sc.modes), sc


def _plant(model: Model) -> LwrPlant:
    return LwrPlant.for_robot(model.spec.robot)


def _assert_same_log(fast: RunLog, slow: RunLog) -> None:
    for key, value in slow.arrays().items():
        got = fast.arrays()[key]
        assert got.shape == value.shape, key
        if value.dtype.kind in "US":  # row names, labels
            assert list(got) == list(value)
            continue
        scale = max(1.0, float(np.abs(value).max()))
        np.testing.assert_allclose(got, value, rtol=0, atol=1e-10 * scale, err_msg=key)


@pytest.mark.parametrize(
    ("number", "duration", "sensing"),
    [
        (2, 1.5, None),  # push ramping up, impedance
        (3, 5.3, None),  # push, release, then the spring hand grabs the tool
        (5, 1.0, "true"),  # a move, true external torques
        (6, 6.5, None),  # approach, weight switch, contact with the table, force move
    ],
)
def test_fast_loop_logs_what_the_plain_loop_logs(
    number: int, duration: float, sensing: str | None
) -> None:
    model, sc = _setup(number, duration, sensing)
    plant = _plant(model)
    params = model.default_parameters()
    slow = reference_run(model, sc, CasadiController.of(model, params), plant)
    fast = run(model, sc, CasadiController.of(model, params), plant)
    _assert_same_log(fast, slow)
    if number == 6:
        assert np.abs(fast.f_contact).max() > 1.0  # the contact path was exercised
    if number in (2, 3):
        assert np.abs(fast.f_feature).max() > 0.1  # and the push's projection


def test_run_can_reuse_a_controller_after_weight_switches() -> None:
    model, sc = _setup(6, 3.2)
    assert sc.switches
    plant = _plant(model)
    controller = CasadiController.of(model)
    first = run(model, sc, controller, plant)
    second = run(model, sc, controller, plant)
    _assert_same_log(second, first)


# ------------------------------------------------------------------ profiles, vectorised
def test_trapezoid_and_push_samples_are_the_scalar_values() -> None:
    t = np.concatenate([np.arange(0, 8000) * 1e-3, [0.5, 0.8, 1.0, 2.0, 3.3, 3.6, 4.1]])
    for trap in (Trapezoid(0.5, 3.1, -0.2, 0.4), Trapezoid(2.0, 1.0, 1.0, -1.0, 0.1)):
        value, rate = trap.sample(t)
        expected = np.array([trap(float(x)) for x in t])
        np.testing.assert_array_equal(value, expected[:, 0])
        np.testing.assert_array_equal(rate, expected[:, 1])
    for push in (Push(0.5, 0.3, 3.0, 0.3, (0, 10, -10)), Push(1.0, 0.0, 1.0, 0.0, (1, 2, 3))):
        np.testing.assert_array_equal(push.sample(t), np.array([push(float(x)) for x in t]))


@pytest.mark.parametrize("number", range(1, 7))
def test_setpoints_sample_is_the_setpoints_at_each_time(number: int) -> None:
    sc = load_scenario(scenario_path(number))
    model = itasc_spec.load(sc.spec, sc.modes)
    sp = Setpoints(model, sc, model.default_inputs(np.array(model.spec.robot.nominal_q))["y_d"])
    t = np.arange(round(sc.duration / 1e-3)) * 1e-3
    table = sp.sample(t)
    for k in range(0, t.size, 7):
        for got, want in zip(table, sp(float(t[k])), strict=True):
            np.testing.assert_array_equal(got[k], want)


# ------------------------------------------------------------------ the plant
def test_eq12_inside_mujoco_is_eq12_in_python() -> None:
    """Diagonal gains run as MuJoCo servos; the same gains as a full matrix take the Python
    torque path through the same actuators: the same motion and sensing."""
    k, d = np.linspace(800.0, 1200.0, 7), np.linspace(30.0, 60.0, 7)
    servo, torque = LwrPlant(), LwrPlant()
    for p in (servo, torque):
        p.reset(Q0, qdot0=np.full(7, 0.5))
        p.set_external_wrench([3.0, -2.0, 5.0], [0.1, 0.0, -0.2])
    servo.set_joint_impedance(k, d)
    torque.set_joint_impedance(np.diag(k), np.diag(d))
    for i in range(800):
        q_cmd = Q0 + 0.2 * np.sin(0.01 * i)
        servo.advance(q_cmd)
        torque.step(q_cmd)
        if i % 50 == 0:
            np.testing.assert_allclose(servo.q, torque.q, rtol=0, atol=1e-9)
            np.testing.assert_allclose(servo.tau_commanded(), torque.tau_commanded(), atol=1e-6)
            np.testing.assert_allclose(servo.tau_measured(), torque.tau_measured(), atol=1e-6)
            np.testing.assert_allclose(servo.tau_ext_true(), torque.tau_ext_true(), atol=1e-9)


def test_torque_limit_clips_the_total_torque_gravity_included() -> None:
    """τ = clip(K (q_cmd − q) − D q̇ + g(q)): with gravity pulling one way and the spring the
    other, the joint gets exactly the limit (not the limit shifted by g)."""
    plant = LwrPlant()
    q = np.array([0.0, 1.2, 0.0, 0.0, 0.0, 0.0, 0.0])
    plant.reset(q)
    g = plant.gravity_torque()
    assert abs(g[1]) > 20.0
    push = -np.sign(g[1]) * 1.0  # a command 1 rad against gravity on joint 2
    plant.step(q + np.eye(7)[1] * push, 1000.0, 0.0)
    tau = plant.tau_commanded()
    assert tau[1] == pytest.approx(-np.sign(g[1]) * plant.tau_limits[1], abs=1e-9)
    np.testing.assert_allclose(np.delete(tau, 1), np.delete(g, 1), atol=1e-6)


def test_tool_pose_between_steps_is_current() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    plant = _plant(model)
    plant.reset(Q0)
    plant.set_joint_impedance(1000.0, 50.0)
    for i in range(300):
        plant.advance(Q0 + 0.3 * np.sin(0.02 * i))
        if i % 37 == 0:
            pose = plant.tool_pose()  # forward kinematics of the current q on a scratch copy
            np.testing.assert_array_equal(plant.tool_position(), pose[:3, 3])
            np.testing.assert_array_equal(plant.tool_rotation(), pose[:3, :3])


def test_wrench_torques_are_those_at_the_step_start() -> None:
    """tau_ext_true() after a step with a tool force: Jᵀ f at the state the step began from,
    even though MuJoCo applied the force itself (xfrc_applied) and the state has moved on."""
    model = itasc_spec.load(CYLINDER_SPEC)
    plant = _plant(model)
    plant.reset(Q0, qdot0=np.full(7, 0.3))
    plant.set_joint_impedance(1000.0, 50.0)
    force = np.array([5.0, -3.0, 8.0])
    for _ in range(5):
        q_before = plant.q
        point = plant.tool_pose(q_before)[:3, 3]
        plant.set_external_force(force)
        plant.advance(Q0)
        s = mujoco.MjData(plant.model)
        s.qpos[:7] = q_before
        mujoco.mj_forward(plant.model, s)
        jacp = np.zeros((3, 7))
        mujoco.mj_jac(plant.model, s, jacp, None, point, plant.model.body("lwr_link_ee").id)
        np.testing.assert_allclose(plant.tau_ext_true(), jacp.T @ force, rtol=0, atol=1e-12)
    plant.clear_external_wrench()
    plant.advance(Q0)
    np.testing.assert_array_equal(plant.tau_ext_true(), np.zeros(7))


def test_estimate_matches_its_definition_in_motion() -> None:
    plant = LwrPlant()
    plant.reset(Q0, qdot0=np.full(7, 0.8))
    plant.set_joint_impedance(300.0, 5.0)
    np.testing.assert_array_equal(plant.tau_ext_estimated(), np.zeros(7))  # at reset
    out = np.zeros(7)
    for i in range(100):
        plant.advance(Q0 + 0.3 * np.sin(0.01 * i))
        assert plant.tau_ext_estimated(out) is out
        g = plant._gravity.copy()
        np.testing.assert_allclose(out, g - plant.tau_measured(), rtol=0, atol=1e-9)


# ------------------------------------------------------------------ controller batches
class _Plain:
    """A controller with only the protocol's methods (as a backend without a batch)."""

    def __init__(self, inner: Controller) -> None:
        self.inner = inner

    def reset(self, q0: np.ndarray, chi_f: np.ndarray | None = None) -> dict[str, np.ndarray]:
        return self.inner.reset(q0, chi_f)

    def set_parameters(self, params: Mapping[str, np.ndarray]) -> None:
        self.inner.set_parameters(params)

    def step(self, *args: np.ndarray) -> dict[str, np.ndarray]:
        return self.inner.step(*args)


def _inputs(model: Model, steps: int, seed: int = 3) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = model.default_inputs(q0)["y_d"]
    return {
        "q": q0 + 0.01 * rng.standard_normal((steps, model.n)),
        "tau_ext": rng.standard_normal((steps, model.n)),
        "y_d": y0 + 0.01 * rng.standard_normal((steps, model.m)),
        "y_d_dot": 0.01 * rng.standard_normal((steps, model.m)),
        "tau_y_d": rng.standard_normal((steps, model.m)),
        "tau_y_d_dot": rng.standard_normal((steps, model.m)),
    }


def _check_batch(model: Model, make: object, steps: int = 40) -> None:
    """A batch of ``make()`` stepped row by row equals ``make()``'s own ``step``."""
    a, b = make(), make()  # type: ignore[operator]
    q0 = np.array(model.spec.robot.nominal_q)
    chi0 = model.closed_chi(q0)
    a.reset(q0, chi0)
    b.reset(q0, chi0)
    batch = make_batch(a, steps, model.n, model.m)
    inputs = _inputs(model, steps)
    for name, value in inputs.items():
        batch.inputs[name] = value
    for k in range(steps):
        batch.step(k)
        want = b.step(*(inputs[name][k] for name in inputs))
        for name, value in want.items():
            got = batch.outputs[name][k]
            if name == "status":
                assert int(got) == int(np.asarray(value).ravel()[0])
            else:
                np.testing.assert_array_equal(got, np.ravel(value, order="F"), err_msg=name)
                assert batch.shapes[name] == (*np.shape(value), 1)[:2]
    with pytest.raises(IndexError):
        batch.step(steps)


def test_casadi_and_generic_batches_equal_step() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    params = model.default_parameters()
    _check_batch(model, lambda: CasadiController.of(model, params))
    _check_batch(model, lambda: _Plain(CasadiController.of(model, params)))
    assert isinstance(make_batch(_Plain(CasadiController.of(model, params)), 2, 7, 6), GenericBatch)


@pytest.fixture(scope="module")
def c_library(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    if shutil.which("gcc") is None:
        pytest.skip("gcc is needed to build the generated C")
    from itasc_spec.backends import c

    model = itasc_spec.load(CYLINDER_SPEC)
    folder = tmp_path_factory.mktemp("fast_c") / "cylinder"
    c.emit(model, folder)
    return model, c.load(folder)


def test_c_batch_steps_the_struct_rows_in_place(c_library) -> None:  # type: ignore[no-untyped-def]
    model, lib = c_library
    params = model.default_parameters()
    _check_batch(model, lambda: lib.controller(params))
    batch = lib.controller(params).batch(3)
    # the rows are the C structs: same size, fields where NAME_outputs has them
    assert batch.outputs.dtype.itemsize == batch.output_dtype.itemsize
    assert batch.outputs["C_y"].shape == (3, model.m * model.m)
    assert batch.shapes["C_y"] == (model.m, model.m)
    assert batch.outputs["status"].dtype == np.int32


def test_c_fast_loop_equals_the_generic_path(c_library) -> None:  # type: ignore[no-untyped-def]
    """The loop through the C batch and through the controller's plain ``step``: bit for bit."""
    model, lib = c_library
    sc = load_scenario(scenario_path(2)).shortened(1.2)  # its push, on the spec's own modes
    plant = _plant(model)
    params = model.default_parameters()
    fast = run(model, sc, lib.controller(params), plant)
    plain = run(model, sc, _Plain(lib.controller(params)), plant)
    for key, value in plain.arrays().items():
        np.testing.assert_array_equal(fast.arrays()[key], value, err_msg=key)


def test_sim_speed_benchmark_runs() -> None:
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "benchmarks" / "sim_speed.py"),
            "--experiments",
            "1",
            "--duration",
            "0.05",
            "--repeats",
            "1",
            "--backends",
            "casadi",
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    assert "exp. 1" in proc.stdout and "×" in proc.stdout


def test_c_closed_loop_is_the_models_warm_start(c_library) -> None:  # type: ignore[no-untyped-def]
    """The C run's start needs no CasADi Function: χ_f by NAME_close_loop, bit for bit the
    model's start-up search, and y at nominal_q from NAME_eval."""
    model, lib = c_library
    q0 = np.array(model.spec.robot.nominal_q)
    chi, y = lib.controller(model.default_parameters()).closed_loop(q0)
    np.testing.assert_array_equal(chi, model.closed_chi(q0))
    np.testing.assert_allclose(y, model.default_inputs(q0)["y_d"], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="does not close"):
        lib.controller().closed_loop(np.full_like(q0, np.nan))


def test_contact_force_and_torque_from_mujoco_are_the_sum_over_contacts() -> None:
    """The contact sensor's net force and qfrc_constraint (only contacts active) against the
    contacts one by one: Σ f on the arm's geoms, Σ Jᵀ f."""
    model = itasc_spec.load(CYLINDER_SPEC)
    plant = _plant(model)
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    plant.set_joint_impedance(1000.0, 50.0)
    plant.set_external_force(np.array([2.0, 0.0, -30.0]))  # press the stylus down on the table
    tip_z = plant.tool_pose()[2, 3]
    q_cmd = q0.copy()
    for _ in range(3000):
        plant.advance(q_cmd)
        if plant.contact_active:
            break
        q_cmd[1] += 2e-4 * np.sign(tip_z - plant.table_top_z)  # lean forward, down to the table
    for _ in range(500):
        plant.advance(q_cmd)
    assert plant.contact_active and plant.contact_force_world()[2] > 1.0
    m, d = plant.model, plant.data
    mujoco.mj_step2(m, d)  # one more step by hand: its contacts and forces stay in data
    assert d.ncon >= 1 and d.ne == d.nf == d.nl == 0
    plant._contact_torque()
    by_jacobians = np.zeros(7)
    plant._contact_torque_by_jacobians(by_jacobians)
    np.testing.assert_allclose(plant._tau_contact, by_jacobians, rtol=0, atol=1e-9)
    total, f6 = np.zeros(3), np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f6)
        on_geom2 = d.contact.frame[i].reshape(3, 3).T @ f6[:3]
        g1, g2 = d.contact.geom[i]
        total += (plant._geom_on_arm[g2] - plant._geom_on_arm[g1]) * on_geom2
    np.testing.assert_allclose(plant.contact_force_world(), total, rtol=0, atol=1e-9)


def test_joint_rate_figure_is_the_peak_rate_over_the_limit() -> None:
    """A ramp of joint 2 at 60 % of its limit and a step of joint 5 at 130 % in one period."""
    from types import SimpleNamespace

    from runtime.metrics import joint_rate_figure

    model = itasc_spec.load(CYLINDER_SPEC)
    limits = np.array([j.velocity for j in model.spec.robot.joints])
    t = np.arange(0.0, 0.1, 1e-3)
    q_cmd = np.zeros((len(t), model.n))
    q_cmd[:, 2] = 0.6 * limits[2] * t
    ok = joint_rate_figure(SimpleNamespace(t=t, q_cmd=q_cmd), model)  # type: ignore[arg-type]
    assert ok.passed and abs(ok.measured - 60.0) < 1e-6
    q_cmd[50:, 5] += 1.3 * limits[5] * 1e-3
    fast = joint_rate_figure(SimpleNamespace(t=t, q_cmd=q_cmd), model)  # type: ignore[arg-type]
    assert fast.passed is False and abs(fast.measured - 130.0) < 1e-6


def test_joint_margin_figure_is_the_closest_approach_to_a_limit() -> None:
    from types import SimpleNamespace

    from runtime.metrics import joint_margin_figure

    model = itasc_spec.load(CYLINDER_SPEC)
    upper = np.array([j.upper for j in model.spec.robot.joints])
    q_cmd = np.tile(np.array(model.spec.robot.nominal_q), (10, 1))
    q_cmd[4, 3] = -upper[3] + 0.05  # joint 4 within 0.05 rad of its lower limit
    near = joint_margin_figure(SimpleNamespace(q_cmd=q_cmd), model)  # type: ignore[arg-type]
    assert near.passed and abs(near.measured - 0.05) < 1e-12
    q_cmd[6, 1] = upper[1] + 0.01  # joint 2 beyond its upper limit
    out = joint_margin_figure(SimpleNamespace(q_cmd=q_cmd), model)  # type: ignore[arg-type]
    assert out.passed is False and abs(out.measured + 0.01) < 1e-12
