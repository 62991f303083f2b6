"""The example specs of ``specs/examples/`` (a Panda press, a Panda press with an elbow task, a
UR5 on a pipe with a joint-space posture task; their URDFs resolved as ``example-robot-data:``):
each checks without a warning (``check --strict``) and compiles to every target; the C library
and the FMU start on the model's branch and step as the CasADi Function does."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends import casadi as casadi_backend
from itasc_spec.backends import fmu as fmubackend
from itasc_spec.backends.fmu.controller import FmuController
from itasc_spec.diagnostics import check_model
from itasc_spec.diagnostics.path import check_path, read_q_csv
from reference import numpy_controller as ref
from tests.conftest import SPECS, evaluate, random_state, ref_problem, run_cli

EXAMPLES = SPECS / "examples"
FILES = sorted(EXAMPLES.glob("*.yaml"))


def test_the_examples_are_there() -> None:
    assert [f.stem for f in FILES] == ["panda_press", "panda_two_task", "ur5_surface"]
    for f in FILES:
        assert "urdf: example-robot-data:" in f.read_text(encoding="utf-8")


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_example_checks_clean(path: Path) -> None:
    res = run_cli("check", str(path), "--strict")
    assert res.returncode == 0, res.stderr
    assert re.search(r"\n0 error\(s\), 0 warning\(s\), \d+ note\(s\)$", res.stdout.rstrip())
    report = check_model(itasc_spec.load(path))
    assert report.failures(strict=True) == []
    assert all(st.residual <= 1e-12 for st in report.tasks)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_example_compiles_to_every_target(path: Path, tmp_path: Path) -> None:
    model = itasc_spec.load(path)
    casadi_backend.emit(model, tmp_path / "casadi")
    cbackend.emit(model, tmp_path / "c")
    fmubackend.emit(model, tmp_path / "fmu")
    lib = cbackend.load(tmp_path / "c")
    q0 = np.array(model.spec.robot.nominal_q)
    chi = model.closed_chi(q0)
    np.testing.assert_array_equal(lib.controller().chi_f, chi)
    fmu_out = FmuController(tmp_path / "fmu" / f"{model.spec.name}.fmu").outputs_now()
    np.testing.assert_array_equal(fmu_out["chi_f"], chi)
    problem, rng = ref_problem(model), np.random.default_rng(13)
    for inputs in [
        model.default_inputs(),
        *(random_state(model, problem, rng, 0.1) for _ in range(3)),
    ]:
        want = evaluate(model, inputs)
        got = lib(**inputs)
        for name in ("qdot_d", "chi_f", "y", "tau_y", "C_y", "A"):
            scale = max(1.0, float(np.abs(want[name]).max()))
            assert float(np.abs(got[name] - want[name]).max()) <= 1e-12 * scale, name


def test_the_press_starts_on_the_true_roll() -> None:
    model = itasc_spec.load(EXAMPLES / "panda_press.yaml")
    chi = model.closed_chi(np.array(model.spec.robot.nominal_q))
    assert abs(abs(chi[5]) - math.pi) < 1e-6  # the warm start says roll = 0: π is found


def test_pressing_down_is_a_negative_tau_y_d() -> None:
    """docs/spec.md's sign convention on the press: tau_y_d < 0 along the table's z moves the
    pad down in free space, and the force the pad then exerts pushing down reads tau_y < 0."""
    model = itasc_spec.load(EXAMPLES / "panda_press.yaml")
    x = model.default_inputs()
    z = [r.name for r in model.rows].index("z")
    tau_y_d = np.zeros(model.m)
    tau_y_d[z] = -10.0  # press with 10 N
    out = model.step(**{**x, "tau_y_d": tau_y_d})
    kp = model.rows[z].kp
    assert out["ydot_d"][z] < 0 and np.isclose(out["ydot_d"][z], kp * out["C_y"][z] @ tau_y_d)
    # the table pushes back up on the pad with 10 N: the joint torques of that wrench
    problem = ref_problem(model)
    _, j_r = ref.robot_pose_jacobian(problem, x["q"], 0)
    t_w_o2, _ = ref.robot_pose_jacobian(problem, x["q"], 0)
    up_in_o2 = t_w_o2[:3, :3].T @ np.array([0.0, 0.0, 10.0])
    tau_ext = j_r.T @ np.concatenate([up_in_o2, np.zeros(3)])
    out = model.step(**{**x, "tau_ext": tau_ext})
    np.testing.assert_allclose(out["tau_y"][z], -10.0, rtol=1e-9)


def test_the_ur5_path_is_clean() -> None:
    model = itasc_spec.load(EXAMPLES / "ur5_surface.yaml")
    path = read_q_csv(model, EXAMPLES / "ur5_surface_path.csv")
    assert len(path.lines) == 13
    report = check_path(model, path)
    assert report.failures(strict=True) == []
