"""Plain NumPy + Pinocchio reference implementation of docs/math.md.

This module is the independent oracle the project's CasADi model is checked against. It must
not import casadi or anything from ``itasc_spec``: every formula below is written directly from
docs/math.md (equation numbers refer to Borghesan & De Schutter, "Constraint-based specification
of hybrid position-impedance-force tasks").

Conventions (math.md): twists and wrenches are ordered (linear, angular); ``T_a_b`` is the pose
of frame b expressed in frame a; rpy is URDF's ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio

PRIMITIVES = ("trans_x", "trans_y", "trans_z", "rot_x", "rot_y", "rot_z")
_AXIS = {"x": 0, "y": 1, "z": 2}


# --------------------------------------------------------------------------------------------
# Problem description
# --------------------------------------------------------------------------------------------


@dataclass
class RefTask:
    T_w_o1: np.ndarray  # 4x4 world pose of o1
    primitives: list[str]  # exactly 6 of PRIMITIVES, VKC from o1 to o2
    compliance_input: str | None  # name of the entry in `inputs` holding o1's 6x6 compliance
    # o2 of this task when it is not the problem's (an elbow or wrist link): pinocchio frame id
    # of that link and the offset from it to o2 (identity: o2 is the link itself)
    frame_id: int | None = None
    T_frame_o2: np.ndarray | None = None


@dataclass
class RefOutput:
    task: int | None  # task index for a coordinate output, None for a joint output
    index: int  # coordinate index 0..5 within the task's VKC, or joint index 0..n-1
    travel: float | None = None  # the force branch keeps |y - y_d| within this (None: no bound)


@dataclass
class RefProblem:
    model: pinocchio.Model
    frame_id: int  # pinocchio frame id of the robot tip link
    T_tip_o2: np.ndarray  # 4x4 tool offset (identity when o2 is the tip link itself)
    T_w_base: np.ndarray  # 4x4 world pose of the robot base (root link)
    q_index: list[int]  # for each of our n joints, its index in pinocchio's q
    tasks: list[RefTask]
    outputs: list[RefOutput]


# --------------------------------------------------------------------------------------------
# SO(3) / SE(3) helpers
# --------------------------------------------------------------------------------------------


def skew(v: np.ndarray) -> np.ndarray:
    """skew(v) @ u == cross(v, u)."""
    x, y, z = np.asarray(v, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(S: np.ndarray) -> np.ndarray:
    """Inverse of skew for a 3x3 (skew part) or of hat for a 4x4 twist matrix."""
    S = np.asarray(S, dtype=float)
    if S.shape == (3, 3):
        return np.array([S[2, 1], S[0, 2], S[1, 0]])
    if S.shape == (4, 4):
        return np.concatenate([S[:3, 3], vee(S[:3, :3])])
    raise ValueError(f"vee: unsupported shape {S.shape}")


def hat(xi: np.ndarray) -> np.ndarray:
    """4x4 matrix of a twist (linear, angular)."""
    xi = np.asarray(xi, dtype=float).reshape(6)
    H = np.zeros((4, 4))
    H[:3, :3] = skew(xi[3:])
    H[:3, 3] = xi[:3]
    return H


def _rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rpy_to_matrix(rpy: Sequence[float]) -> np.ndarray:
    """URDF rpy = (roll, pitch, yaw): R = Rz(yaw) Ry(pitch) Rx(roll)."""
    roll, pitch, yaw = (float(a) for a in np.asarray(rpy, dtype=float).reshape(3))
    return _rot_z(yaw) @ _rot_y(pitch) @ _rot_x(roll)


def pose(xyz: Sequence[float], rpy: Sequence[float]) -> np.ndarray:
    """4x4 homogeneous transform from URDF-style {xyz, rpy}."""
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = np.asarray(xyz, dtype=float).reshape(3)
    return T


def inv_pose(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform, (R, p)^-1 = (R^T, -R^T p)."""
    R = T[:3, :3]
    p = T[:3, 3]
    Ti = np.eye(4)
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ p
    return Ti


