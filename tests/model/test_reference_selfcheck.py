"""Self-checks of the NumPy reference (reference/) that do not reuse its own derivations.

Jacobians are checked against finite differences of poses, the loop closure against an analytic
inverse of the cylinder VKC, A against finite differences of the closed loop, and the
compliance/force chain against a physical deflection experiment (joint springs + compliant o1,
with pinocchio's own force transformation and SE(3) exponential).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np
import pinocchio
import pytest

from reference import numpy_controller as ref

CYLINDER = ["trans_z", "rot_z", "trans_y", "rot_x", "rot_y", "rot_z"]
CARTESIAN = ["trans_x", "trans_y", "trans_z", "rot_z", "rot_y", "rot_x"]
MIXED = ["rot_y", "trans_x", "rot_x", "trans_z", "rot_z", "trans_y"]
Q0 = np.array([0.1, -0.4, 0.2, -2.1, 0.15, 1.9, 0.6])


# --------------------------------------------------------------------------------------------
# fixtures / helpers
# --------------------------------------------------------------------------------------------


def _panda_urdf() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    rel = next(f for f in dist.files or [] if str(f).endswith("panda_description/urdf/panda.urdf"))
    return Path(dist.locate_file(rel))


@pytest.fixture(scope="module")
def panda_model() -> pinocchio.Model:
    return pinocchio.buildModelFromUrdf(str(_panda_urdf()))


def _problem(model, tasks, outputs) -> ref.RefProblem:
    return ref.RefProblem(
        model=model,
        frame_id=model.getFrameId("panda_link8"),
        T_tip_o2=ref.pose([0.02, -0.01, 0.107], [0.1, -0.2, -0.785]),
        T_w_base=ref.pose([0.3, -0.2, 0.05], [0.05, -0.1, 0.4]),
        q_index=list(range(7)),
        tasks=tasks,
        outputs=outputs,
    )


def _cylinder_coordinates(T: np.ndarray) -> np.ndarray:
    """Analytic inverse of the CYLINDER VKC (independent of the Newton solver)."""
    p = T[:3, 3]
    h = p[2]
    theta = np.arctan2(-p[0], p[1])  # after RotZ(theta), TransY(r) moves along (-sin, cos)
    r = np.hypot(p[0], p[1])
    M = ref.rpy_to_matrix([0, 0, theta]).T @ T[:3, :3]  # = Rx(a) Ry(b) Rz(c)
    b = np.arcsin(M[0, 2])
    a = np.arctan2(-M[1, 2], M[2, 2])
    c = np.arctan2(-M[0, 1], M[0, 0])
    return np.array([h, theta, r, a, b, c])


def _body_twist_fd(pose_fn, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Columns vee(T^-1 dT/dx_i) by central differences: linear R^T dp, angular vee(R^T dR)."""
    T = pose_fn(x)
    T_inv = np.linalg.inv(T)
    cols = []
    for i in range(len(x)):
        dx = np.zeros(len(x))
        dx[i] = h
        dT = (pose_fn(x + dx) - pose_fn(x - dx)) / (2 * h)
        H = T_inv @ dT
        cols.append(np.concatenate([H[:3, 3], [H[2, 1], H[0, 2], H[1, 0]]]))
    return np.array(cols).T


def _random_spd(rng, size, scale):
    B = rng.normal(size=(size, size))
    return scale * (B @ B.T + size * np.eye(size))


def _inputs(rng, problem, **overrides):
    n, m, nt = len(problem.q_index), len(problem.outputs), len(problem.tasks)
    q = overrides.pop("q", Q0)
    guesses = []
    for t in range(nt):
        T_rob = np.linalg.inv(problem.tasks[t].T_w_o1) @ ref.robot_pose_jacobian(problem, q)[0]
        if problem.tasks[t].primitives == CYLINDER:
            guesses.append(_cylinder_coordinates(T_rob) + 0.01 * rng.normal(size=6))
        else:
            guesses.append(np.zeros(6))
    inputs = {
        "q": q,
        "q_cmd": q + 0.01 * rng.normal(size=n),
        "tau_ext": rng.normal(size=n),
        "chi_f_guess": np.concatenate(guesses),
        "y_d": rng.normal(size=m),
        "y_d_dot": rng.normal(size=m),
        "tau_y_d": rng.normal(size=m),
        "tau_y_d_dot": rng.normal(size=m),
        "w": rng.uniform(0.0, 1.0, size=m),
        "kp": rng.uniform(1.0, 10.0, size=m),
        "conflict_weights": rng.uniform(0.5, 2.0, size=m),
        "joint_stiffness": rng.uniform(500.0, 2000.0, size=n),
        "joint_weights": rng.uniform(0.5, 2.0, size=n),
        "damping": np.array([0.05]),
        "period": np.array([[0.001]]),
        "C_table": _random_spd(rng, 6, 1e-4),
    }
    inputs.update(overrides)
    return inputs


