"""``drift``: task-space directions that no output constrains (free VKC coordinates the robot can
move without changing any output); ``self-motion``: joint-space redundancy n − rank(A) that moves
no task frame; ``free-coords``: per task, coordinates left free."""

from __future__ import annotations

import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, at, task_key
from itasc_spec.diagnostics.wording import and_list
from itasc_spec.model import Model

DRIFT_TOL = 1e-6  # [m/rad or rad/rad] feature-coordinate motion per unit joint motion


def check_free(model: Model, report: Report) -> list[Finding]:
    spec, a = model.spec, report.a
    assert a is not None and report.a_rank is not None
    findings: list[Finding] = []
    for st in report.tasks:
        used = {o.coord for o in st.task.outputs if o.coord is not None}
        free = [c for c in st.task.coords if c not in used]
        if free:
            findings.append(
                Finding(
                    "info",
                    "free-coords",
                    f"{task_key(spec, st.task)}.outputs",
                    f"task '{st.task.name}' leaves {and_list(free)} free (no output)",
                    at(spec, st.task.loc),
                    "",
                    tuple(f"{st.task.name}.{c}" for c in free),
                )
            )
    _, _, vt = np.linalg.svd(a, full_matrices=True)
    null = vt[report.a_rank :, :].T  # n × k, joint motions that change no output
    k = null.shape[1]
    if k == 0:
        report.drift_dim = report.self_motion_dim = 0
        return findings
    # feature-coordinate motion of every task per unit null-space joint motion
    blocks = [np.linalg.solve(st.j_vkc, st.j_r @ null) for st in report.tasks]
    moved = np.vstack(blocks)  # 6T × k
    s = np.linalg.svd(moved, compute_uv=False) if moved.size else np.zeros(0)
    drift = int(np.sum(s > DRIFT_TOL))
    report.drift_dim, report.self_motion_dim = drift, k - drift
    if drift:
        row_norm = np.linalg.norm(moved, axis=1)
        labels, first = [], None
        for ti, st in enumerate(report.tasks):
            for c, coord in enumerate(st.task.coords):
                if row_norm[6 * ti + c] > max(DRIFT_TOL, 0.05 * row_norm.max()):
                    labels.append(f"{st.task.name}.{coord}")
                    first = first or st.task
        assert first is not None
        findings.append(
            Finding(
                "warning",
                "drift",
                f"{task_key(spec, first)}.outputs",
                f"{drift} task-space direction{'s' if drift > 1 else ''} that no output "
                f"constrains: the robot can move {and_list(labels)} without changing any output "
                "(no feedback there: only the joint impedance holds it, and the command "
                "drifts along it as the robot moves)",
                at(spec, first.loc),
                f"an output for {and_list(labels, 'or')}",
                tuple(labels),
            )
        )
    if k - drift:
        findings.append(
            Finding(
                "info",
                "self-motion",
                "robot",
                f"{k - drift} joint-space direction{'s' if k - drift > 1 else ''} "
                f"(n − rank(A) = {model.n} − {report.a_rank}"
                + (f", minus {drift} of drift" if drift else "")
                + f") move{'' if k - drift > 1 else 's'} no task frame: self-motion, which the "
                "minimum-norm solver leaves where it is",
                at(spec, spec.robot.loc),
                "",
            )
        )
    return findings
