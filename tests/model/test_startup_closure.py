"""The start-up closure finds the true branch (issue 10 §1), checked against Pinocchio's pose.

For every rotation order of a six-primitive VKC (the twelve Euler sequences after three
translations, the paper's cylinder with four rotations, spherical coordinates with five), an
object is placed so that T_o1_o2 at nominal_q is a generic pose; the true coordinates are
recovered from Pinocchio's pose of the tool by closed-form geometry (scipy's Euler angles), and
the spec's warm start is put off by π on each rotation coordinate in turn. The search must
close on the truth (angles modulo 2π). A π error must read π in the step's residual, and a
false branch must never count as closed.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio
import pytest
from scipy.spatial.transform import Rotation

import itasc_spec
from itasc_spec.errors import SpecError
from reference import numpy_controller as ref
from tests.conftest import ref_problem

LWR_URDF = Path(itasc_spec.__file__).parent / "robots" / "lwr.urdf"
NOMINAL_Q = [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
TOOL = (0.0, 0.0, 0.1)
EULER = [a + b + c for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c]
CARTESIAN = ["trans_x", "trans_y", "trans_z"]
ORDERS: dict[str, list[str]] = {
    **{f"euler_{s}": [*CARTESIAN, *(f"rot_{a}" for a in s)] for s in EULER},
    "cylinder": ["trans_z", "rot_z", "trans_y", "rot_x", "rot_y", "rot_z"],
    "spherical": ["rot_z", "rot_y", "trans_x", "rot_x", "rot_y", "rot_z"],
}


def _tool_pose(q: list[float]) -> np.ndarray:
    """T_w_tool at q, by Pinocchio (the tool 0.1 m along the flange's z)."""
    model = pinocchio.buildModelFromUrdf(str(LWR_URDF))
    data = model.createData()
    frame = model.getFrameId("lwr_link_ee")
    pinocchio.framesForwardKinematics(model, data, np.array(q))
    t_tip = np.array(data.oMf[frame].homogeneous)
    t_tool = np.eye(4)
    t_tool[:3, 3] = TOOL
    return t_tip @ t_tool


def _euler(seq: str, rot: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with rot = R_seq[0](a) R_seq[1](b) R_seq[2](c) (intrinsic)."""
    return Rotation.from_matrix(rot).as_euler(seq.upper())


def _truth(order: str, t_o1_o2: np.ndarray) -> np.ndarray:
    """The coordinates of T_o1_o2 on the branch with r, d > 0 and scipy's middle angle."""
    p, rot = t_o1_o2[:3, 3], t_o1_o2[:3, :3]
    if order.startswith("euler_"):
        return np.r_[p, _euler(order.removeprefix("euler_"), rot)]
    if order == "cylinder":  # p = (−r sin θ, r cos θ, h)
        theta = math.atan2(-p[0], p[1])
        r = math.hypot(p[0], p[1])
        rest = Rotation.from_euler("Z", theta).as_matrix().T @ rot
        return np.r_[p[2], theta, r, _euler("xyz", rest)]
    # spherical: p = R_z(a) R_y(b) (d, 0, 0)
    a = math.atan2(p[1], p[0])
    b = math.atan2(-p[2], math.hypot(p[0], p[1]))
    rest = Rotation.from_euler("ZY", [a, b]).as_matrix().T @ rot
    return np.r_[a, b, np.linalg.norm(p), _euler("xyz", rest)]


def _generic_pose(order: str, rng: np.random.Generator) -> np.ndarray:
    """A random T_o1_o2 away from the VKC's singularities (middle angles off ±π/2 and 0)."""
    while True:
        t = np.eye(4)
        t[:3, :3] = Rotation.random(random_state=rng).as_matrix()
        t[:3, 3] = rng.uniform(-0.6, 0.6, 3)
        chi = _truth(order, t)
        rot = chi[[i for i, p in enumerate(ORDERS[order]) if p.startswith("rot")]]
        mids = [abs(math.sin(x)) for x in rot] + [abs(math.cos(x)) for x in rot]
        if min(mids) > 0.2 and min(abs(chi[i]) for i, p in enumerate(ORDERS[order]) if
                                     p.startswith("trans")) > 0.1:  # fmt: skip
            return t


def _spec(tmp: Path, order: str, t_w_o1: np.ndarray, warm: np.ndarray) -> Path:
    prims = ORDERS[order]
    coords = [f"c{i}" for i in range(6)]
    rpy = Rotation.from_matrix(t_w_o1[:3, :3]).as_euler("xyz")  # R = Rz(yaw) Ry(pitch) Rx(roll)
    vkc = "\n".join(
        f"      - {{type: {p}, coord: {c}}}" for p, c in zip(prims, coords, strict=True)
    )
    ws = ", ".join(f"{c}: {float(v)!r}" for c, v in zip(coords, warm, strict=True))
    text = f"""name: startup_{order}
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {{xyz: {list(TOOL)}, rpy: [0, 0, 0]}}
  joint_stiffness: 1000
  nominal_q: {NOMINAL_Q}
objects:
  - name: target
    pose: {{xyz: {[float(x) for x in t_w_o1[:3, 3]]}, rpy: {[float(x) for x in rpy]}}}
tasks:
  - name: t
    o1: target
    o2: tool
    vkc:
{vkc}
    warm_start: {{{ws}}}
    outputs:
      - {{coord: c0, mode: position}}
"""
    path = tmp / f"{order}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _same_branch(prims: list[str], a: np.ndarray, b: np.ndarray) -> float:
    """max |a − b|, rotation coordinates modulo 2π."""
    d = a - b
    for i, p in enumerate(prims):
        if p.startswith("rot"):
            d[i] = math.remainder(d[i], 2 * math.pi)
    return float(np.max(np.abs(d)))


@pytest.mark.parametrize("order", list(ORDERS))
def test_warm_start_off_by_pi_closes_on_the_true_branch(order: str, tmp_path: Path) -> None:
    rng = np.random.default_rng(sum(map(ord, order)))
    prims = ORDERS[order]
    t_o1_o2 = _generic_pose(order, rng)
    t_w_o1 = _tool_pose(NOMINAL_Q) @ np.linalg.inv(t_o1_o2)
    first = itasc_spec.load(_spec(tmp_path, order, t_w_o1, np.zeros(6)))
    # the object's pose as the spec states it (rounded through rpy), so the truth is exact
    t_w_o1 = first.spec.objects[0].pose.matrix()
    truth = _truth(order, np.linalg.inv(t_w_o1) @ _tool_pose(NOMINAL_Q))
    np.testing.assert_allclose(ref.vkc_pose(prims, truth), np.linalg.inv(t_w_o1) @
                               _tool_pose(NOMINAL_Q), atol=1e-12)  # fmt: skip
    rotations = [i for i, p in enumerate(prims) if p.startswith("rot")]
    warm_starts = [truth + rng.normal(0, 0.2, 6)]
    for i in rotations:
        off = truth.copy()
        off[i] += math.pi
        warm_starts.append(off)
    for warm in warm_starts:
        model = itasc_spec.load(_spec(tmp_path, order, t_w_o1, warm))
        result = model.close_at_startup(np.array(NOMINAL_Q))
        assert result.closed.all() and result.residual[0] <= 1e-12, (warm, result)
        assert _same_branch(prims, result.chi, truth) < 1e-9, (warm, result.chi, truth)
        # the chosen coordinates are within π of the warm start
        assert all(abs(result.chi[i] - warm[i]) <= math.pi + 1e-12 for i in rotations)


def test_a_pi_rotation_error_is_pi_and_never_converged(tmp_path: Path) -> None:
    """The false branch of issue 10 (roll = 0 when the true roll is π): the step's residual
    there is π, so CLOSURE_NOT_CONVERGED holds the step; the search starts on roll = π."""
    order = "euler_zyx"
    t_o1_o2 = np.eye(4)
    t_o1_o2[:3, :3] = Rotation.from_euler("x", math.pi).as_matrix()  # tool down, table z up
    t_o1_o2[:3, 3] = [0.05, -0.02, 0.2]
    t_w_o1 = _tool_pose(NOMINAL_Q) @ np.linalg.inv(t_o1_o2)
    model = itasc_spec.load(_spec(tmp_path, order, t_w_o1, np.zeros(6)))
    q0 = np.array(NOMINAL_Q)
    false = np.r_[t_o1_o2[:3, 3], 0.0, 0.0, 0.0]
    inputs = {**model.default_inputs(q0), "chi_f_guess": false}
    out = model.step_function()(**inputs)
    assert abs(float(out["closure_residual"]) - math.pi) < 1e-6
    problem = ref_problem(model)
    expected = ref.reference_step(problem, inputs, model.spec.solver.closure_iterations)
    assert abs(float(out["closure_residual"]) - expected["closure_residual"][0]) < 1e-9
    chi = model.closed_chi(q0)
    assert abs(abs(chi[5]) - math.pi) < 1e-9 and np.allclose(chi[3:5], 0.0, atol=1e-9), chi


def test_no_branch_closes_is_a_located_error(tmp_path: Path) -> None:
    """When no seed closes (here: a configuration that is not finite, as a corrupted q would
    be), the search reports it as a located error naming the task instead of returning χ."""
    path = tmp_path / "unclosed.yaml"
    path.write_text(
        """name: unclosed
robot:
  {urdf: lwr, tip: lwr_link_ee, joint_stiffness: 1000, nominal_q: [0, 0.42, 0, -1.27, 0, 1.45, 0]}
tasks:
  - name: far
    o1: world
    o2: lwr_link_ee
    vkc:
      - {type: trans_x, coord: x}
      - {type: trans_y, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_x, coord: a}
      - {type: rot_y, coord: b}
      - {type: rot_z, coord: c}
    outputs:
      - {coord: x, mode: position}
""",
        encoding="utf-8",
    )
    model = itasc_spec.load(path)
    with pytest.raises(SpecError, match=r"unclosed.yaml:\d+:\d+: tasks\[0\]\.warm_start.*'far'"):
        model.closed_chi(np.full(model.n, np.nan))
