"""Every backend starts on the same branch (issue 10 §1): the CasADi model's start-up search,
``NAME_init``/``NAME_close_loop`` of the C library and the FMU's initialisation give χ_f bit for
bit, also where the warm start lies on the false π branch; a state on that branch is held."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends import fmu as fmubackend
from itasc_spec.backends.c.config import Status
from itasc_spec.backends.fmu.controller import FmuController
from tests.conftest import CYLINDER_SPEC

PRESS = """name: press_down
robot:
  urdf: lwr
  tip: lwr_link_ee
  tool: {xyz: [0, 0, 0.1], rpy: [0, 0, 0]}
  joint_stiffness: 1000
  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
objects:
  - name: table
    pose: {xyz: [XYZ], rpy: [0, 0, YAW]}
    compliance: [0, 0, 1.0e-4, 0, 0, 0]
tasks:
  - name: press
    o1: table
    o2: tool
    vkc:
      - {type: trans_x, coord: x}
      - {type: trans_y, coord: y}
      - {type: trans_z, coord: z}
      - {type: rot_z, coord: yaw}
      - {type: rot_y, coord: pitch}
      - {type: rot_x, coord: roll}
    outputs:
      - {coord: x, mode: position}
      - {coord: y, mode: position}
      - {coord: z, mode: force}
      - {coord: roll, mode: position}
      - {coord: pitch, mode: position}
      - {coord: yaw, mode: position}
"""


def _press_spec(tmp: Path) -> Path:
    """The issue's case: the tool points down at a table whose frame has z up, and no
    warm_start, so χ = 0 is the false branch roll = 0 (the true roll is ±π)."""
    probe = tmp / "probe.yaml"
    probe.write_text(PRESS.replace("XYZ", "0, 0, 0").replace("YAW", "0"), encoding="utf-8")
    model = itasc_spec.load(probe)
    q0 = np.array(model.spec.robot.nominal_q)
    chi = model.closed_chi(q0)  # the table at the world origin: find the tool's pose there
    rot = Rotation.from_euler("ZYX", chi[3:]).as_matrix()
    assert np.allclose(rot @ [0, 0, 1], [0, 0, -1], atol=1e-2)  # the tool points down
    heading = math.atan2(rot[1, 0], rot[0, 0])  # of the tool's x axis: the table's yaw
    xyz = chi[:3] - np.array([0.05, -0.03, 0.2])  # table 0.2 m below the tool
    text = PRESS.replace("XYZ", ", ".join(repr(float(v)) for v in xyz))
    path = tmp / "press_down.yaml"
    path.write_text(text.replace("YAW", repr(heading)), encoding="utf-8")
    return path


@pytest.fixture(scope="module", params=["press_down", "cylinder"])
def built(request, tmp_path_factory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp(request.param)
    spec = _press_spec(tmp) if request.param == "press_down" else CYLINDER_SPEC
    model = itasc_spec.load(spec)
    cbackend.emit(model, tmp / "c")
    fmubackend.emit(model, tmp / "fmu")
    return model, cbackend.load(tmp / "c"), tmp / "fmu" / f"{model.spec.name}.fmu"


def test_c_and_fmu_start_on_the_models_branch(built) -> None:  # type: ignore[no-untyped-def]
    model, lib, fmu = built
    q0 = np.array(model.spec.robot.nominal_q)
    chi = model.closed_chi(q0)
    controller = lib.controller()  # NAME_init at nominal_q
    np.testing.assert_array_equal(controller.chi_f, chi)
    np.testing.assert_array_equal(lib.controller().closed_loop(q0)[0], chi)
    outputs = FmuController(fmu).outputs_now()
    np.testing.assert_array_equal(outputs["chi_f"], chi)
    assert int(outputs["status"]) & int(Status.CLOSURE_NOT_CONVERGED) == 0
    if model.spec.name == "press_down":
        assert abs(abs(chi[5]) - math.pi) < 1e-2  # roll ≈ ±π, the true branch
        assert np.allclose(chi[3:5], 0.0, atol=1e-2)


def test_a_state_on_the_false_branch_is_held(built) -> None:  # type: ignore[no-untyped-def]
    """χ_f on the π branch (roll or the cylinder's alpha moved by π): the C step reads a
    residual of π and holds the step with CLOSURE_NOT_CONVERGED instead of acting on it."""
    model, lib, _ = built
    q0 = np.array(model.spec.robot.nominal_q)
    chi = model.closed_chi(q0)
    false = chi.copy()
    false[5 if model.spec.name == "press_down" else 3] += math.pi
    controller = lib.controller()
    assert controller.set_state(q0, false) == Status.OK
    y_d = model.default_inputs(q0)["y_d"]
    out = controller.step(q0, y_d=y_d)
    assert controller.status & Status.CLOSURE_NOT_CONVERGED
    assert abs(float(np.max(out["closure_residual"])) - math.pi) < 1e-6
    np.testing.assert_array_equal(out["q_cmd_next"], q0)  # held: the command does not move
    np.testing.assert_array_equal(out["qdot_d"], np.zeros(model.n))
