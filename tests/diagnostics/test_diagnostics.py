"""Well-posedness checks on specs made to be clean, singular, conflicting or under-constrained."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.diagnostics import Report, check_model, format_report
from itasc_spec.model.analysis import analyse_rows
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, run_cli

GOOD = CYLINDER_SPEC.read_text(encoding="utf-8")
NOMINAL_Q = "[0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]"


def _mutate(text: str, *pairs: tuple[str, str]) -> str:
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def _check(path: Path, q: np.ndarray | None = None) -> Report:
    return check_model(itasc_spec.load(path), q)


def _codes(report: Report, severity: str | None = None) -> list[str]:
    return [f.code for f in report.findings if severity is None or f.severity == severity]


def _line_of(path: Path, needle: str) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    exact = [i for i, ln in enumerate(lines, 1) if ln.rstrip() == needle]
    return exact[0] if exact else next(i for i, ln in enumerate(lines, 1) if needle in ln)


def _tool_position(model: itasc_spec.Model) -> list[float]:
    """World position of the tool at nominal_q, from the model's own kinematics."""
    import casadi as ca

    q = ca.SX.sym("q", model.n)
    pose = ca.Function("pose", [q], [model.kinematics(q, "tool").pose])
    return np.asarray(pose(model.spec.robot.nominal_q))[:3, 3].tolist()


@pytest.fixture(scope="module")
def singular_text() -> str:
    """The cylinder spec with its axis through the nominal tool position (r = 0) and the warm
    start at r = 0: J_f is singular there, theta and gamma turn the tool about the same axis."""
    x, y, _ = _tool_position(itasc_spec.load(CYLINDER_SPEC))
    return _mutate(
        GOOD,
        ("pose: {xyz: [-1, 0, 0.5]", f"pose: {{xyz: [{x!r}, {y!r}, 0.5]"),
        ("r: -0.45,", "r: 0,"),
    )


# --- the clean spec -------------------------------------------------------------------------------


def test_clean_cylinder_has_no_errors_or_warnings() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    report = check_model(model)
    assert report.errors == [] and report.warnings == [], format_report(report)
    assert report.blocking(strict=True) is None
    (task,) = report.tasks
    assert task.residual < 1e-10 and 1.0 / task.ratio < 20
    assert report.a_rank == 6 and report.drift_dim == 0 and report.self_motion_dim == 1
    assert _codes(report) == ["self-motion"]  # the LWR's elbow: 7 joints, 6 outputs
    assert report.c_y is not None and np.all(np.linalg.eigvalsh(report.c_y) > 0)


def test_joints_without_a_velocity_limit_are_an_info(tmp_path: Path) -> None:
    """A URDF without <limit velocity> on joints 2 and 4: `check` says those joints are never
    flagged, and robot.velocity_limits silences it."""
    import re

    from itasc_spec.robots import BUILTIN_ROBOTS

    urdf = BUILTIN_ROBOTS["lwr"].read_text(encoding="utf-8")
    for joint in ("lwr_joint_2", "lwr_joint_4"):
        start = urdf.index(f'<joint name="{joint}"')
        end = urdf.index("</joint>", start)
        body = re.sub(r'\s*velocity="[^"]*"', "", urdf[start:end])
        urdf = urdf[:start] + body + urdf[end:]
    (tmp_path / "lwr_no_vel.urdf").write_text(urdf, encoding="utf-8")
    text = _mutate(GOOD, ("urdf: lwr", "urdf: lwr_no_vel.urdf"))
    report = _check(_write(tmp_path, "no_vel", text))
    (finding,) = [f for f in report.findings if f.code == "no-velocity-limit"]
    assert finding.severity == "info" and finding.subjects == ("lwr_joint_2", "lwr_joint_4")
    assert finding.key == "robot.velocity_limits" and "VELOCITY_LIMIT" in finding.message
    limited = _mutate(text, ("  joint_stiffness:", "  velocity_limits: 2.0\n  joint_stiffness:"))
    assert "no-velocity-limit" not in _codes(_check(_write(tmp_path, "limited", limited)))


