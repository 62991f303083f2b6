"""``jf-singular`` / ``jf-ill-conditioned``: J_f = −J_vkc singular or badly conditioned at the
closed loop, with the coordinate whose value causes it (the one that, perturbed, restores the
conditioning: ``r = 0`` for the cylinder) and the coordinates that then move o2 the same way."""

from __future__ import annotations

import casadi as ca
import numpy as np

from itasc_spec.diagnostics.closure import evaluate
from itasc_spec.diagnostics.findings import Finding, TaskState, at, task_key
from itasc_spec.diagnostics.linalg import ratio
from itasc_spec.diagnostics.wording import and_list, fmt
from itasc_spec.model import Model

# thresholds on σ_min/σ_max of J_f (mixed m and rad, of order 1 for an arm)
JF_SINGULAR = 1e-6  # below: J_f⁻¹ is meaningless, the step's loop closure diverges
JF_ILL = 1e-2  # below: a small tool motion is a large feature-coordinate motion
PERTURB = 0.1  # [m or rad] how far a coordinate is moved to see whether it causes a singularity


def check_jf(model: Model, state: TaskState, f: ca.Function, q: np.ndarray) -> list[Finding]:
    spec, task = model.spec, state.task
    if state.ratio >= JF_ILL:
        return []
    singular = state.ratio < JF_SINGULAR
    # which coordinate's value causes it: the one whose change restores the conditioning most
    gains = []
    for k in range(6):
        best = 0.0
        for delta in (PERTURB, -PERTURB):
            chi = state.chi.copy()
            chi[k] += delta
            best = max(best, ratio(evaluate(f, q, chi)[1]))
        gains.append(best / max(state.ratio, 1e-300))
    k = int(np.argmax(gains))
    coord = task.coords[k]
    cause = f"{coord} = {fmt(state.chi[k])}" if gains[k] > 10.0 else "this configuration"
    _, _, vt = np.linalg.svd(state.j_vkc)
    null = np.abs(vt[-1])
    moving = [task.coords[i] for i in range(6) if null[i] > 0.2 * null.max()]
    o2 = "the tool" if task.o2 == "tool" else f"link {task.o2}"
    what = (
        f"{and_list(moving)} then move {o2} the same way"
        if len(moving) > 1
        else f"{and_list(moving)} does not move {o2}"
    )
    word = "singular" if singular else "ill-conditioned"
    return [
        Finding(
            "error" if singular else "warning",
            "jf-singular" if singular else "jf-ill-conditioned",
            task_key(spec, task),
            f"J_f of task '{task.name}' is {word} at {cause} "
            f"(σ_min/σ_max = {state.ratio:.2g}): {what}",
            at(spec, task.loc),
            f"robot.nominal_q (or --q) and warm_start away from {cause}"
            if gains[k] > 10.0
            else "another robot.nominal_q or VKC",
            (task.name, f"{task.name}.{coord}"),
        )
    ]
