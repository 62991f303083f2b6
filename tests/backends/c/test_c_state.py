"""The C controller's state: two interleaved controllers in a closed loop (held steps on
non-finite inputs), their independence, and run-time parameters."""

from __future__ import annotations

import shutil
from typing import Any

import numpy as np
import pytest

from tests.backends.c.conftest import Built, casadi_eval, rel_error
from tests.backends.c.trajectory import (
    NONFINITE_STEPS,
    trajectory,
)

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)


# --- state: closed-loop runs of two interleaved controllers ---------------------------------------


def test_closed_loop_state_and_nonfinite_inputs(built: Built) -> None:
    traj = trajectory(built)
    assert traj.init_status == (0, 0)
    statuses = [int(o[0]["status"]) for o in traj.outputs]
    assert [k for k, s in enumerate(statuses) if s] == sorted(NONFINITE_STEPS)
    # the robot moved and the controller state followed it
    assert np.abs(traj.outputs[-1][0]["q_cmd_next"] - traj.q0).max() > 1e-4


def test_two_controllers_are_independent(built: Built) -> None:
    """Controller 2 of the interleaved run, replayed alone, gives the same numbers bit for bit."""
    traj = trajectory(built)
    alone = built.lib.controller()
    for (_, inputs), (_, out) in zip(traj.inputs, traj.outputs, strict=True):
        again = alone.step(**inputs)
        for name, value in out.items():
            np.testing.assert_array_equal(again[name], value)


def test_set_params_validates_and_applies(built: Built) -> None:
    model, c = built.model, built.lib.controller()
    before = c.params
    bads: list[dict[str, Any]] = [
        {"period": -1e-3},
        {"w": np.full(model.m, np.nan)},
        {"joint_weights": 0.0},
    ]
    for obj in model.spec.objects:  # the FMU's rule too: finite, diagonal >= 0
        key = f"compliance_{obj.name}"
        bads.append({key: np.diag([1e-4, 1e-4, -1e-9, 0, 0, 0])})
        bads.append({key: np.where(np.eye(6) > 0, 1e-4, np.inf)})
    for bad in bads:
        name = next(iter(bad))
        value = np.broadcast_to(np.asarray(bad[name], dtype=float), before[name].shape)
        with pytest.raises(ValueError, match="refused"):
            c.set_params({name: value})
        np.testing.assert_array_equal(c.params[name], before[name])
    for obj in model.spec.objects:  # off the diagonal any finite value (the spec checks PSD)
        key = f"compliance_{obj.name}"
        c.set_params({key: np.diag(np.full(6, 1e-4)) + np.triu(np.full((6, 6), -1e-5), 1)})
        c.set_params({key: before[key]})
    w = np.linspace(0, 1, model.m)
    c.set_params({"w": w, "kp": np.full(model.m, 2.0)})
    inputs = model.default_inputs()
    inputs["y_d"] = inputs["y_d"] + 0.01
    inputs.update(w=w, kp=np.full(model.m, 2.0), q_cmd=c.q_cmd, chi_f_guess=c.chi_f)
    out = c.step(**{k: inputs[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d")})
    want = casadi_eval(model, inputs)
    for name, value in want.items():
        assert rel_error(out[name], value) <= 1e-12, name
