"""``cy-not-pd``: 𝔆_y (eqs. 14-18) not positive definite along the outputs named (an error if a
force or impedance output is among them)."""

from __future__ import annotations

import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, at, output_key
from itasc_spec.diagnostics.linalg import groups
from itasc_spec.diagnostics.wording import and_list
from itasc_spec.model import Model

CY_PD = 1e-9  # eigenvalues of 𝔆_y with a unit diagonal below this count as zero
CY_ZERO = 1e-12  # 𝔆_y,ii below CY_ZERO·max 𝔆_y,jj: the output has no compliance of its own


def check_cy(model: Model, report: Report) -> list[Finding]:
    spec, c_y = model.spec, report.c_y
    assert c_y is not None
    outputs = spec.outputs
    # scaled to a unit diagonal, so that outputs in m/N and rad/(N·m) weigh alike; an output
    # with (almost) no compliance of its own keeps it and shows up as a zero eigenvalue
    sym = 0.5 * (c_y + c_y.T)
    diag = np.diag(sym)
    dmax = float(max(diag.max(initial=0.0), 1e-300))
    scale = np.sqrt(np.where(diag > CY_ZERO * dmax, diag, dmax))
    lam, vec = np.linalg.eigh(sym / np.outer(scale, scale))
    bad = lam <= CY_PD
    if not np.any(bad):
        return []
    null = vec[:, bad]
    findings = []
    for group in groups(null @ null.T, 1e-6):
        labels = [outputs[i].label for i in group]
        acting = [outputs[i] for i in group if outputs[i].weight > 0.0]
        last = acting[-1] if acting else outputs[group[-1]]
        lam_g = float(np.min(lam[bad]))
        indefinite = lam_g < -CY_PD
        message = (
            f"C_y is {'indefinite' if indefinite else 'not positive definite'} along "
            f"{and_list(labels)} (smallest eigenvalue {lam_g:.2g} with a unit diagonal)"
        )
        if acting:
            message += (
                f": the force term of eq. 25 cannot act on {and_list([o.label for o in acting])} "
                "there, and eq. 27 has no finite stiffness"
            )
        else:
            message += ": position outputs only, eq. 25 does not use it there"
        findings.append(
            Finding(
                "error" if acting or indefinite else "info",
                "cy-not-pd",
                output_key(spec, last),
                message,
                at(spec, last.loc),
                "outputs that the robot and environment compliance can move independently",
                tuple(labels),
            )
        )
    return findings
