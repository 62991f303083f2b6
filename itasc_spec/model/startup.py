"""Closing the loop at start-up: a search over the closure's branches (issue 10 §1).

The step's few Newton steps only track a loop that is already closed. At start-up (``check``,
``inspect``, the runtime's ``reset``, ``NAME_init`` of the C library and the FMU) the loop is
closed from the spec's warm start by a search that cannot settle on a false branch:

- seeds: the warm start with every subset of each task's rotation coordinates moved by π
  (2^r seeds for a task with r rotation primitives; the tasks are searched side by side, seed
  ``s`` of a task with fewer seeds being its seed ``s mod 2^r``);
- from each seed, at most :data:`ITERATIONS` damped Newton steps on the log-map error
  (:func:`itasc_spec.model.closure.log_error`, zero only at a true closure), each rotation
  coordinate kept in (−π, π] about the warm start;
- kept: the results whose whole SE(3) residual (:func:`closure_residual`) is ≤ :data:`TOL`;
  chosen per task: the kept result nearest the warm start (Euclidean in χ, m and rad; the
  first seed wins a tie).

All arithmetic is in the CasADi Function of :func:`startup_function`, one damped Newton step
per call; the drivers (:func:`search`, here, and ``NAME_close_loop`` in the C capsule) only
copy and compare its results, so every backend starts on the same branch, bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import casadi as ca
import numpy as np

from itasc_spec.model.closure import closure_residual, damped_log_newton, wrap_to
from itasc_spec.model.vkc import vkc_pose_and_jacobian
from itasc_spec.spec.schema import PrimitiveType, TaskSpec

ITERATIONS = 20  # damped Newton steps from each seed at most
TOL = 1e-12  # [m|rad] whole-SE(3) residual below which a seed's result counts as closed
MAX_STEP = 1.0  # [m|rad] longest Newton step in χ
INPUTS = ("q", "chi", "chi_ws", "seed")
OUTPUTS = ("chi_next", "residual", "distance")


@dataclass(frozen=True)
class Startup:
    """The result of a start-up closure: χ_f, each task's residual and whether it closed."""

    chi: np.ndarray  # (6T,) the closed coordinates (the warm start of a task that did not close)
    residual: np.ndarray  # (T,) whole-SE(3) residual of chi per task [m|rad]
    closed: np.ndarray  # (T,) bool: residual ≤ TOL
    seeds: int  # seeds tried


def rotation_mask(task: TaskSpec) -> list[bool]:
    return [p.type.is_rotation for p in task.vkc]


def seed_count(tasks: Sequence[TaskSpec]) -> int:
    """Seeds the search runs: 2^r of the task with the most rotation primitives."""
    return max(2 ** sum(rotation_mask(t)) for t in tasks)


def _seed_shift(seed: ca.SX, rotation: Sequence[bool]) -> ca.SX:
    """π × bit j of ``seed`` on the j-th rotation coordinate (nothing for seed < 0)."""
    out, j = [], 0
    for is_rot in rotation:
        if is_rot:
            bit = ca.fmod(ca.floor(seed / 2**j), 2)
            out.append(ca.if_else(seed >= 0, math.pi * bit, 0))
            j += 1
        else:
            out.append(ca.SX(0))
    return ca.vertcat(*out)


def startup_function(
    name: str, q: ca.SX, tasks: Sequence[TaskSpec], t_robs: Sequence[ca.SX]
) -> ca.Function:
    """``NAME_startup(q, chi, chi_ws, seed) → (chi_next, residual, distance)``: one damped
    log-map Newton step of every task's closure from ``chi`` (first moved by the seed's π shifts
    if ``seed`` ≥ 0), wrapped to within π of ``chi_ws``, with its whole-SE(3) residual and its
    distance to ``chi_ws`` per task. ``t_robs``: T_o1_o2(q) of each task from the robot side."""
    nchi = 6 * len(tasks)
    chi = ca.SX.sym("chi", nchi)
    ws = ca.SX.sym("chi_ws", nchi)
    seed = ca.SX.sym("seed")
    nexts, residuals, distances = [], [], []
    for ti, (task, t_rob) in enumerate(zip(tasks, t_robs, strict=True)):
        sl = slice(6 * ti, 6 * ti + 6)
        prims: list[PrimitiveType] = [p.type for p in task.vkc]
        rot = rotation_mask(task)
        start = chi[sl] + _seed_shift(seed, rot)
        nxt = wrap_to(damped_log_newton(prims, t_rob, start, MAX_STEP), ws[sl], rot)
        t_vkc, _ = vkc_pose_and_jacobian(prims, nxt)
        nexts.append(nxt)
        residuals.append(closure_residual(t_vkc, t_rob))
        distances.append(ca.norm_2(nxt - ws[sl]))
    return ca.Function(
        f"{name}_startup",
        [q, chi, ws, seed],
        [ca.vertcat(*nexts), ca.vertcat(*residuals), ca.vertcat(*distances)],
        list(INPUTS),
        list(OUTPUTS),
        {"cse": True},
    )


StartupStep = Callable[[np.ndarray, np.ndarray, np.ndarray, float], tuple[np.ndarray, ...]]


def function_step(f: ca.Function) -> StartupStep:
    """The start-up Function ``f`` (:func:`startup_function`) as a :func:`search` step on arrays."""

    def step(q: np.ndarray, chi: np.ndarray, ws: np.ndarray, seed: float) -> tuple[np.ndarray, ...]:
        return tuple(np.asarray(o, dtype=float).ravel() for o in f(q, chi, ws, seed))

    return step


def search(step: StartupStep, q: np.ndarray, ws: np.ndarray, n_tasks: int, seeds: int) -> Startup:
    """The branch search with ``step`` = the start-up Function (q, χ, χ_ws, seed) → (χ_next,
    residual, distance) as arrays. The C capsule's ``NAME_close_loop`` is this same loop."""
    ws = np.asarray(ws, dtype=float).ravel()
    best = ws.copy()
    best_d = np.full(n_tasks, np.inf)
    best_res = np.full(n_tasks, np.inf)
    lowest = np.full(n_tasks, np.inf)  # the smallest residual seen, for a task that never closes
    for s in range(seeds):
        chi, seed = ws, float(s)
        res = dist = np.full(n_tasks, np.inf)
        for _ in range(ITERATIONS):
            chi, res, dist = step(q, chi, ws, seed)
            seed = -1.0
            if np.all(res <= TOL):
                break
        lowest = np.fmin(lowest, res)
        for t in range(n_tasks):
            if res[t] <= TOL and dist[t] < best_d[t]:
                best[6 * t : 6 * t + 6] = chi[6 * t : 6 * t + 6]
                best_d[t], best_res[t] = dist[t], res[t]
    closed = best_res <= TOL
    return Startup(best, np.where(closed, best_res, lowest), closed, seeds)