def _o1_cyl():
    return ref.pose([-0.5, 0.0, 0.3], [0.0, 0.0, 0.0])


def _o1_box():
    return ref.pose([0.4, 0.3, 0.2], [0.3, -0.2, 1.1])


# --------------------------------------------------------------------------------------------
# SE(3) helpers
# --------------------------------------------------------------------------------------------


def test_rpy_matches_pinocchio():
    rng = np.random.default_rng(0)
    for _ in range(20):
        rpy = rng.uniform(-np.pi, np.pi, size=3)
        np.testing.assert_allclose(
            ref.rpy_to_matrix(rpy), pinocchio.rpy.rpyToMatrix(*rpy), atol=1e-14
        )
    # URDF order R = Rz(yaw) Ry(pitch) Rx(roll): a pure yaw of 90 deg sends x to y.
    np.testing.assert_allclose(
        ref.rpy_to_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, 1, 0], atol=1e-15
    )


def test_adjoint_conjugates_twists():
    rng = np.random.default_rng(1)
    for _ in range(20):
        T = ref.pose(rng.normal(size=3), rng.uniform(-np.pi, np.pi, size=3))
        xi = rng.normal(size=6)
        # d/de T exp(e xi^) T^-1 at e=0 is T xi^ T^-1: the same motion seen in the other frame
        H = T @ ref.hat(xi) @ np.linalg.inv(T)
        np.testing.assert_allclose(ref.adjoint(T) @ xi, ref.vee(H), atol=1e-12)
        np.testing.assert_allclose(ref.adjoint(T), pinocchio.SE3(T).action, atol=1e-12)
        np.testing.assert_allclose(ref.inv_pose(T), np.linalg.inv(T), atol=1e-12)


# --------------------------------------------------------------------------------------------
# Jacobians vs finite differences
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("primitive", ref.PRIMITIVES)
def test_vkc_jacobian_single_primitive_fd(primitive):
    rng = np.random.default_rng(2)
    for _ in range(5):
        chi = rng.uniform(-1.5, 1.5, size=1)
        J = ref.vkc_jacobian([primitive], chi)
        J_fd = _body_twist_fd(lambda x: ref.vkc_pose([primitive], x), chi)
        np.testing.assert_allclose(J, J_fd, atol=1e-8)
        np.testing.assert_allclose(J[:, 0], ref.primitive_twist(primitive), atol=1e-12)


@pytest.mark.parametrize("chain", [CYLINDER, CARTESIAN, MIXED], ids=["cyl", "cart", "mixed"])
def test_vkc_jacobian_chain_fd(chain):
    rng = np.random.default_rng(3)
    for _ in range(10):
        chi = rng.uniform(-1.5, 1.5, size=6)
        J = ref.vkc_jacobian(chain, chi)
        J_fd = _body_twist_fd(lambda x, c=chain: ref.vkc_pose(c, x), chi)
        np.testing.assert_allclose(J, J_fd, atol=1e-8)


def test_robot_jacobian_fd(panda_model):
    problem = _problem(panda_model, [], [])
    rng = np.random.default_rng(4)
    for q in [Q0, Q0 + 0.3 * rng.normal(size=7), rng.uniform(-1.5, 1.5, size=7)]:
        T, J = ref.robot_pose_jacobian(problem, q)
        J_fd = _body_twist_fd(lambda x: ref.robot_pose_jacobian(problem, x)[0], q)
        assert J.shape == (6, 7)
        np.testing.assert_allclose(J, J_fd, atol=1e-8)
        # world pose composition T_w_base * T_base_tip * T_tip_o2
        data = panda_model.createData()
        pinocchio.framesForwardKinematics(panda_model, data, np.concatenate([q, [0, 0]]))
        T_exp = problem.T_w_base @ data.oMf[problem.frame_id].homogeneous @ problem.T_tip_o2
        np.testing.assert_allclose(T, T_exp, atol=1e-14)