def test_stiffness_and_damping_estimates_are_eqs_27_28() -> None:
    model = itasc_spec.load(CYLINDER_SPEC, {"h": "force"})
    report = check_model(model)
    inputs = model.default_inputs()
    c_y = np.asarray(model.analysis_function()(**inputs)["C_y"])
    np.testing.assert_allclose(report.c_y, c_y, rtol=1e-9, atol=1e-15)
    want = analyse_rows(model.rows, c_y, inputs["w"], inputs["kp"])
    got = {r.row.name: r for r in report.rows}
    for w in want:
        r = got[w.row.name]
        assert r.weight == w.weight and r.kp == w.kp
        for a, b in ((r.stiffness, w.stiffness), (r.damping, w.damping)):
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-9)
    h, theta, r_ = got["h"], got["theta"], got["r"]
    assert h.stiffness == 0.0 and h.damping == pytest.approx(1.0 / (5.0 * h.compliance))  # eq. 28
    assert theta.stiffness == pytest.approx(0.2 / (0.8 * theta.compliance))  # eq. 27, w = 0.8
    assert math.isinf(r_.stiffness) and math.isnan(r_.damping)  # position
    text = format_report(report)
    assert "N·s/m" in text and f"{h.damping:.4g}" in text and f"{theta.stiffness:.4g}" in text


def test_two_task_spec_reports_its_free_yaw_as_drift() -> None:
    report = _check(TWO_TASK_SPEC)
    assert report.errors == []
    (drift,) = [f for f in report.findings if f.code == "drift"]
    assert drift.severity == "warning" and "orient.yaw" in drift.subjects
    assert report.drift_dim == 1 and report.self_motion_dim == 0
    free = {f.key: f.subjects for f in report.findings if f.code == "free-coords"}
    assert free["tasks[1].outputs"] == ("orient.x", "orient.y", "orient.z", "orient.yaw")


# --- singular J_f ---------------------------------------------------------------------------------


def test_singular_cylinder_names_r_equal_zero(tmp_path: Path, singular_text: str) -> None:
    path = _write(tmp_path, "singular", singular_text)
    report = _check(path)
    (err,) = report.errors
    assert err.code == "jf-singular" and err.key == "tasks[0]"
    assert "r = 0" in err.message and "cyl.r" in err.subjects
    assert "theta and gamma" in err.message  # the null direction of J_f at r = 0
    assert err.loc.file == str(path) and err.loc.line == _line_of(path, "  - name: cyl")
    assert report.tasks[0].ratio < 1e-10 and abs(report.tasks[0].chi[2]) < 1e-9
    assert report.rows == [] and report.a is None  # nothing downstream of a singular J_f
    assert err.one_line().startswith(f"{path}:{err.loc.line}:")


def test_ill_conditioned_near_r_zero_is_a_warning(tmp_path: Path) -> None:
    """Axis 1 cm from the tool: r = ±0.01, J_f badly conditioned but invertible."""
    x, y, _ = _tool_position(itasc_spec.load(CYLINDER_SPEC))
    text = _mutate(
        GOOD,
        ("pose: {xyz: [-1, 0, 0.5]", f"pose: {{xyz: [{x - 0.002!r}, {y!r}, 0.5]"),
        ("r: -0.45,", "r: -0.002,"),
    )
    report = _check(_write(tmp_path, "near", text))
    assert report.errors == []
    (warn,) = [f for f in report.warnings if f.code == "jf-ill-conditioned"]
    assert warn.message.startswith("J_f of task 'cyl' is ill-conditioned at r = -0.002")


