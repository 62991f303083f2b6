"""o2 on any link the robot's joints move (an elbow or wrist task, issue 10 §4): that link's
pose and Jacobian (zero columns beyond it) against Pinocchio's frame Jacobian of the link, and
the whole step of a spec with a tool task and an elbow task against the NumPy reference, whose
eq. 19 is NumPy's least squares (minimum norm where fewer than six joints move o2)."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio
import pytest

import itasc_spec
from reference import numpy_controller as ref
from tests.conftest import evaluate, random_state, ref_problem

PANDA = "example-robot-data:panda_description/urdf/panda.urdf"
UR5 = "example-robot-data:ur_description/urdf/ur5_robot.urdf"
OUTPUTS = ("qdot_d", "q_cmd_next", "chi_f", "closure_residual", "y", "ydot_d", "tau_y", "C_y")

CARTESIAN = """    vkc:
      - {{type: trans_x, coord: {p}x}}
      - {{type: trans_y, coord: {p}y}}
      - {{type: trans_z, coord: {p}z}}
      - {{type: rot_z, coord: {p}yaw}}
      - {{type: rot_y, coord: {p}pitch}}
      - {{type: rot_x, coord: {p}roll}}
"""


def _spec(tmp_path: Path, urdf: str, tip: str, q: list[float], links: list[str]) -> Path:
    """One world → tool task and a world → LINK task per link, every coordinate an output."""
    tasks = ""
    for i, link in enumerate(["tool", *links]):
        p = f"t{i}"
        outputs = "".join(
            f"      - {{coord: {p}{c}, mode: {mode}}}\n"
            for c, mode in zip(
                ("x", "y", "z", "yaw", "pitch", "roll"),
                (
                    "position",
                    "impedance, weight: 0.4",
                    "force",
                    "position",
                    "impedance, weight: 0.7",
                    "position",
                ),
                strict=True,
            )
        )
        o1 = "table" if i == 0 else "world"
        tasks += f"  - name: {p}\n    o1: {o1}\n    o2: {link}\n" + CARTESIAN.format(p=p)
        tasks += f"    outputs:\n{outputs}"
    text = f"""name: link_tasks
robot:
  urdf: {urdf}
  tip: {tip}
  tool: {{xyz: [0.01, -0.02, 0.1], rpy: [0.1, 0.2, -0.3]}}
  base: {{xyz: [0.1, 0.2, 0.0], rpy: [0, 0, 0.4]}}
  joint_stiffness: 800
  nominal_q: {q}
objects:
  - name: table
    pose: {{xyz: [0.5, 0, 0.1], rpy: [0, 0, 0.2]}}
    compliance: [1.0e-4, 2.0e-4, 5.0e-5, 1.0e-3, 1.0e-3, 2.0e-3]
tasks:
{tasks}solver:
  damping: 0.05
"""
    path = tmp_path / "link_tasks.yaml"
    path.write_text(text, encoding="utf-8")
    return path


PANDA_Q = [0.1, -0.4, 0.2, -2.0, 0.1, 1.7, 0.6]
UR5_Q = [0.3, -1.2, 1.4, -1.6, -1.5, 0.2]


@pytest.mark.parametrize(
    ("urdf", "tip", "q"),
    [
        pytest.param("lwr", "lwr_link_ee", [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0], id="lwr"),
        pytest.param(PANDA, "panda_hand_tcp", PANDA_Q, id="panda"),
        pytest.param(UR5, "tool0", UR5_Q, id="ur5"),
    ],
)
def test_every_link_matches_pinocchio(tmp_path: Path, urdf: str, tip: str, q: list[float]) -> None:
    model = itasc_spec.load(_spec(tmp_path, urdf, tip, q, []))
    robot = model.spec.robot
    pm = pinocchio.buildModelFromUrdf(robot.urdf)
    pd = pm.createData()
    idx_q = [pm.idx_qs[pm.getJointId(j.name)] for j in robot.joints]
    idx_v = [pm.idx_vs[pm.getJointId(j.name)] for j in robot.joints]
    t_w_base = robot.base.matrix()
    qs = ca.SX.sym("q", model.n)
    rng = np.random.default_rng(4)
    checked = []
    for link in robot.links:
        try:
            k = model.moving_joints(link)
        except KeyError:
            continue  # the base, a finger: not a valid o2 (the loader says so)
        kin = model.kinematics(qs, link)
        f = ca.Function("fk", [qs], [kin.pose, kin.jacobian])
        for _ in range(5):
            qv = np.array(q) + rng.uniform(-0.3, 0.3, model.n)
            qfull = pinocchio.neutral(pm)
            qfull[idx_q] = qv
            pinocchio.framesForwardKinematics(pm, pd, qfull)
            pinocchio.computeJointJacobians(pm, pd, qfull)
            fid = pm.getFrameId(link)
            t_ref = t_w_base @ pd.oMf[fid].homogeneous
            j_ref = pinocchio.getFrameJacobian(pm, pd, fid, pinocchio.LOCAL)[:, idx_v]
            t_got, j_got = (np.asarray(x) for x in f(qv))
            np.testing.assert_allclose(t_got, t_ref, atol=1e-12)
            np.testing.assert_allclose(j_got, j_ref, atol=1e-12)
            assert np.all(j_got[:, k:] == 0.0)  # structurally: no joint beyond the link
            assert np.linalg.matrix_rank(j_got) == min(6, k)
        checked.append((link, k))
    assert [k for _, k in checked] == sorted(k for _, k in checked)
    assert min(k for _, k in checked) == 1 and max(k for _, k in checked) == model.n


@pytest.mark.parametrize(
    ("urdf", "tip", "q", "links"),
    [
        pytest.param(PANDA, "panda_link8", PANDA_Q, ["panda_link4", "panda_link6"], id="panda"),
        pytest.param(UR5, "tool0", UR5_Q, ["forearm_link", "wrist_2_link"], id="ur5"),
        pytest.param(
            "lwr", "lwr_link_ee", [0.2, 0.42, 0.1, -1.27, 0.3, 1.45, 0.2], ["lwr_link_3"], id="lwr"
        ),
    ],
)
def test_step_with_link_tasks_matches_reference(
    tmp_path: Path, urdf: str, tip: str, q: list[float], links: list[str]
) -> None:
    model = itasc_spec.load(_spec(tmp_path, urdf, tip, q, links), limits=False)  # eq. 8 itself
    assert [t.o2 for t in model.spec.tasks] == ["tool", *links]
    problem = ref_problem(model)
    rng = np.random.default_rng(2027)
    iters = model.spec.solver.closure_iterations
    worst = dict.fromkeys(OUTPUTS, 0.0)
    for _ in range(20):
        inputs = random_state(model, problem, rng, spread=0.1)
        got = evaluate(model, inputs)
        want = ref.reference_step(problem, inputs, closure_iterations=iters)
        for name in OUTPUTS:
            g = got[name].reshape(np.shape(want[name]))
            scale = max(1.0, float(np.abs(want[name]).max()))
            worst[name] = max(worst[name], float(np.abs(g - want[name]).max()) / scale)
        # a link task's rows of A: zero for the joints beyond its link
        a = got["A"]
        for ti, task in enumerate(model.spec.tasks[1:], start=1):
            k = model.moving_joints(task.o2)
            assert np.all(a[6 * ti : 6 * ti + 6, k:] == 0.0)
    assert all(v <= 1e-8 for v in worst.values()), worst