# --------------------------------------------------------------------------------------------
# Loop closure
# --------------------------------------------------------------------------------------------


def test_closure_cylinder_converges(panda_model):
    task = ref.RefTask(T_w_o1=_o1_cyl(), primitives=CYLINDER, compliance_input=None)
    problem = _problem(panda_model, [task], [])
    T_rob = np.linalg.inv(task.T_w_o1) @ ref.robot_pose_jacobian(problem, Q0)[0]
    chi_true = _cylinder_coordinates(T_rob)
    np.testing.assert_allclose(ref.vkc_pose(CYLINDER, chi_true), T_rob, atol=1e-12)
    assert chi_true[2] > 0.1 and abs(np.cos(chi_true[4])) > 0.1  # away from singularities

    rng = np.random.default_rng(5)
    guess = chi_true + 0.1 * rng.normal(size=6)
    chi = ref.solve_closure(problem, 0, Q0, guess)
    residual = np.linalg.norm(ref.closure_error(CYLINDER, chi, T_rob))
    assert residual < 1e-12
    np.testing.assert_allclose(chi, chi_true, atol=1e-10)
    np.testing.assert_allclose(ref.vkc_pose(CYLINDER, chi), T_rob, atol=1e-12)

    # fixed-iteration mode: 0 steps returns the guess, 4 steps from a close guess converge
    inputs = _inputs(rng, problem, chi_f_guess=guess)
    out0 = ref.reference_step(problem, inputs, closure_iterations=0)
    np.testing.assert_array_equal(out0["chi_f"], guess)
    # the residual is the whole SE(3) error, the rotation as an angle θ ≥ sin θ = ‖vee‖
    np.testing.assert_allclose(
        out0["closure_residual"], [ref.closure_residual(CYLINDER, guess, T_rob)]
    )
    assert out0["closure_residual"][0] >= np.linalg.norm(ref.closure_error(CYLINDER, guess, T_rob))
    out4 = ref.reference_step(problem, inputs, closure_iterations=4)
    assert out4["closure_residual"][0] < 1e-10
    out_conv = ref.reference_step(problem, inputs)
    assert out_conv["closure_residual"][0] < 1e-12


def test_A_matches_closed_loop_fd(panda_model):
    """Coordinate rows of A are d chi_k / d q along the closed loop (sign of J_f = -J_vkc)."""
    tasks = [
        ref.RefTask(_o1_cyl(), CYLINDER, "C_table"),
        ref.RefTask(_o1_box(), CARTESIAN, None),
    ]
    outputs = [
        ref.RefOutput(0, 0),
        ref.RefOutput(0, 2),
        ref.RefOutput(1, 1),
        ref.RefOutput(1, 3),
        ref.RefOutput(None, 4),
        ref.RefOutput(0, 5),
    ]
    problem = _problem(panda_model, tasks, outputs)
    rng = np.random.default_rng(6)
    out = ref.reference_step(problem, _inputs(rng, problem))
    chi = out["chi_f"].reshape(2, 6)
    h = 1e-6
    A_fd = np.zeros_like(out["A"])
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        chi_p = [ref.solve_closure(problem, t, Q0 + dq, chi[t]) for t in range(2)]
        chi_m = [ref.solve_closure(problem, t, Q0 - dq, chi[t]) for t in range(2)]
        for i, o in enumerate(outputs):
            if o.task is None:
                A_fd[i, j] = 1.0 if o.index == j else 0.0
            else:
                A_fd[i, j] = (chi_p[o.task][o.index] - chi_m[o.task][o.index]) / (2 * h)
    np.testing.assert_allclose(out["A"], A_fd, atol=1e-7)
    # y picks the closed-loop coordinates and joints
    np.testing.assert_allclose(
        out["y"], [chi[0, 0], chi[0, 2], chi[1, 1], chi[1, 3], Q0[4], chi[0, 5]]
    )


