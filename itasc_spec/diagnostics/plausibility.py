"""Checks of the spec's numbers alone, before any configuration: each finding says what would
be plausible, and the thresholds (with their derivations) are in docs/spec.md.

- :mod:`.vkc_structure`: ``vkc-structural``, a VKC singular for every χ (an error);
- :mod:`.angles`: ``angle-degrees``, angles above a full turn (degrees written for rad);
- :mod:`.reach`: ``length-reach``, tools, objects and warm starts far beyond the reach;
- :mod:`.object_compliance`: ``compliance-soft``, a compliance softer than any surface (mm/N?);
- :mod:`.loop_gain`: ``kp-period``, K_p T large enough for the sampled loop to ring with lag;
- :mod:`.period`: ``period-range``, a control period no robot interface runs at.
"""

from __future__ import annotations

from itasc_spec.diagnostics.angles import check_angles
from itasc_spec.diagnostics.findings import Finding
from itasc_spec.diagnostics.loop_gain import check_loop_gain
from itasc_spec.diagnostics.object_compliance import check_object_compliance
from itasc_spec.diagnostics.period import check_period
from itasc_spec.diagnostics.reach import check_reach
from itasc_spec.diagnostics.vkc_structure import check_vkc_structure
from itasc_spec.spec.schema import Spec


def check_plausibility(spec: Spec) -> list[Finding]:
    """Every plausibility finding of ``spec``, in file order."""
    findings = [
        *check_vkc_structure(spec),
        *check_angles(spec),
        *check_reach(spec),
        *check_object_compliance(spec),
        *check_loop_gain(spec),
        *check_period(spec),
    ]
    return sorted(findings, key=lambda f: (f.loc.line <= 0, f.loc.line, f.loc.col))
