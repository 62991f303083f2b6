"""Random controller states of the project's specs, for the tests and the benchmarks.

Next to ``reference/`` (the oracle) and shared by ``tests/`` and ``benchmarks/``: a benchmark
imports these, never the tests. Unlike the oracle they use the model (closed loops, the step's
A and ẏ_d°)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from itasc_spec.model import Model
from reference import numpy_controller as ref

ROOT = Path(__file__).resolve().parents[1]
SPECS = ROOT / "specs"
CYLINDER_SPEC = SPECS / "cylinder_lwr.yaml"
TWO_TASK_SPEC = SPECS / "two_task_lwr.yaml"


def random_spd(rng: np.random.Generator, scale: float) -> np.ndarray:
    m = rng.normal(size=(6, 6))
    return scale * (m @ m.T / 6.0 + 0.1 * np.eye(6))


def random_state(
    model: Model, problem: ref.RefProblem, rng: np.random.Generator, spread: float = 0.25
) -> dict[str, np.ndarray]:
    """A random but consistent step input: q near nominal, the warm start near the closed loop."""
    m, n = model.m, model.n
    q0 = np.array(model.spec.robot.nominal_q)
    q = q0 + rng.uniform(-spread, spread, n)
    chi0 = model.closed_chi(q0)
    chi = np.concatenate(
        [
            ref.solve_closure(problem, t, q, chi0[6 * t : 6 * t + 6])
            for t in range(len(problem.tasks))
        ]
    )
    guess = chi + rng.uniform(-0.02, 0.02, chi.size)
    inputs: dict[str, np.ndarray] = {
        "q": q,
        "q_cmd": q + rng.uniform(-0.01, 0.01, n),
        "tau_ext": rng.uniform(-5, 5, n),
        "chi_f_guess": guess,
        "qdot_d_prev": np.zeros(n),  # the previous command at rest (no draw: same states)
        "y_d": rng.uniform(-1, 1, m),
        "y_d_dot": rng.uniform(-0.2, 0.2, m),
        "tau_y_d": rng.uniform(-10, 10, m),
        "tau_y_d_dot": rng.uniform(-2, 2, m),
        "w": rng.uniform(0, 1, m),
        "kp": rng.uniform(0.5, 10, m),
        "conflict_weights": rng.uniform(0.5, 2, m),
        "joint_stiffness": rng.uniform(200, 3000, n),
        "joint_weights": rng.uniform(0.5, 2, n),
        "damping": np.array([rng.uniform(0.0, 0.1)]),
        "period": np.array([rng.uniform(5e-4, 2e-3)]),
    }
    for obj in model.spec.objects:
        inputs[f"compliance_{obj.name}"] = random_spd(rng, 1e-4)
    return inputs
