"""``vkc-structural``: a VKC whose Jacobian is rank deficient for every χ (an error).

The analysis is the model stage's (:mod:`itasc_spec.model.vkc_structure`), which also stops
every start-up closure with the same located error; here it becomes a finding among the others.
"""

from __future__ import annotations

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.model.vkc_structure import HINT, vkc_defects
from itasc_spec.spec.schema import Spec


def check_vkc_structure(spec: Spec) -> list[Finding]:
    findings = []
    for d in vkc_defects(spec):
        task = spec.tasks[d.task]
        findings.append(
            Finding(
                "error",
                "vkc-structural",
                d.key(),
                d.message(spec),
                spec.where(d.key()),
                HINT,
                (task.name, *(f"{task.name}.{p.coord}" for p in task.vkc)),
            )
        )
    return findings