def adjoint(T: np.ndarray) -> np.ndarray:
    """Ad(T) = [[R, skew(p) R], [0, R]] (twists ordered (linear, angular))."""
    R = T[:3, :3]
    p = T[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[:3, 3:] = skew(p) @ R
    Ad[3:, 3:] = R
    return Ad


# --------------------------------------------------------------------------------------------
# Virtual kinematic chain
# --------------------------------------------------------------------------------------------


def _parse_primitive(name: str) -> tuple[str, int]:
    if name not in PRIMITIVES:
        raise ValueError(f"unknown primitive {name!r}; expected one of {PRIMITIVES}")
    kind, axis = name.split("_")
    return kind, _AXIS[axis]


def primitive_pose(name: str, value: float) -> np.ndarray:
    """P(chi): translation along / rotation about the local axis."""
    kind, k = _parse_primitive(name)
    T = np.eye(4)
    if kind == "trans":
        T[k, 3] = value
    else:
        T[:3, :3] = (_rot_x, _rot_y, _rot_z)[k](value)
    return T


def primitive_twist(name: str) -> np.ndarray:
    """Unit twist xi of a primitive: [e_k; 0] (trans) or [0; e_k] (rot)."""
    kind, k = _parse_primitive(name)
    xi = np.zeros(6)
    xi[k if kind == "trans" else 3 + k] = 1.0
    return xi


def vkc_pose(primitives: Sequence[str], chi: np.ndarray) -> np.ndarray:
    """T_o1_o2^vkc(chi) = P1(chi1) P2(chi2) ... (4x4)."""
    chi = np.asarray(chi, dtype=float).reshape(-1)
    if len(chi) != len(primitives):
        raise ValueError("chi and primitives differ in length")
    T = np.eye(4)
    for name, value in zip(primitives, chi, strict=True):
        T = T @ primitive_pose(name, float(value))
    return T


def vkc_jacobian(primitives: Sequence[str], chi: np.ndarray) -> np.ndarray:
    """Body Jacobian (expressed/applied in o2): column i = Ad(T_o2_fi) xi_i, T_fi_o2 = P_{i+1}..."""
    chi = np.asarray(chi, dtype=float).reshape(-1)
    if len(chi) != len(primitives):
        raise ValueError("chi and primitives differ in length")
    J = np.zeros((6, len(primitives)))
    T_fi_o2 = np.eye(4)  # product of the primitives after i, built from the end
    for i in range(len(primitives) - 1, -1, -1):
        J[:, i] = adjoint(inv_pose(T_fi_o2)) @ primitive_twist(primitives[i])
        T_fi_o2 = primitive_pose(primitives[i], float(chi[i])) @ T_fi_o2
    return J


# --------------------------------------------------------------------------------------------
# Robot kinematics (Pinocchio)
# --------------------------------------------------------------------------------------------


def _joint_of_q_index(model: pinocchio.Model, qi: int) -> int:
    for jid in range(1, model.njoints):
        if model.joints[jid].idx_q == qi:
            return jid
    raise ValueError(f"no pinocchio joint starts at q index {qi}")


def _full_configuration(problem: RefProblem, q: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """Pinocchio q (other joints at their zero / neutral) and the velocity column of each joint."""
    model = problem.model
    q = np.asarray(q, dtype=float).reshape(-1)
    if len(q) != len(problem.q_index):
        raise ValueError(f"q has {len(q)} entries, problem has {len(problem.q_index)} joints")
    q_full = pinocchio.neutral(model)
    v_cols = []
    for value, qi in zip(q, problem.q_index, strict=True):
        joint = model.joints[_joint_of_q_index(model, qi)]
        if joint.nv != 1:
            raise ValueError("only 1-dof joints are supported")
        if joint.nq == 1:
            q_full[qi] = value
        elif joint.nq == 2:  # unbounded revolute (URDF 'continuous'): (cos, sin)
            q_full[qi] = np.cos(value)
            q_full[qi + 1] = np.sin(value)
        else:
            raise ValueError("unsupported joint configuration size")
        v_cols.append(joint.idx_v)
    return q_full, v_cols


def robot_pose_jacobian(
    problem: RefProblem, q: np.ndarray, task: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """T_w_o2(q) (4x4) and J_r (6xn), the body Jacobian of o2 expressed/applied in o2: the
    problem's o2, or task ``task``'s own o2 frame if it has one (Pinocchio's frame Jacobian of
    that link: the columns of the joints beyond it are zero)."""
    frame_id, T_frame_o2 = problem.frame_id, problem.T_tip_o2
    if task is not None and problem.tasks[task].frame_id is not None:
        frame_id = int(problem.tasks[task].frame_id)  # type: ignore[arg-type]
        t_off = problem.tasks[task].T_frame_o2
        T_frame_o2 = np.eye(4) if t_off is None else t_off
    model = problem.model
    data = model.createData()
    q_full, v_cols = _full_configuration(problem, q)
    pinocchio.framesForwardKinematics(model, data, q_full)
    J_frame = pinocchio.computeFrameJacobian(
        model, data, q_full, frame_id, pinocchio.ReferenceFrame.LOCAL
    )
    T_base_frame = np.array(data.oMf[frame_id].homogeneous)
    T_w_o2 = problem.T_w_base @ T_base_frame @ T_frame_o2
    J_r = adjoint(inv_pose(T_frame_o2)) @ np.asarray(J_frame)[:, v_cols]
    return T_w_o2, J_r


# --------------------------------------------------------------------------------------------
# Loop closure (eq. 1)
# --------------------------------------------------------------------------------------------


def closure_error(primitives: Sequence[str], chi: np.ndarray, T_rob: np.ndarray) -> np.ndarray:
    """e(chi) = [p_e; vee((R_e - R_e^T)/2)] with T_e = T_vkc(chi)^-1 T_rob."""
    T_e = inv_pose(vkc_pose(primitives, chi)) @ T_rob
    R_e = T_e[:3, :3]
    return np.concatenate([T_e[:3, 3], vee(0.5 * (R_e - R_e.T))])


def closure_residual(primitives: Sequence[str], chi: np.ndarray, T_rob: np.ndarray) -> float:
    """sqrt(|p_e|^2 + theta^2) of T_e = T_vkc(chi)^-1 T_rob: the whole SE(3) closure error,
    the rotation error as its angle (Pinocchio's log3), so a pi error reads pi."""
    T_e = inv_pose(vkc_pose(primitives, chi)) @ T_rob
    theta = float(np.linalg.norm(pinocchio.log3(T_e[:3, :3])))
    return float(np.hypot(np.linalg.norm(T_e[:3, 3]), theta))


def _newton(
    primitives: Sequence[str],
    T_rob: np.ndarray,
    chi: np.ndarray,
    iterations: int,
    tol: float | None,
) -> np.ndarray:
    """Undamped Newton chi <- chi + J_vkc(chi)^-1 e(chi).

    tol None: exactly `iterations` steps; otherwise stop early once ||e|| <= tol.
    """
    chi = np.array(chi, dtype=float).reshape(-1)
    for _ in range(iterations):
        e = closure_error(primitives, chi, T_rob)
        if tol is not None and np.linalg.norm(e) <= tol:
            break
        chi = chi + np.linalg.solve(vkc_jacobian(primitives, chi), e)
    return chi


def task_T_rob(problem: RefProblem, task_index: int, q: np.ndarray) -> np.ndarray:
    """T_o1_o2^rob(q) = T_w_o1^-1 T_w_o2(q)."""
    T_w_o2, _ = robot_pose_jacobian(problem, q, task_index)
    return inv_pose(problem.tasks[task_index].T_w_o1) @ T_w_o2


def solve_closure(
    problem: RefProblem,
    task_index: int,
    q: np.ndarray,
    chi_guess: np.ndarray,
    iterations: int = 100,
    tol: float = 1e-14,
) -> np.ndarray:
    """Newton on the loop closure of task `task_index`, run to convergence (||e|| <= tol)."""
    T_rob = task_T_rob(problem, task_index, q)
    return _newton(problem.tasks[task_index].primitives, T_rob, chi_guess, iterations, tol)


# --------------------------------------------------------------------------------------------
# One controller step (eqs. 1-25, 8)
# --------------------------------------------------------------------------------------------


def _vector(inputs: dict[str, np.ndarray], name: str, size: int) -> np.ndarray:
    v = np.asarray(inputs[name], dtype=float).reshape(-1)
    if v.size != size:
        raise ValueError(f"input {name!r} has {v.size} entries, expected {size}")
    return v


def _scalar(inputs: dict[str, np.ndarray], name: str) -> float:
    return float(_vector(inputs, name, 1)[0])


def reference_step(
    problem: RefProblem,
    inputs: dict[str, np.ndarray],
    closure_iterations: int | None = None,
) -> dict[str, np.ndarray]:
    """One step of the controller of math.md.

    closure_iterations None: closure solved to convergence; int: exactly that many Newton steps
    from ``chi_f_guess``. Per-task extras (``J_r``, ``J_vkc``, ``w_ext``, ``T_w_o2``) are
    stacked along a leading task axis.
    """
    n = len(problem.q_index)
    n_tasks = len(problem.tasks)
    m = len(problem.outputs)

    q = _vector(inputs, "q", n)
    q_cmd = _vector(inputs, "q_cmd", n)
    tau_ext = _vector(inputs, "tau_ext", n)
    chi_guess = _vector(inputs, "chi_f_guess", 6 * n_tasks).reshape(n_tasks, 6)
    y_d = _vector(inputs, "y_d", m)
    y_d_dot = _vector(inputs, "y_d_dot", m)
    tau_y_d = _vector(inputs, "tau_y_d", m)
    tau_y_d_dot = _vector(inputs, "tau_y_d_dot", m)
    w = _vector(inputs, "w", m)
    kp = _vector(inputs, "kp", m)
    conflict_weights = _vector(inputs, "conflict_weights", m)
    joint_stiffness = _vector(inputs, "joint_stiffness", n)
    joint_weights = _vector(inputs, "joint_weights", n)
    damping = _scalar(inputs, "damping")
    period = _scalar(inputs, "period")

    chi_f = np.zeros((n_tasks, 6))
    residual = np.zeros(n_tasks)
    J_vkc = np.zeros((n_tasks, 6, 6))
    J_r_all = np.zeros((n_tasks, 6, n))
    w_ext = np.zeros((n_tasks, 6))
    T_w_o2_all = np.zeros((n_tasks, 4, 4))
    C_env_f = np.zeros((n_tasks, 6, 6))  # env compliance in feature space, per task
    for t, task in enumerate(problem.tasks):
        if len(task.primitives) != 6:
            raise ValueError(f"task {t}: a VKC needs exactly 6 primitives")
        T_w_o2, J_r = robot_pose_jacobian(problem, q, t)  # this task's o2
        T_w_o2_all[t] = T_w_o2
        T_rob = inv_pose(task.T_w_o1) @ T_w_o2  # T_o1_o2^rob(q)
        if closure_iterations is None:
            chi = _newton(task.primitives, T_rob, chi_guess[t], 100, 1e-14)
        else:
            chi = _newton(task.primitives, T_rob, chi_guess[t], closure_iterations, None)
        chi_f[t] = chi
        residual[t] = closure_residual(task.primitives, chi, T_rob)
        J_vkc[t] = vkc_jacobian(task.primitives, chi)
        J_r_all[t] = J_r

        # Eq. 19: wrench exerted by the environment on the robot at o2, the least-squares
        # solution of J_r^T w = tau_ext (minimum norm when fewer than six joints move o2)
        w_ext[t] = np.linalg.lstsq(J_r.T, tau_ext, rcond=1e-12)[0]

        # Eqs. 15-16: o1's compliance moved to o2 with the measured pose, then to feature space.
        if task.compliance_input is not None:
            C_o1 = np.asarray(inputs[task.compliance_input], dtype=float).reshape(6, 6)
            Ad_o2_o1 = adjoint(inv_pose(T_rob))
            C_env_o2 = Ad_o2_o1 @ C_o1 @ Ad_o2_o1.T
            X = np.linalg.solve(J_vkc[t], C_env_o2)  # J^-1 C
            C_env_f[t] = np.linalg.solve(J_vkc[t], X.T).T  # J^-1 C J^-T
    # Outputs (eqs. 3-5), rows of A (eq. 8), tau_y (eq. 20).
    y = np.zeros(m)
    A = np.zeros((m, n))
    tau_y = np.zeros(m)
    for i, out in enumerate(problem.outputs):
        if out.task is None:
            j = out.index
            y[i] = q[j]
            A[i, j] = 1.0
            tau_y[i] = -tau_ext[j]
        else:
            t, k = out.task, out.index
            y[i] = chi_f[t, k]
            A[i] = np.linalg.solve(J_vkc[t], J_r_all[t])[k]  # e_k^T J_vkc^-1 J_r
            tau_y[i] = -(J_vkc[t].T @ w_ext[t])[k]

    # Compliance in output space (eqs. 13-18): robot part + environment part per task.
    C_q = np.diag(1.0 / joint_stiffness)
    C_y = A @ C_q @ A.T
    for i, out_i in enumerate(problem.outputs):
        for j, out_j in enumerate(problem.outputs):
            if out_i.task is not None and out_i.task == out_j.task:
                C_y[i, j] += C_env_f[out_i.task, out_i.index, out_j.index]

    # Control law, eq. 25.
    W = np.diag(w)
    K_p = np.diag(kp)
    I_m = np.eye(m)
    force = K_p @ C_y @ (tau_y_d - tau_y) + C_y @ tau_y_d_dot
    # The travel bound of a force output (docs/spec.md): its force-branch velocity may take y
    # towards the edges y_d -/+ d of its band no faster than K_p (distance to the edge), and
    # not at all past them.
    bounded = force.copy()
    for i, out in enumerate(problem.outputs):
        if out.travel is not None:
            up = max(kp[i] * (y_d[i] + out.travel - y[i]), 0.0)
            down = min(kp[i] * (y_d[i] - out.travel - y[i]), 0.0)
            bounded[i] = min(max(force[i], down), up)
    ydot_d = (I_m - W) @ (K_p @ (y_d - y) + y_d_dot) + W @ bounded

    # Solver, eq. 8: damped weighted least squares.
    W_q_inv = np.diag(1.0 / joint_weights)
    W_y_inv = np.diag(1.0 / conflict_weights)
    M = A @ W_q_inv @ A.T + damping**2 * W_y_inv
    qdot_d = W_q_inv @ A.T @ np.linalg.solve(M, ydot_d)
    q_cmd_next = q_cmd + period * qdot_d

    return {
        "qdot_d": qdot_d,
        "q_cmd_next": q_cmd_next,
        "chi_f": chi_f.reshape(-1),
        "closure_residual": residual,
        "y": y,
        "ydot_d": ydot_d,
        "ydot_cut": w * (force - bounded),
        "tau_y": tau_y,
        "C_y": C_y,
        # extras for debugging
        "A": A,
        "J_r": J_r_all,
        "J_vkc": J_vkc,
        "w_ext": w_ext,
        "T_w_o2": T_w_o2_all,
    }
