"""The FMU's scalar variables, derived from the C capsule's API and the manifest only.

Every array of the capsule's structs (``NAME_inputs``, ``NAME_params``, ``NAME_outputs``) becomes
one :class:`Block`: a run of consecutive value references over its doubles, column-major as in
C. Each element is one ``ScalarVariable`` named in FMI's *structured* convention, 1-based:
``q[1]`` … ``q[7]``, ``C_y[2,1]`` (row 2, column 1); scalars keep their bare name (``damping``).
Every element has its own unit and a description naming its joint, row or task: the label and
unit the manifest's signal table gives it (a revolute joint's ``q`` in rad, a prismatic one's in
m, an output row's in its coordinate's unit, …).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from itasc_spec.backends.c.api import CApi, Field, ascii_text
from itasc_spec.backends.fmu.config import INDEX_BASE, Causality, Variability
from itasc_spec.errors import GeneratorError
from itasc_spec.manifest import Manifest
from itasc_spec.model.units import Unit

# the FMU's own wording of two signals (its output q_cmd is the step's q_cmd_next)
DESCRIPTIONS = {
    "q_cmd_next": "joint command to send, q_cmd + period*qdot_d",
    "tau_y_d_dot": "time derivatives of the desired generalised forces",
}

# ---- blocks and variables ---------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """One C array (or scalar) of the wrapper's instance, value references base … base+size-1."""

    name: str  # the FMU's base name (q, q_cmd, C_y, …)
    signal: str  # the step Function's input/output it carries
    member: str  # the member of the wrapper's instance: in.q, out.q_cmd, params.w
    causality: Causality
    variability: Variability
    base: int
    rows: int
    cols: int
    scalar: bool  # named without an index
    check: str  # for parameters: the capsule's range (unit, nonneg, pos, finite, compliance)

    @property
    def size(self) -> int:
        return self.rows * self.cols

    def element_name(self, k: int) -> str:
        """The structured name of element ``k`` (column-major) of this block."""
        if self.scalar:
            return self.name
        r, c = k % self.rows, k // self.rows
        if self.cols == 1:
            return f"{self.name}[{r + INDEX_BASE}]"
        return f"{self.name}[{r + INDEX_BASE},{c + INDEX_BASE}]"


@dataclass(frozen=True)
class ScalarVariable:
    name: str
    vr: int
    type: str  # the XML element: Real or Integer
    causality: Causality
    variability: Variability
    start: str | None  # exact literal of the start value (inputs and parameters)
    unit: Unit | None
    description: str
    block: str  # Block.name ("" for status)
    index: int  # column-major element of the block


@dataclass(frozen=True)
class Variables:
    blocks: tuple[Block, ...]
    variables: tuple[ScalarVariable, ...]  # in modelDescription order (row-major per matrix)
    status_vr: int
    n_real: int

    def by_name(self) -> dict[str, ScalarVariable]:
        return {v.name: v for v in self.variables}

    def index_of(self, name: str) -> int:
        """1-based index of a variable in ModelVariables (as ModelStructure refers to it)."""
        for i, v in enumerate(self.variables):
            if v.name == name:
                return i + 1
        raise KeyError(name)

    def units(self) -> list[Unit]:
        seen: dict[str, Unit] = {}
        for v in self.variables:
            if v.unit is not None:
                seen.setdefault(v.unit.name, v.unit)
        return [seen[k] for k in sorted(seen)]


def literal(x: float) -> str:
    """An exact XML/C literal of a finite double (shortest round trip)."""
    x = float(x)
    if not math.isfinite(x):
        raise GeneratorError(f"non-finite start value {x}")
    text = repr(x)
    return text if any(ch in text for ch in ".en") else text + ".0"


def describe_variables(
    api: CApi, data: Manifest, input_starts: Mapping[str, Sequence[float]]
) -> Variables:
    """The FMU variables of the capsule ``api`` (manifest ``data``).

    ``input_starts`` gives start values of inputs by signal (flat, column-major); the others
    start at 0. Parameters start at the manifest's defaults (the spec's values).
    """
    signals = {s.name: s for s in (*data.inputs, *data.outputs)}

    blocks: list[Block] = []
    variables: list[ScalarVariable] = []
    vr = 0

    def add(
        f: Field,
        member: str,
        causality: Causality,
        variability: Variability,
        starts: Sequence[float] | None,
    ) -> None:
        nonlocal vr
        s = signals[f.signal]
        rows, cols = s.shape
        if rows * cols != f.size:
            raise GeneratorError(f"{f.signal}: {f.size} doubles but shape {s.shape}")
        name = s.published
        block = Block(
            name, f.signal, member, causality, variability, vr, rows, cols, f.scalar, f.check
        )
        blocks.append(block)
        desc = DESCRIPTIONS.get(f.signal, s.description)
        order = [r + rows * c for r in range(rows) for c in range(cols)]  # row-major listing
        for k in order:
            what, unit = s.labels[k], s.units[k]
            start = None if starts is None else literal(starts[k])
            variables.append(
                ScalarVariable(
                    block.element_name(k),
                    vr + k,
                    "Real",
                    causality,
                    variability,
                    start,
                    unit,
                    ascii_text(f"{desc}: {what}" if what else desc),
                    name,
                    k,
                )
            )
        vr += rows * cols

    for f in api.inputs:
        given = input_starts.get(f.signal)
        starts = [0.0] * f.size if given is None else [float(v) for v in given]
        if len(starts) != f.size:
            raise GeneratorError(f"start of input {f.signal}: {len(starts)} values, need {f.size}")
        add(f, f"in.{f.name}", Causality.INPUT, Variability.CONTINUOUS, starts)
    for f in api.outputs:
        add(f, f"out.{f.name}", Causality.OUTPUT, Variability.DISCRETE, None)
    for f in api.params:
        defaults = [float(v) for v in api.defaults[f.name]]
        fixed = f.signal == "period"  # the sample time: set before initialisation only
        variability = Variability.FIXED if fixed else Variability.TUNABLE
        add(f, f"params.{f.name}", Causality.PARAMETER, variability, defaults)
    names = [v.name for v in variables]
    if len(set(names)) != len(names):
        raise GeneratorError("two FMU variables with one name")
    status = ScalarVariable(
        "status",
        vr,
        "Integer",
        Causality.OUTPUT,
        Variability.DISCRETE,
        None,
        None,
        "status bits of the last controller step(s), or-ed over one fmi2DoStep: "
        + ", ".join(f"{value} {name}" for name, value, _ in api.status if value),
        "",
        0,
    )
    return Variables(tuple(blocks), (*variables, status), vr, vr)
