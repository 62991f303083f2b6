"""``compliance-stiffness``: an object compliance that looks like a stiffness.

An object's compliance is in m/N (linear) and rad/(N·m) (angular), the inverse of a stiffness.
A linear compliance above 1 m/N means that 1 N moves the object by more than 1 m (a stiffness
below 1 N/m): softer than any surface a robot works on (foam is about 1e-3 to 1e-2 m/N). An
angular compliance above 10 rad/(N·m) means that 1 N·m turns it by more than 10 rad. Values
that large are almost always a stiffness written where its inverse belongs
(``compliance: [0, 0, 10000, ...]`` for 10 kN/m, i.e. 1e-4 m/N).
"""

from __future__ import annotations

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.spec.schema import Spec

LINEAR_MAX = 1.0  # [m/N]
ANGULAR_MAX = 10.0  # [rad/(N·m)]


def _key(spec: Spec, obj: int, i: int) -> str:
    """The key of diagonal entry i: objects[k].compliance[i] (6 values) or [i][i] (6×6)."""
    base = f"objects[{obj}].compliance"
    return f"{base}[{i}][{i}]" if f"{base}[{i}][{i}]" in spec.locations else f"{base}[{i}]"


def check_object_compliance(spec: Spec) -> list[Finding]:
    findings = []
    for k, obj in enumerate(spec.objects):
        for i in range(6):
            value = obj.compliance[i][i]
            linear = i < 3
            limit, unit, inverse = (
                (LINEAR_MAX, "m/N", "N/m") if linear else (ANGULAR_MAX, "rad/(N·m)", "N·m/rad")
            )
            if value <= limit:
                continue
            key = _key(spec, k, i)
            findings.append(
                Finding(
                    "warning",
                    "compliance-stiffness",
                    key,
                    f"a compliance of {value:g} {unit} looks like a stiffness: "
                    f"{'1 N moves' if linear else '1 N·m turns'} {obj.name} by {value:g} "
                    f"{'m' if linear else 'rad'}; a stiffness of {value:g} {inverse} is a "
                    f"compliance of {1 / value:.3g} {unit}",
                    spec.where(key),
                    f"a compliance [{unit}] = 1/stiffness, at most {limit:g} {unit}",
                    (obj.name,),
                )
            )
    return findings