# --------------------------------------------------------------------------------------------
# Control law
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def mixed_problem(panda_model):
    tasks = [
        ref.RefTask(_o1_cyl(), CYLINDER, "C_table"),
        ref.RefTask(_o1_box(), CARTESIAN, None),
    ]
    outputs = [
        ref.RefOutput(0, 0),
        ref.RefOutput(0, 2),
        ref.RefOutput(0, 3),
        ref.RefOutput(1, 4),
        ref.RefOutput(None, 6),
        ref.RefOutput(1, 0),
    ]
    return _problem(panda_model, tasks, outputs)


def test_position_mode(mixed_problem):
    rng = np.random.default_rng(7)
    m = len(mixed_problem.outputs)
    inputs = _inputs(rng, mixed_problem, w=np.zeros(m))
    out = ref.reference_step(mixed_problem, inputs)
    expected = inputs["kp"] * (inputs["y_d"] - out["y"]) + inputs["y_d_dot"]
    np.testing.assert_allclose(out["ydot_d"], expected, atol=1e-12)


def test_force_mode(mixed_problem):
    rng = np.random.default_rng(8)
    m = len(mixed_problem.outputs)
    inputs = _inputs(rng, mixed_problem, w=np.ones(m))
    out = ref.reference_step(mixed_problem, inputs)
    C_y = out["C_y"]
    expected = (
        inputs["kp"] * (C_y @ (inputs["tau_y_d"] - out["tau_y"])) + C_y @ inputs["tau_y_d_dot"]
    )
    np.testing.assert_allclose(out["ydot_d"], expected, atol=1e-12)
    np.testing.assert_allclose(C_y, C_y.T, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(C_y) > 0)


def test_known_wrench_gives_tau_y(mixed_problem):
    rng = np.random.default_rng(9)
    q = Q0 + 0.1 * rng.normal(size=7)
    _, J_r = ref.robot_pose_jacobian(mixed_problem, q)
    f = rng.normal(size=6)  # wrench of the environment on the robot, at o2, in o2
    tau_ext = J_r.T @ f
    out = ref.reference_step(mixed_problem, _inputs(rng, mixed_problem, q=q, tau_ext=tau_ext))
    for t in range(2):
        np.testing.assert_allclose(out["w_ext"][t], f, atol=1e-10)
    for i, o in enumerate(mixed_problem.outputs):
        tau_expected = -tau_ext if o.task is None else -(out["J_vkc"][o.task].T @ f)
        expected = tau_expected[o.index]
        np.testing.assert_allclose(out["tau_y"][i], expected, atol=1e-10)


def test_pressing_down_gives_negative_tau(panda_model):
    """math.md: pressing down on a table along an upward coordinate h gives tau_h < 0."""
    task = ref.RefTask(_o1_cyl(), CYLINDER, None)
    problem = _problem(panda_model, [task], [ref.RefOutput(0, 0)])
    rng = np.random.default_rng(10)
    _, J_r = ref.robot_pose_jacobian(problem, Q0)
    T_w_o2 = ref.robot_pose_jacobian(problem, Q0)[0]
    # the table pushes the robot up (+z world, o1 z is world z): force in o2 = R_w_o2^T e_z
    f = np.concatenate([T_w_o2[:3, :3].T @ [0, 0, 5.0], np.zeros(3)])
    out = ref.reference_step(problem, _inputs(rng, problem, tau_ext=J_r.T @ f))
    np.testing.assert_allclose(out["tau_y"], [-5.0], atol=1e-9)


@pytest.mark.parametrize("damping", [0.0, 0.05, 0.7])
def test_solver_normal_equations(mixed_problem, damping):
    rng = np.random.default_rng(11)
    inputs = _inputs(rng, mixed_problem, damping=np.array([damping]))
    out = ref.reference_step(mixed_problem, inputs)
    A = out["A"]
    assert np.linalg.matrix_rank(A) == A.shape[0]  # m = 6 <= n = 7
    W_y = np.diag(inputs["conflict_weights"])
    W_q = np.diag(inputs["joint_weights"])
    qd = out["qdot_d"]
    lhs = (A.T @ W_y @ A + damping**2 * W_q) @ qd
    np.testing.assert_allclose(lhs, A.T @ W_y @ out["ydot_d"], atol=1e-9)
    if damping == 0.0:
        np.testing.assert_allclose(A @ qd, out["ydot_d"], atol=1e-10)
        # minimum W_q-norm: no W_q-orthogonal null-space component
        null = np.linalg.svd(A)[2][-1]
        assert abs(null @ W_q @ qd) < 1e-9 * max(1.0, np.linalg.norm(qd))
    np.testing.assert_allclose(out["q_cmd_next"], inputs["q_cmd"] + 0.001 * qd, atol=1e-15)


