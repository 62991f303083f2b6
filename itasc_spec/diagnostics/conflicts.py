"""``a-conflict`` / ``a-output-stuck`` / ``a-ill-conditioned``: A of eq. 8 rank-deficient (a left
null vector of A: outputs no joint motion can change independently) or nearly so."""

from __future__ import annotations

import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, at, output_key
from itasc_spec.diagnostics.linalg import A_RANK, groups
from itasc_spec.diagnostics.wording import and_list, combination
from itasc_spec.model import Model

A_ILL = 1e-3


def check_a(model: Model, report: Report, robot_singular: bool) -> list[Finding]:
    spec, a = model.spec, report.a
    assert a is not None
    outputs = spec.outputs
    m, n = a.shape
    u, s, _ = np.linalg.svd(a, full_matrices=True)
    smax = float(s[0]) if s.size else 0.0
    rank = int(np.sum(s > A_RANK * max(smax, 1e-300)))
    report.a_rank = rank
    findings: list[Finding] = []
    if rank < m:
        null = u[:, rank:]
        projector = null @ null.T
        for group in groups(projector, 1e-6):
            labels = [outputs[i].label for i in group]
            last = outputs[group[-1]]
            if len(group) == 1:
                findings.append(
                    Finding(
                        "warning",
                        "a-output-stuck",
                        output_key(spec, last),
                        f"output {labels[0]} cannot move at this configuration: its row of A "
                        "is zero (no joint changes it)",
                        at(spec, last.loc),
                        "a configuration away from the singularity, or another output",
                        tuple(labels),
                    )
                )
                continue
            # the combination of the group that no joint motion changes
            sub = null[group, :]
            _, v = np.linalg.eigh(sub @ sub.T)
            combo = combination(v[:, -1], labels)
            why = (
                "the robot is singular here"
                if robot_singular
                else f"more outputs than joints (m = {m} > n = {n})"
                if m > n
                else "they constrain the same motion"
            )
            findings.append(
                Finding(
                    "warning",
                    "a-conflict",
                    output_key(spec, last),
                    f"outputs {and_list(labels)} conflict ({why}): no joint motion changes "
                    f"{combo}; A has rank {rank} < m = {m}, the solver trades them off by "
                    "conflict_weight",
                    at(spec, last.loc),
                    f"drop one of {and_list(labels)} or change its coordinate",
                    tuple(labels),
                )
            )
    elif m:
        # nearly dependent rows: the conditioning of A with unit rows (its directions)
        unit = a / np.linalg.norm(a, axis=1, keepdims=True)
        u, s, _ = np.linalg.svd(unit, full_matrices=False)
        if s[-1] < A_ILL * s[0]:
            combo_w = u[:, -1]
            group = [i for i in range(m) if abs(combo_w[i]) > 0.05 * np.max(np.abs(combo_w))]
            labels = [outputs[i].label for i in group]
            last = outputs[group[-1]]
            findings.append(
                Finding(
                    "warning",
                    "a-ill-conditioned",
                    output_key(spec, last),
                    f"outputs {and_list(labels)} nearly conflict: their rows of A are almost "
                    f"dependent (σ_min/σ_max of A with unit rows = {s[-1] / s[0]:.2g}), small "
                    "errors ask for large joint velocities",
                    at(spec, last.loc),
                    "outputs that constrain clearly different motions, or another nominal_q",
                    tuple(labels),
                )
            )
    return findings
