"""``compliance-soft``: an object compliance softer than any surface a robot works on.

An object's compliance is in m/N (linear) and rad/(N·m) (angular), the inverse of a stiffness.
Above 1 (a 1 N/m spring) the loader refuses it, naming it a stiffness written where its
inverse belongs (``compliance: [0, 0, 10000, ...]`` for 10 kN/m). Below that, a linear
compliance above 1e-2 m/N (a stiffness under 100 N/m) is softer than foam (about 1e-3 to 1e-2
m/N; a rubber mat 1e-5 to 1e-4, a table 1e-7): most likely a value in mm/N (0.1 mm/N is
1e-4 m/N). An angular compliance above 0.1 rad/(N·m) (under 10 N·m/rad: 1 N·m turns the
object by more than 6°) is likewise softer than anything a robot presses on, likely mrad/(N·m).
"""

from __future__ import annotations

from itasc_spec.diagnostics.findings import Finding
from itasc_spec.spec.schema import Spec

LINEAR_MAX = 1e-2  # [m/N]
ANGULAR_MAX = 0.1  # [rad/(N·m)]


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
            limit, unit, inverse, milli = (
                (LINEAR_MAX, "m/N", "N/m", "mm/N")
                if linear
                else (ANGULAR_MAX, "rad/(N·m)", "N·m/rad", "mrad/(N·m)")
            )
            if value <= limit:
                continue
            key = _key(spec, k, i)
            findings.append(
                Finding(
                    "warning",
                    "compliance-soft",
                    key,
                    f"a compliance of {value:g} {unit} (a stiffness of {1 / value:.3g} "
                    f"{inverse}) is softer than any surface a robot works on: if it is in "
                    f"{milli}, it is {value * 1e-3:g} {unit}",
                    spec.where(key),
                    f"a compliance [{unit}] = 1/stiffness, at most {limit:g} {unit} (foam: "
                    + ("1e-3 to 1e-2 m/N; a rubber mat: 1e-5 to 1e-4 m/N)" if linear else "0.01)"),
                    (obj.name,),
                )
            )
    return findings