# --------------------------------------------------------------------------------------------
# Compliance: physical deflection experiment
# --------------------------------------------------------------------------------------------


def test_compliance_matches_deflection_experiment(panda_model):
    """Apply wrench f (environment on robot at o2): joint springs deflect by K_q^-1 J_r^T f and
    the compliant o1 deflects by C_o1 times the reaction -f moved to o1 (pinocchio force
    action, SE(3) exp). The closed-loop change of y must be C_y (-tau_y) to first order."""
    rng = np.random.default_rng(12)
    task = ref.RefTask(_o1_cyl(), CYLINDER, "C_table")
    problem = _problem(panda_model, [task], [ref.RefOutput(0, k) for k in range(6)])
    inputs = _inputs(rng, problem)
    C_o1 = inputs["C_table"]
    K_q = inputs["joint_stiffness"]
    T_w_o2, J_r = ref.robot_pose_jacobian(problem, Q0)
    f = rng.normal(size=6)
    inputs["tau_ext"] = J_r.T @ f
    out = ref.reference_step(problem, inputs)
    chi0 = out["chi_f"]

    T_o1_o2 = np.linalg.inv(task.T_w_o1) @ T_w_o2
    reaction_o1 = pinocchio.SE3(T_o1_o2).act(pinocchio.Force(-f)).vector  # on o1, in o1
    delta_o1 = C_o1 @ reaction_o1
    delta_q = (J_r.T @ f) / K_q

    def chi_after(eps):
        moved = ref.RefProblem(**{**problem.__dict__})
        T_o1 = task.T_w_o1 @ pinocchio.exp6(pinocchio.Motion(eps * delta_o1)).homogeneous
        moved.tasks = [ref.RefTask(T_o1, CYLINDER, None)]
        return ref.solve_closure(moved, 0, Q0 + eps * delta_q, chi0)

    eps = 1e-4
    dchi = (chi_after(eps) - chi_after(-eps)) / (2 * eps)
    np.testing.assert_allclose(dchi, out["C_y"] @ (-out["tau_y"]), rtol=1e-6, atol=1e-10)
    # and the robot part alone (rigid o1)
    out_rigid = ref.reference_step(problem, {**inputs, "C_table": np.zeros((6, 6))})
    moved = ref.RefProblem(**{**problem.__dict__})
    dchi_r = (
        ref.solve_closure(moved, 0, Q0 + eps * delta_q, chi0)
        - ref.solve_closure(moved, 0, Q0 - eps * delta_q, chi0)
    ) / (2 * eps)
    np.testing.assert_allclose(
        dchi_r, out_rigid["C_y"] @ (-out_rigid["tau_y"]), rtol=1e-6, atol=1e-10
    )


def test_scalar_shapes_accepted(mixed_problem):
    rng = np.random.default_rng(13)
    inputs = _inputs(rng, mixed_problem)
    a = ref.reference_step(mixed_problem, {**inputs, "damping": 0.05, "period": 0.001})
    b = ref.reference_step(
        mixed_problem, {**inputs, "damping": np.array([[0.05]]), "period": np.array([0.001])}
    )
    for key in ("qdot_d", "q_cmd_next", "ydot_d", "C_y"):
        np.testing.assert_array_equal(a[key], b[key])
    assert a["chi_f"].shape == (12,) and a["closure_residual"].shape == (2,)
    assert np.all(a["closure_residual"] < 1e-12)
    assert a["A"].shape == (6, 7) and a["C_y"].shape == (6, 6)
    assert a["J_r"].shape == (2, 6, 7) and a["J_vkc"].shape == (2, 6, 6)
