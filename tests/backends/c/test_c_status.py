"""The C controller's status bits: joint velocity and position limits (warnings on taken
steps) and a singular J_f at r = 0."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CLibrary, Status, emit_and_build, load
from itasc_spec.backends.c.config import HOLDS
from tests.backends.c.conftest import Built, casadi_eval
from tests.conftest import CYLINDER_SPEC

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)


# --- the joint velocity limits: a warning bit on taken steps --------------------------------------


def _qdot_max(lib: CLibrary) -> np.ndarray:
    """The limits as the manifest states them (inf: none)."""
    return np.array([j.velocity for j in lib.manifest.joints])


def test_velocity_limit_flags_a_taken_step(built_off: Built) -> None:
    """solver.limits: off (with limits on no step is faster than the limits: the hostile
    drivers and test_the_limits_keep_a_set_point_jump_within_the_velocity_limits)."""
    model, lib = built_off.model, built_off.lib
    limits = _qdot_max(lib)
    assert np.all(np.isfinite(limits)) and np.all(limits > 1.0)  # the LWR's datasheet values
    c = lib.controller()
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = c.step(q0)["y"].ravel()
    # qdot_d is linear in the set-point error: a jump of 3x the limit's rate is taken (a
    # warning), of 30x beyond what any limit allows (10x, issue 12): held
    ratio = np.abs(lib.controller().step(q0, y_d=y0 + 1e-3)["qdot_d"].ravel() / limits).max()
    for jump, flagged in ((1e-3 * 0.5 / ratio, False), (1e-3 * 3.0 / ratio, True)):
        c = lib.controller()
        out = c.step(q0, y_d=y0 + jump)
        status = Status(int(out["status"]))
        assert (Status.VELOCITY_LIMIT in status) == flagged, status
        assert bool(np.any(np.abs(out["qdot_d"].ravel()) > limits)) == flagged
        assert not status & HOLDS  # a warning: the step is taken, qdot_d is not limited
        np.testing.assert_array_equal(c.q_cmd, out["q_cmd_next"].ravel())
    c = lib.controller()
    out = c.step(q0, y_d=y0 + 1e-3 * 30.0 / ratio)
    assert Status(int(out["status"])) & ~Status.SINGULAR_A == Status.IMPLAUSIBLE_RESULT
    np.testing.assert_array_equal(c.q_cmd, q0)  # not carried into the state


def test_joint_limit_flags_a_command_outside_the_urdf_limits(built: Built) -> None:
    model, lib = built.model, built.lib
    lower = np.array([j.lower for j in lib.manifest.joints])
    upper = np.array([j.upper for j in lib.manifest.joints])
    np.testing.assert_array_equal(upper, -lower)  # the LWR's symmetric ranges
    q0 = np.array(model.spec.robot.nominal_q)
    for shift, flagged in ((0.0, False), (upper[3] + 0.1 - abs(q0[3]), True)):
        q = q0.copy()
        q[3] = -abs(q0[3]) - shift  # joint 4 bent beyond its -120 deg when flagged
        c = lib.controller()
        c.init(q)
        out = c.step(q, y_d=c.step(q)["y"].ravel())
        status = Status(int(out["status"]))
        assert (Status.JOINT_LIMIT in status) == flagged, status
        outside = (out["q_cmd_next"].ravel() < lower) | (out["q_cmd_next"].ravel() > upper)
        assert bool(outside.any()) == flagged and not status & HOLDS


def test_velocity_limits_from_the_spec_override_the_urdf(tmp_path: Path) -> None:
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    anchor = "  joint_stiffness:"
    assert text.count(anchor) == 1
    spec = tmp_path / "slow.yaml"
    spec.write_text(text.replace(anchor, "  velocity_limits: 1e-4\n" + anchor), encoding="utf-8")
    model = itasc_spec.load(spec, limits=False)  # the warning and the hold of today's step
    assert [j.velocity for j in model.spec.robot.joints] == [1e-4] * model.n
    emit_and_build(model, tmp_path / "slow")
    lib = load(tmp_path / "slow")
    np.testing.assert_array_equal(_qdot_max(lib), np.full(model.n, 1e-4))
    c = lib.controller()
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = c.step(q0)["y"].ravel()
    assert Status(int(c.step(q0, y_d=y0 + 1e-5)["status"])) == Status.VELOCITY_LIMIT
    # ten times the spec's limit is beyond what any limit allows: held
    assert Status(int(c.step(q0, y_d=y0 + 1e-3)["status"])) == Status.IMPLAUSIBLE_RESULT


def test_the_limits_keep_a_set_point_jump_within_the_velocity_limits(built: Built) -> None:
    """solver.limits: on (the default): the jumps of the test above are slowed down to the
    limits, the task along the same direction (s < 1), flagged SATURATED | TASK_SCALED."""
    model, lib = built.model, built.lib
    limits = _qdot_max(lib)
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = lib.controller().step(q0)["y"].ravel()
    for jump in (1e-3, 0.1, 1.0):  # 1 m|rad: within the plausible set-points (issue 12)
        c = lib.controller()
        out = c.step(q0, y_d=y0 + jump)
        status = Status(int(out["status"]))
        scaled = Status.SATURATED | Status.TASK_SCALED
        assert status & ~Status.SINGULAR_A in (Status.OK, scaled), status
        assert np.all(np.abs(out["qdot_d"].ravel()) <= limits)
        assert (status & scaled == scaled) == (float(out["task_scale"][0]) < 1.0)
    assert status & scaled == scaled  # the last, 1 away, is scaled


# --- status at a VKC singularity: r = 0 for the cylinder ----------------------------------------


def test_singular_jf_at_r_zero(built_all: dict[str, Built]) -> None:
    b = built_all["axis"]
    q0 = np.array(b.model.spec.robot.nominal_q)
    # exactly on the axis: the closure lands on r = 0 to rounding (or fails to converge there);
    # J_f is singular to working precision, so whether the step's results overflow is rounding:
    # then held (non-finite, not converged or implausible), state kept; else taken, the damped
    # solution bounded. Either way flagged.
    c = b.lib.controller()
    assert Status.SINGULAR_JF in c.status
    if c.status & (Status.CLOSURE_NOT_CONVERGED | Status.NONFINITE_RESULT):
        np.testing.assert_array_equal(c.chi_f, b.model.warm_start())
    else:
        assert abs(c.chi_f[2]) < 1e-12
    out = c.step(q0)
    status = Status(int(out["status"]))
    assert Status.SINGULAR_JF in status
    if status & HOLDS:
        np.testing.assert_array_equal(out["q_cmd_next"], q0)
        assert not np.any(out["qdot_d"])
    else:
        limits = np.array([j.velocity for j in b.model.spec.robot.joints])
        assert np.all(np.abs(out["qdot_d"]) <= limits), out["qdot_d"]
    # 5.5 µm from the axis: converges, flagged, taken
    q = q0 + 1e-5 * np.eye(b.model.n)[0]
    c = b.lib.controller()
    assert c.init(q) == Status.SINGULAR_JF | Status.SINGULAR_A
    assert abs(c.chi_f[2]) < 1e-5
    out = c.step(q, y_d=c.chi_f)
    assert Status(int(out["status"])) == Status.SINGULAR_JF | Status.SINGULAR_A
    # 16 cm from the axis: regular
    q = q0 + 0.3 * np.eye(b.model.n)[0]
    c = b.lib.controller()
    assert c.init(q) == Status.OK
    assert int(c.step(q, y_d=c.chi_f)["status"]) == Status.OK
    # the stateless Function from r = 0 exactly: J_vkc singular; C and CasADi agree bit for bit
    inputs = b.model.default_inputs(q)
    inputs["q"] = q0
    chi = inputs["chi_f_guess"].copy()
    chi[2] = 0.0
    inputs["chi_f_guess"] = chi
    got, want = b.lib(**inputs), casadi_eval(b.model, inputs)
    assert not np.all(np.abs(want["qdot_d"]) < 1e10)  # garbage: O(1e16) or NaN
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value)
