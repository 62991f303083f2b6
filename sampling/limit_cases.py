"""Random limit-handling problems from the project's specs, for the SNS tests and benchmark.

A case is eq. 8's data at a random controller state of a spec (A and ẏ_d° from the step
Function) with joint velocity bounds from the spec's URDF limits (``model/limits.py``), the
command near a position limit on some joints, the set-point up to 100× farther than in
``random_state``; with an acceleration limit, the bounds of a step after a history of steps
from rest that kept them (a chain of SNS steps with the same task).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from itasc_spec.model import Model
from itasc_spec.model.limits import JointLimits, joint_limits, joint_velocity_bounds
from itasc_spec.model.sns import null_space_joints, sns_joint_velocity
from reference import numpy_controller as ref
from sampling.states import random_state


@dataclass
class Case:
    a: np.ndarray  # m×n
    ydot: np.ndarray  # ẏ_d°
    joint_weights: np.ndarray
    conflict_weights: np.ndarray
    damping: float
    lb: np.ndarray
    ub: np.ndarray

    def args(self) -> list[np.ndarray | float]:
        return [
            self.a, self.ydot, self.joint_weights, self.conflict_weights, self.damping, self.lb,
            self.ub,
        ]  # fmt: skip

    def eq8(self) -> np.ndarray:
        """q̇⁰, eq. 8 in NumPy."""
        a_w = self.a / self.joint_weights
        gram = a_w @ self.a.T + self.damping**2 * np.diag(1.0 / self.conflict_weights)
        return a_w.T @ np.linalg.solve(gram, self.ydot)


class Problems:
    """The SNS Function of one spec and the cases drawn from it."""

    def __init__(self, model: Model, problem: ref.RefProblem, accel: float = math.inf) -> None:
        self.model = model
        self.problem = problem
        self.m, self.n = model.m, model.n
        self.limits: JointLimits = joint_limits(model.spec.robot, 0.01, accel)
        a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])
        self.null_joints = null_space_joints(a0)
        m, n = self.m, self.n
        a = ca.SX.sym("A", m, n)
        y, wq, wy = ca.SX.sym("ydot", m), ca.SX.sym("wq", n), ca.SX.sym("wy", m)
        lam, lb, ub = ca.SX.sym("damping"), ca.SX.sym("lb", n), ca.SX.sym("ub", n)
        res = sns_joint_velocity(a, y, wq, wy, lam, lb, ub, self.null_joints)
        self.sns = ca.Function(
            "sns", [a, y, wq, wy, lam, lb, ub], [res.qdot, res.scale, res.saturation], {"cse": True}
        )
        q, prev, period = ca.SX.sym("q", n), ca.SX.sym("prev", n), ca.SX.sym("T")
        self.bounds = ca.Function(
            "bounds", [q, prev, period], list(joint_velocity_bounds(self.limits, q, prev, period))
        )

    def solve(self, case: Case) -> tuple[np.ndarray, float, np.ndarray]:
        q, s, sat = self.sns(*case.args())
        return np.asarray(q).ravel(), float(s), np.asarray(sat).ravel()

    def box(self, q_cmd: np.ndarray, prev: np.ndarray, period: float) -> tuple[np.ndarray, ...]:
        lb, ub = self.bounds(q_cmd, prev, period)
        return np.asarray(lb).ravel(), np.asarray(ub).ravel()

    def case(self, rng: np.random.Generator, damping: float | None = None) -> Case:
        model, n = self.model, self.n
        inputs = random_state(model, self.problem, rng)
        if damping is not None:
            inputs["damping"] = np.array([damping])
        inputs["y_d"] = inputs["y_d"] * 10 ** rng.uniform(-1, 2)
        out = model.step_function()(**inputs)
        lo, hi = np.array(self.limits.lower), np.array(self.limits.upper)
        q_cmd = inputs["q_cmd"].copy()
        near = rng.random(n) < 0.3
        upper = rng.random(n) < 0.5
        gap = 0.01 + rng.uniform(0.0, 0.05, n)
        q_cmd = np.where(near & upper, hi - gap, np.where(near & ~upper, lo + gap, q_cmd))
        case = Case(
            np.asarray(out["A"]),
            np.asarray(out["ydot_d"]).ravel(),
            inputs["joint_weights"],
            inputs["conflict_weights"],
            float(inputs["damping"][0]),
            np.zeros(n),
            np.zeros(n),
        )
        period = float(inputs["period"][0])
        prev = np.zeros(n)
        steps = int(rng.integers(1, 80)) if math.isfinite(self.limits.acceleration[0]) else 1
        for _ in range(steps):  # a history inside the bounds, from rest
            case.lb, case.ub = self.box(q_cmd, prev, period)
            prev = self.solve(case)[0]
            q_cmd = q_cmd + period * prev
        case.lb, case.ub = self.box(q_cmd, prev, period)
        return case
