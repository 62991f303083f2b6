"""``robot-singular``: J_r of an o2 frame loses rank at q (rank below min(6, k), k the joints
that move o2: a link near the base has fewer than six)."""

from __future__ import annotations

import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, at
from itasc_spec.diagnostics.linalg import A_RANK
from itasc_spec.model import Model


def check_robot(model: Model, report: Report) -> list[Finding]:
    out: list[Finding] = []
    seen: set[str] = set()
    for st in report.tasks:
        if st.task.o2 in seen:
            continue
        seen.add(st.task.o2)
        s = np.linalg.svd(st.j_r, compute_uv=False)
        rank = int(np.sum(s > A_RANK * max(s[0], 1e-300)))
        full = min(6, model.moving_joints(st.task.o2))  # a link near the base: fewer joints
        if rank < full:
            out.append(
                Finding(
                    "warning",
                    "robot-singular",
                    "robot.nominal_q",
                    f"the robot is singular at q: J_r of {st.task.o2} has rank {rank} < {full}",
                    at(model.spec, model.spec.robot.loc),
                    "a configuration away from the robot's singularities",
                    (st.task.o2,),
                )
            )
    return out
