"""Robot pose and body Jacobian from the URDF (CasADi) against Pinocchio on the same file."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio
import pytest

from itasc_spec.geometry import pose_matrix
from itasc_spec.model.robot import robot_kinematics
from itasc_spec.robots import BUILTIN_ROBOTS, read_urdf
from tests.conftest import panda_urdf

BASE = pose_matrix((0.1, -0.2, 0.05), (0.0, 0.0, 0.3))
TOOL = pose_matrix((0.0, 0.02, 0.1), (0.1, -0.2, 0.3))


def _adjoint(t: np.ndarray) -> np.ndarray:
    r, p = t[:3, :3], t[:3, 3]
    px = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    out = np.zeros((6, 6))
    out[:3, :3], out[:3, 3:], out[3:, 3:] = r, px @ r, r
    return out


CASES = [
    pytest.param(lambda: BUILTIN_ROBOTS["lwr"], "lwr_link_ee", id="lwr"),
    pytest.param(panda_urdf, "panda_link8", id="panda"),
]


@pytest.mark.parametrize(("urdf", "tip"), CASES)
@pytest.mark.parametrize("with_frames", [False, True], ids=["bare", "base+tool"])
def test_pose_and_jacobian_match_pinocchio(urdf, tip: str, with_frames: bool) -> None:  # type: ignore[no-untyped-def]
    path = Path(urdf())
    robot = read_urdf(path)
    movable = robot.movable(tip)
    q = ca.SX.sym("q", len(movable))
    base = BASE if with_frames else np.eye(4)
    tool = TOOL if with_frames else None
    kin = robot_kinematics(robot.chain(tip), q, base, tool)
    f = ca.Function("fk", [q], [kin.pose, kin.jacobian])

    pm = pinocchio.buildModelFromUrdf(str(path))
    pd = pm.createData()
    fid = pm.getFrameId(tip)
    idx_q = [pm.idx_qs[pm.getJointId(j.name)] for j in movable]
    idx_v = [pm.idx_vs[pm.getJointId(j.name)] for j in movable]
    t_tip_tool = np.eye(4) if tool is None else tool
    ad_tool_tip = _adjoint(np.linalg.inv(t_tip_tool))
    rng = np.random.default_rng(7)
    lower = np.array([max(j.lower, -np.pi) for j in movable])
    upper = np.array([min(j.upper, np.pi) for j in movable])
    worst_pose = worst_jac = 0.0
    for _ in range(25):
        qv = rng.uniform(lower, upper)
        qfull = pinocchio.neutral(pm)
        qfull[idx_q] = qv
        pinocchio.framesForwardKinematics(pm, pd, qfull)
        pinocchio.computeJointJacobians(pm, pd, qfull)
        t_ref = base @ pd.oMf[fid].homogeneous @ t_tip_tool
        j_ref = ad_tool_tip @ pinocchio.getFrameJacobian(pm, pd, fid, pinocchio.LOCAL)[:, idx_v]
        t_got, j_got = (np.asarray(x) for x in f(qv))
        worst_pose = max(worst_pose, float(np.abs(t_got - t_ref).max()))
        worst_jac = max(worst_jac, float(np.abs(j_got - j_ref).max()))
    assert worst_pose <= 1e-10, worst_pose
    assert worst_jac <= 1e-10, worst_jac


def test_lwr_chain_has_seven_revolute_joints() -> None:
    robot = read_urdf(BUILTIN_ROBOTS["lwr"])
    movable = robot.movable("lwr_link_ee")
    assert [j.kind for j in movable] == ["revolute"] * 7
    assert all(np.isfinite(j.lower) and np.isfinite(j.upper) and j.effort > 0 for j in movable)
