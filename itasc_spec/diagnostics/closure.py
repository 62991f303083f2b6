"""The loop closure of each task at q (eq. 1): as every backend closes it at start-up, else
robustly.

``closure``: the loop does not close at q from any χ near the warm start; ``warm-start``: it
closes, but not by the start-up branch search every backend runs from ``warm_start``.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, TaskState, at, task_key
from itasc_spec.diagnostics.linalg import ratio
from itasc_spec.errors import SpecError
from itasc_spec.model import Model, se3
from itasc_spec.model.closure import closure_residual, pose_error
from itasc_spec.model.vkc import vkc_pose_and_jacobian
from itasc_spec.spec.schema import TaskSpec

CLOSURE_TOL = 1e-10


def task_function(model: Model, task: TaskSpec) -> ca.Function:
    """(q, χ) → (e, J_vkc, J_r, residual): the Newton error of eq. 1, both Jacobians and the
    whole-SE(3) residual (numeric)."""
    q = ca.SX.sym("q", model.n)
    chi = ca.SX.sym("chi", 6)
    kin = model.kinematics(q, task.o2)
    obj = model.spec.object(task.o1)
    t_w_o1 = np.eye(4) if obj is None else obj.pose.matrix()
    t_rob = se3.compose(se3.sx(np.linalg.inv(t_w_o1)), kin.pose)
    t_vkc, j_vkc = vkc_pose_and_jacobian([p.type for p in task.vkc], chi)
    outs = [pose_error(t_vkc, t_rob), j_vkc, kin.jacobian, closure_residual(t_vkc, t_rob)]
    return ca.Function("task", [q, chi], outs)


def evaluate(f: ca.Function, q: np.ndarray, chi: np.ndarray) -> tuple[np.ndarray, ...]:
    e, j_vkc, j_r, res = f(q, chi)
    return np.asarray(e).ravel(), np.asarray(j_vkc), np.asarray(j_r), np.asarray(res).ravel()


def close_robustly(f: ca.Function, q: np.ndarray, chi0: np.ndarray) -> tuple[np.ndarray, float]:
    """Loop closure robust to a singular J_vkc: minimum-norm Newton steps, at most 0.5 long."""
    chi = chi0.astype(float).copy()
    best, best_res = chi.copy(), np.inf
    for _ in range(200):
        e, j_vkc, _, residual = evaluate(f, q, chi)
        res = float(residual[0])
        if not np.isfinite(res):
            break
        if res < best_res:
            best, best_res = chi.copy(), res
        if res < CLOSURE_TOL:
            break
        if not np.all(np.isfinite(j_vkc)):
            break
        step = np.linalg.lstsq(j_vkc, e, rcond=1e-10)[0]
        norm = float(np.linalg.norm(step))
        if not np.isfinite(norm) or norm == 0.0:
            break
        chi = chi + step * min(1.0, 0.5 / norm)
    return best, best_res


def close_tasks(
    model: Model, q: np.ndarray, report: Report, guess: np.ndarray | None = None
) -> tuple[list[tuple[TaskState, ca.Function]], Finding | None]:
    """Close every task's loop at ``q``: a :class:`TaskState` per task in ``report.tasks``, a
    ``closure`` error per task that does not close. Returns the tasks that closed (with their
    numeric function, for the J_f check) and the ``warm-start`` error if the start-up branch
    search from the warm start fails."""
    spec, findings = model.spec, report.findings
    functions = [task_function(model, t) for t in spec.loop_tasks]
    # the loop closed as every backend closes it at start-up (the branch search from the warm
    # start); if that fails, by robust minimum-norm steps, to tell a bad warm start from a
    # singular J_f
    chi_model: np.ndarray | None = None
    model_error: SpecError | None = None
    if not model.vkc_defects:  # else vkc-structural says why, and nothing closes regularly
        try:
            chi_model = model.closed_chi(q, guess)
        except SpecError as failure:
            model_error = failure
    warm = model.warm_start() if guess is None else np.asarray(guess, dtype=float).ravel()
    closed: list[tuple[TaskState, ca.Function]] = []
    for ti, (task, f) in enumerate(zip(spec.loop_tasks, functions, strict=True)):
        if chi_model is not None:
            chi = chi_model[6 * ti : 6 * ti + 6]
            res = float(evaluate(f, q, chi)[3][0])
        else:
            chi, res = close_robustly(f, q, warm[6 * ti : 6 * ti + 6])
        _, j_vkc, j_r, _ = evaluate(f, q, chi)
        report.tasks.append(TaskState(task, chi, res, j_vkc, j_r, ratio(j_vkc)))
        if not (res < 1e-8 and np.all(np.isfinite(j_vkc)) and np.all(np.isfinite(j_r))):
            findings.append(
                Finding(
                    "error",
                    "closure",
                    f"{task_key(spec, task)}.warm_start",
                    f"the loop of task '{task.name}' does not close at q (residual {res:.3g}): "
                    f"no VKC pose near the warm start matches {task.o1} → {task.o2}",
                    at(spec, task.loc),
                    "feature coordinates near the solution at robot.nominal_q",
                    (task.name,),
                )
            )
            continue
        closed.append((report.tasks[-1], f))
    err = model_error
    warm_start = (
        None
        if err is None
        else Finding("error", "warm-start", err.key, err.message, err.where, err.valid)
    )
    return closed, warm_start