def test_gimbal_lock_names_the_middle_angle(tmp_path: Path) -> None:
    """A world task with z-x-z Euler angles: the tool points down, so tilt ≈ π (gimbal lock)."""
    text = f"""name: gimbal
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {{xyz: [0, 0, 0.1]}}
  joint_stiffness: 1000
  nominal_q: {NOMINAL_Q}
tasks:
  - name: pose
    o1: world
    o2: tool
    vkc:
      - {{type: trans_x, coord: x}}
      - {{type: trans_y, coord: y}}
      - {{type: trans_z, coord: z}}
      - {{type: rot_z, coord: yaw}}
      - {{type: rot_x, coord: tilt}}
      - {{type: rot_z, coord: spin}}
    warm_start: {{x: -0.55, y: 0, z: 0.45, yaw: 0, tilt: 3.1, spin: 0}}
    outputs:
      - {{coord: z, mode: position}}
"""
    report = _check(_write(tmp_path, "gimbal", text))
    (warn,) = [f for f in report.findings if f.code.startswith("jf-")]
    assert warn.code == "jf-ill-conditioned"  # 0.0016 rad from the lock (nominal_q's pitch)
    assert "at tilt = 3.14" in warn.message and "yaw and spin" in warn.message


def test_check_at_another_q(tmp_path: Path, singular_text: str) -> None:
    """--q moves the tool off the axis: J_f is regular at the closed loop, but the controller's
    own Newton steps cannot start from the warm start r = 0 (J_f singular there)."""
    path = _write(tmp_path, "singular", singular_text)
    q = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 1.4, 0.0])
    report = _check(path, q)
    assert "jf-singular" not in _codes(report)
    (err,) = report.errors
    assert err.code == "warm-start" and err.key == "tasks[0].warm_start"
    np.testing.assert_array_equal(report.q, q)


# --- conflicting and unconstrained outputs --------------------------------------------------

WORLD_POSE = """  - name: {name}
    o1: world
    o2: tool
    vkc:
      - {{type: trans_x, coord: x{s}}}
      - {{type: trans_y, coord: y{s}}}
      - {{type: trans_z, coord: z{s}}}
      - {{type: rot_z, coord: yaw{s}}}
      - {{type: rot_y, coord: pitch{s}}}
      - {{type: rot_x, coord: roll{s}}}
    warm_start: {{x{s}: -0.55, y{s}: 0, z{s}: 0.45, yaw{s}: 3.1416, pitch{s}: 0, roll{s}: 3.1416}}
    outputs:
"""


def _two_world_tasks(second_z_mode: str) -> str:
    first = WORLD_POSE.format(name="pose", s="") + "".join(
        f"      - {{coord: {c}, mode: position}}\n" for c in ("x", "y", "z", "yaw", "pitch", "roll")
    )
    second = WORLD_POSE.format(name="height", s="2") + f"      - {{coord: z2, {second_z_mode}}}\n"
    return f"""name: conflict
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {{xyz: [0, 0, 0.1]}}
  joint_stiffness: 1000
  nominal_q: {NOMINAL_Q}
tasks:
{first}{second}"""


def test_two_world_tasks_controlling_z_conflict(tmp_path: Path) -> None:
    path = _write(tmp_path, "conflict", _two_world_tasks("mode: position"))
    report = _check(path)
    assert report.errors == [] and report.a_rank == 6
    (conflict,) = [f for f in report.findings if f.code == "a-conflict"]
    assert conflict.severity == "warning" and set(conflict.subjects) == {"pose.z", "height.z2"}
    assert "pose.z − height.z2" in conflict.message
    assert conflict.key == "tasks[1].outputs[0]"
    assert conflict.loc.line == _line_of(path, "{coord: z2,")
    (cy,) = [f for f in report.findings if f.code == "cy-not-pd"]
    assert cy.severity == "info"  # position only: eq. 25 does not use C_y there
    assert report.blocking() is None and report.blocking(strict=True) is conflict


def test_force_on_a_conflicting_direction_is_an_error(tmp_path: Path) -> None:
    report = _check(_write(tmp_path, "conflict_force", _two_world_tasks("mode: force")))
    (err,) = report.errors
    assert err.code == "cy-not-pd" and "height.z2" in err.message
    assert set(err.subjects) == {"pose.z", "height.z2"} and err.key == "tasks[1].outputs[0]"


