"""Closed-loop runs of two interleaved controllers of one library, each step compared with
the capsule's semantics written in Python around the CasADi Function (cached per spec)."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from itasc_spec.backends.c import Status
from itasc_spec.backends.c.config import HOLDS
from itasc_spec.model import Model
from tests.backends.c.conftest import Built, casadi_eval, rel_error
from tests.conftest import random_state, ref_problem

N_STEPS = 300  # closed-loop steps per controller
NONFINITE_STEPS = {40: ("q", 3, np.nan), 41: ("tau_ext", 0, np.inf), 42: ("y_d", 1, -np.inf)}
NONFINITE_STEPS |= {43: ("tau_y_d_dot", -1, np.nan), 44: ("q", 0, np.inf)}
PARAM_NAMES = ("w", "kp", "conflict_weights", "joint_stiffness", "joint_weights")
PARAM_NAMES += ("damping", "period")


class CasadiLoop:
    """The capsule's semantics in Python around the CasADi Function: state q_cmd and chi_f,
    a step held (state unchanged) on non-finite inputs or results or a non-converged closure."""

    def __init__(self, model: Model, params: dict[str, np.ndarray], q0: np.ndarray) -> None:
        self.model, self.params = model, params
        self.q_cmd, self.chi = q0.copy(), model.closed_chi(q0)

    def step(self, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """The outputs of a step that is taken, None for a held one."""
        if not all(np.all(np.isfinite(v)) for v in inputs.values()):
            return None
        out = casadi_eval(
            self.model, {**inputs, **self.params, "q_cmd": self.q_cmd, "chi_f_guess": self.chi}
        )
        vectors = (out["q_cmd_next"], out["qdot_d"], out["ydot_d"], out["chi_f"])
        if not all(np.all(np.isfinite(v)) for v in vectors):
            return None
        if not np.all(out["closure_residual"] <= 1e-6):
            return None
        self.q_cmd, self.chi = out["q_cmd_next"].ravel(), out["chi_f"].ravel()
        return out


@dataclass
class Trajectory:
    params: dict[str, np.ndarray]  # of controller 1; controller 2 runs on the defaults
    q0: np.ndarray
    inputs: list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    outputs: list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    init_status: tuple[int, int]


def random_params(model: Model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    state = random_state(model, ref_problem(model), rng)
    names = [*PARAM_NAMES, *(f"compliance_{o.name}" for o in model.spec.objects)]
    return {k: state[k] for k in names}


def closed_loop(b: Built, seed: int = 7) -> Trajectory:
    """Two controllers of one library stepped alternately on two simulated robots that track
    q_cmd with a small error; every step compared with its own CasADi loop."""
    model, lib = b.model, b.lib
    rng = np.random.default_rng(seed)
    q0 = np.array(model.spec.robot.nominal_q)
    params = [random_params(model, rng), model.default_parameters()]
    c = [lib.controller(), lib.controller()]
    init = (int(c[0].init(q0, params[0])), int(c[1].init(q0)))
    loops = [CasadiLoop(model, p, q0) for p in params]
    y0 = casadi_eval(model, model.default_inputs(q0))["y"].ravel()
    q = [q0.copy(), q0.copy()]
    traj = Trajectory(params[0], q0, [], [], init)
    n, m = model.n, model.m
    for k in range(N_STEPS):
        pair_in, pair_out = [], []
        for i in range(2):
            t = 1e-3 * k
            phase = 0.3 * i
            inputs = {
                "q": q[i] + rng.normal(0, 1e-4, n),
                "tau_ext": rng.uniform(-3, 3, n),
                "y_d": y0 + 0.02 * np.sin(2 * np.pi * (t + phase) + np.arange(m)),
                "y_d_dot": 0.02 * 2 * np.pi * np.cos(2 * np.pi * (t + phase) + np.arange(m)),
                "tau_y_d": rng.uniform(-5, 5, m),
                "tau_y_d_dot": rng.uniform(-1, 1, m),
            }
            if i == 0 and k in NONFINITE_STEPS:
                name, j, value = NONFINITE_STEPS[k]
                inputs[name][j] = value
            held_q = c[i].q_cmd
            out = c[i].step(**inputs)
            want = loops[i].step(inputs)
            status = Status(int(out["status"]))
            if want is None:
                assert status & HOLDS, (k, i, status)
                np.testing.assert_array_equal(out["q_cmd_next"], held_q)
                assert not np.any(out["qdot_d"]) and not np.any(out["ydot_d"])
            else:
                assert not status & HOLDS, (k, i, status)
                for name, value in want.items():
                    assert rel_error(out[name], value) <= 1e-12, (k, i, name)
                q[i] = out["q_cmd_next"].copy()
            if i == 0 and k in NONFINITE_STEPS:
                assert status == Status.NONFINITE_INPUT
            np.testing.assert_array_equal(c[i].q_cmd, loops[i].q_cmd)
            np.testing.assert_array_equal(c[i].chi_f, loops[i].chi)
            pair_in.append(inputs)
            pair_out.append(out)
        traj.inputs.append((pair_in[0], pair_in[1]))
        traj.outputs.append((pair_out[0], pair_out[1]))
    return traj


@functools.cache
def _trajectory_cache() -> dict[str, Trajectory]:
    return {}


def trajectory(b: Built) -> Trajectory:
    cache = _trajectory_cache()
    if b.key not in cache:
        cache[b.key] = closed_loop(b)
    return cache[b.key]
