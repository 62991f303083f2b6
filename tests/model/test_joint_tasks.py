"""Joint-space tasks (issue 10 §4): a posture task on named joints, written without o1, o2 or a
VKC. Its outputs are rows of A = e_jᵀ in file order, it adds no loop (χ_f, J_vkc and the
closure residual are over the loop tasks only), and the step matches the NumPy reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.errors import SpecError
from reference import numpy_controller as ref
from tests.conftest import TWO_TASK_SPEC, evaluate, random_state, ref_problem, run_cli

POSTURE = """  - name: posture
    description: the elbow and a wrist joint near nominal_q, the wrist softly
    outputs:
      - {joint: lwr_joint_3, mode: position, kp: 2}
      - {joint: lwr_joint_5, mode: impedance, weight: 0.5}
"""


def _posture_spec(tmp_path: Path, task: str = POSTURE) -> Path:
    """two_task_lwr with its joint output moved into a joint-space task between its tasks."""
    text = TWO_TASK_SPEC.read_text(encoding="utf-8")
    joint_out = "      - {joint: lwr_joint_3, mode: position, kp: 2}\nsolver:"
    assert text.count(joint_out) == 1 and text.count("  - name: orient\n") == 1
    text = text.replace(joint_out, "solver:").replace(
        "  - name: orient\n", task + "  - name: orient\n"
    )
    path = tmp_path / "posture.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_rows_in_file_order_and_no_loop(tmp_path: Path) -> None:
    model = itasc_spec.load(_posture_spec(tmp_path))
    spec = model.spec
    assert [t.joint_space for t in spec.tasks] == [False, True, False]
    assert [t.name for t in spec.loop_tasks] == ["cyl", "orient"]
    assert model.n_tasks == 2
    assert [f"{r.task}.{r.name}" for r in model.rows] == [
        "cyl.h",
        "cyl.theta",
        "cyl.r",
        "posture.joint:lwr_joint_3",
        "posture.joint:lwr_joint_5",
        "orient.pitch",
        "orient.roll",
    ]
    shapes = {s.name: s.shape for s in (*model.inputs, *model.outputs)}
    assert shapes["chi_f_guess"] == shapes["chi_f"] == (12, 1)
    assert shapes["closure_residual"] == (2, 1)
    inputs = model.default_inputs()
    out = evaluate(model, inputs)
    q = inputs["q"]
    np.testing.assert_array_equal(out["A"][3], np.eye(7)[2])
    np.testing.assert_array_equal(out["A"][4], np.eye(7)[4])
    assert out["y"][3, 0] == q[2] and out["y"][4, 0] == q[4]
    tau = np.arange(1.0, 8.0)
    out = evaluate(model, {**inputs, "tau_ext": tau})
    assert out["tau_y"][3, 0] == -tau[2] and out["tau_y"][4, 0] == -tau[4]


def test_step_matches_reference(tmp_path: Path) -> None:
    model = itasc_spec.load(_posture_spec(tmp_path), limits=False)  # eq. 8 itself
    problem = ref_problem(model)
    assert len(problem.tasks) == 2 and [o.task for o in problem.outputs][3:5] == [None, None]
    rng = np.random.default_rng(31)
    worst = 0.0
    for _ in range(30):
        inputs = random_state(model, problem, rng)
        got = evaluate(model, inputs)
        want = ref.reference_step(problem, inputs, closure_iterations=4)
        for name in ("qdot_d", "chi_f", "y", "ydot_d", "tau_y", "C_y"):
            g = got[name].reshape(np.shape(want[name]))
            scale = max(1.0, float(np.abs(want[name]).max()))
            worst = max(worst, float(np.abs(g - want[name]).max()) / scale)
    assert worst <= 1e-9, worst


def test_mode_override_reaches_a_joint_task(tmp_path: Path) -> None:
    model = itasc_spec.load(_posture_spec(tmp_path), {"posture.joint:lwr_joint_3": "force"})
    assert model.rows[3].mode.value == "force" and model.rows[3].weight == 1.0


@pytest.mark.parametrize(
    ("task", "key", "fragment"),
    [
        (
            POSTURE.replace("{joint: lwr_joint_5,", "{coord: h,"),
            "tasks[1].outputs[1].coord",
            "this task has no VKC (a joint-space task): its outputs are joints",
        ),
        (
            POSTURE.replace("    outputs:", "    o1: world\n    outputs:"),
            "tasks[1].o2",
            "missing required key",
        ),
        (
            POSTURE.replace("lwr_joint_5", "lwr_joint_9"),
            "tasks[1].outputs[1].joint",
            "joint 'lwr_joint_9' is not a movable joint",
        ),
    ],
    ids=["coord-output", "o1-without-the-rest", "unknown-joint"],
)
def test_bad_joint_tasks(tmp_path: Path, task: str, key: str, fragment: str) -> None:
    with pytest.raises(SpecError) as info:
        itasc_spec.load(_posture_spec(tmp_path, task))
    errors = getattr(info.value, "errors", (info.value,))
    assert any(e.key == key and fragment in e.message for e in errors), [
        e.one_line() for e in errors
    ]


def test_a_spec_of_joint_tasks_only_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "posture_only.yaml"
    path.write_text(
        "name: posture_only\n"
        "robot: {urdf: lwr, tip: lwr_link_ee, joint_stiffness: 1000}\n"
        "tasks:\n" + POSTURE,
        encoding="utf-8",
    )
    res = run_cli("check", str(path))
    assert res.returncode == 2 and res.stdout == ""
    (line,) = res.stderr.splitlines()
    assert line.startswith(f"error: {path}:3:1: tasks: every task is a joint-space task"), line