def test_under_constrained_cylinder_reports_free_directions(tmp_path: Path) -> None:
    text = GOOD
    for c in ("r", "alpha", "beta", "gamma"):
        text = _mutate(text, (f"      - {{coord: {c}, mode: position}}\n", ""))
    path = _write(tmp_path, "under", text)
    report = _check(path)
    assert report.errors == []
    assert report.a_rank == 2 and report.drift_dim == 4 and report.self_motion_dim == 1
    (drift,) = [f for f in report.warnings if f.code == "drift"]
    assert set(drift.subjects) == {"cyl.r", "cyl.alpha", "cyl.beta", "cyl.gamma"}
    assert drift.message.startswith("4 task-space directions that no output constrains")
    (free,) = [f for f in report.findings if f.code == "free-coords"]
    assert free.subjects == ("cyl.r", "cyl.alpha", "cyl.beta", "cyl.gamma")


def test_stretched_arm_is_robot_singular(tmp_path: Path) -> None:
    text = _two_world_tasks("mode: position").split("  - name: height")[0]
    text = _mutate(
        text,
        (NOMINAL_Q, "[0, 0, 0, 0, 0, 0, 0]"),
        ("{x: -0.55, y: 0, z: 0.45, yaw: 3.1416, pitch: 0, roll: 3.1416}", "{z: 1.2}"),
    )
    report = _check(_write(tmp_path, "stretched", text))
    assert "robot-singular" in _codes(report, "warning")
    stuck = {f.subjects[0] for f in report.findings if f.code == "a-output-stuck"}
    assert stuck == {"pose.y", "pose.z", "pose.roll"}  # joints 2, 4, 6 turn about y
    assert report.a_rank == 3


# --- the command line -----------------------------------------------------------------------------


def test_check_command_on_the_clean_spec() -> None:
    proc = run_cli("check", str(CYLINDER_SPEC))
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    assert "0 error(s), 0 warning(s)" in proc.stdout
    assert "cond(J_f)" in proc.stdout and "stiffness" in proc.stdout
    theta = next(ln for ln in proc.stdout.splitlines() if "cyl.theta " in ln)
    assert theta.split()[-2] == "N·m/rad"  # its stiffness; no damping in impedance


def test_check_and_compile_of_the_singular_spec(tmp_path: Path, singular_text: str) -> None:
    path = _write(tmp_path, "singular", singular_text)
    line = _line_of(path, "  - name: cyl")
    proc = run_cli("check", str(path))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (err,) = proc.stderr.splitlines()
    assert err.startswith(f"error: {path}:{line}:") and "tasks[0]: J_f" in err and "r = 0" in err
    assert "1 error(s)" in proc.stdout
    out = tmp_path / "out"
    proc = run_cli("compile", str(path), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr.splitlines() == [err]
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == [path.name]


def test_compile_prints_warnings_and_strict_makes_them_fatal(tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = run_cli("compile", str(TWO_TASK_SPEC), "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    (warn,) = proc.stderr.splitlines()
    assert warn.startswith(f"warning: {TWO_TASK_SPEC}:") and "orient.yaw" in warn
    assert out.is_dir()
    strict_out = tmp_path / "strict"
    proc = run_cli("compile", str(TWO_TASK_SPEC), "--out", str(strict_out), "--strict")
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (err,) = proc.stderr.splitlines()
    assert err == "error: " + warn.removeprefix("warning: ")
    assert not strict_out.exists()
    assert run_cli("check", str(TWO_TASK_SPEC), "--strict").returncode == 2
    assert run_cli("check", str(TWO_TASK_SPEC)).returncode == 0


def test_check_command_validates_q() -> None:
    proc = run_cli("check", str(CYLINDER_SPEC), "--q", "0", "1")
    assert proc.returncode == 2 and "--q" in proc.stderr and "Traceback" not in proc.stderr
