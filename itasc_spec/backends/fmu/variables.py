"""The FMU's scalar variables, derived from the C capsule's API and the manifest only.

Every array of the capsule's structs (``NAME_inputs``, ``NAME_params``, ``NAME_outputs``) becomes
one :class:`Block`: a run of consecutive value references over its doubles, column-major as in
C. Each element is one ``ScalarVariable`` named in FMI's *structured* convention, 1-based:
``q[1]`` … ``q[7]``, ``C_y[2,1]`` (row 2, column 1); scalars keep their bare name (``damping``).
Every element has its own unit (a revolute joint's ``q`` in rad, a prismatic one's in m, an
output row's in its coordinate's unit, …) and a description naming its joint, row or task.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from itasc_spec.backends.c.api import CApi, Field, ascii_text
from itasc_spec.backends.c.checks import EXTRA_OUTPUTS
from itasc_spec.backends.fmu.config import FMU_NAMES, INDEX_BASE, Causality, Variability

# ---- units ------------------------------------------------------------------------------------

_BASE = {"N": {"kg": 1, "m": 1, "s": -2}, "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}}
_ORDER = ("N", "m", "rad", "s")


@dataclass(frozen=True)
class Unit:
    """A product of powers of N, m, rad and s; its name as Modelica writes it (``N.m/rad``)."""

    powers: tuple[tuple[str, int], ...]

    @staticmethod
    def of(num: Sequence[str] = (), den: Sequence[str] = ()) -> Unit:
        p: dict[str, int] = {}
        for a in num:
            p[a] = p.get(a, 0) + 1
        for a in den:
            p[a] = p.get(a, 0) - 1
        return Unit(tuple((a, p[a]) for a in _ORDER if p.get(a, 0)))

    def __truediv__(self, other: Unit) -> Unit:
        p = dict(self.powers)
        for a, e in other.powers:
            p[a] = p.get(a, 0) - e
        return Unit(tuple((a, p[a]) for a in _ORDER if p.get(a, 0)))

    @property
    def name(self) -> str:
        def part(items: list[tuple[str, int]]) -> str:
            return ".".join(a if e == 1 else f"{a}{e}" for a, e in items)

        num = [(a, e) for a, e in self.powers if e > 0]
        den = [(a, -e) for a, e in self.powers if e < 0]
        top = part(num) or "1"
        if not den:
            return top
        bottom = part(den)
        return f"{top}/({bottom})" if len(den) > 1 else f"{top}/{bottom}"

    @property
    def base_units(self) -> dict[str, int]:
        """SI exponents for ``<BaseUnit>`` (rad is a base unit in FMI)."""
        out: dict[str, int] = {}
        for a, e in self.powers:
            for b, k in _BASE[a].items():
                out[b] = out.get(b, 0) + e * k
        return {k: v for k, v in sorted(out.items()) if v}


ONE = Unit.of()
PER_S = Unit.of(den=("s",))
SECOND = Unit.of(("s",))
NEWTON, N_M = Unit.of(("N",)), Unit.of(("N", "m"))
METRE, RADIAN = Unit.of(("m",)), Unit.of(("rad",))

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


# ---- what each signal's rows and columns are --------------------------------------------------

_TWIST = ("v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z")
_DISPLACEMENT = ("d_x", "d_y", "d_z", "phi_x", "phi_y", "phi_z")
_WRENCH = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")

Label = Callable[[int, int], tuple[str, Unit | None]]


class _Layout:
    """Labels and units of the joints, output rows, feature coordinates and tasks."""

    def __init__(self, data: dict[str, Any]) -> None:
        self.joints = [j["name"] for j in data["joints"]]
        prismatic = [j["kind"] == "prismatic" for j in data["joints"]]
        self.q_unit = [METRE if p else RADIAN for p in prismatic]
        self.tau_q_unit = [NEWTON if p else N_M for p in prismatic]
        self.rows = []
        self.y_unit, self.t_unit = [], []
        for r in data["rows"]:
            what = r["coord"] if r["coord"] is not None else f"joint:{r['joint']}"
            self.rows.append(f"{r['task']}.{what}")
            linear = r["y_unit"] == "m"
            self.y_unit.append(METRE if linear else RADIAN)
            self.t_unit.append(NEWTON if linear else N_M)
        self.chi, self.chi_unit, self.tasks = [], [], []
        for t in data["tasks"]:
            self.tasks.append(t["name"])
            for p in t["vkc"]:
                self.chi.append(f"{t['name']}.{p['coord']}")
                self.chi_unit.append(RADIAN if p["type"].startswith("rot") else METRE)

    def labels(self, signal: str) -> Label:
        """(label, unit) of element (row, column) of ``signal``."""
        j, y, chi = self.joints, self.rows, self.chi
        qu, tq, yu, tu, cu = self.q_unit, self.tau_q_unit, self.y_unit, self.t_unit, self.chi_unit
        per: dict[str, Label] = {
            "q": lambda r, c: (j[r], qu[r]),
            "q_cmd_next": lambda r, c: (j[r], qu[r]),
            "qdot_d": lambda r, c: (j[r], qu[r] / SECOND),
            "tau_ext": lambda r, c: (j[r], tq[r]),
            "joint_stiffness": lambda r, c: (j[r], tq[r] / qu[r]),
            "joint_weights": lambda r, c: (j[r], ONE),
            "y_d": lambda r, c: (y[r], yu[r]),
            "y": lambda r, c: (y[r], yu[r]),
            "y_d_dot": lambda r, c: (y[r], yu[r] / SECOND),
            "ydot_d": lambda r, c: (y[r], yu[r] / SECOND),
            "tau_y_d": lambda r, c: (y[r], tu[r]),
            "tau_y": lambda r, c: (y[r], tu[r]),
            "tau_y_d_dot": lambda r, c: (y[r], tu[r] / SECOND),
            "w": lambda r, c: (y[r], ONE),
            "conflict_weights": lambda r, c: (y[r], ONE),
            "kp": lambda r, c: (y[r], PER_S),
            "chi_f": lambda r, c: (chi[r], cu[r]),
            "closure_residual": lambda r, c: (self.tasks[r], None),  # a norm over m and rad
            "jf_ratio": lambda r, c: (self.tasks[r], ONE),
            "a_ratio": lambda r, c: ("", ONE),
            "C_y": lambda r, c: (f"row {y[r]}, column {y[c]}", yu[r] / tu[c]),
            "A": lambda r, c: (f"row {y[r]}, column {j[c]}", yu[r] / qu[c]),
            "J_vkc": self._j_vkc,
            "damping": lambda r, c: ("", ONE),
            "period": lambda r, c: ("", SECOND),
        }
        if signal in per:
            return per[signal]
        if signal.startswith("compliance_"):
            return self._compliance
        return lambda r, c: (f"[{r},{c}]", None)

    def _j_vkc(self, r: int, c: int) -> tuple[str, Unit | None]:
        task = r // 6
        chi = 6 * task + c
        twist = METRE if r % 6 < 3 else RADIAN
        label = f"{self.tasks[task]}: {_TWIST[r % 6]} per d{self.chi[chi]}"
        return label, twist / self.chi_unit[chi]

    @staticmethod
    def _compliance(r: int, c: int) -> tuple[str, Unit | None]:
        num = METRE if r < 3 else RADIAN
        den = NEWTON if c < 3 else N_M
        return f"{_DISPLACEMENT[r]} per {_WRENCH[c]}", num / den


def _shape(f: Field, shapes: dict[str, tuple[int, int]]) -> tuple[int, int]:
    shape = shapes.get(f.signal, (f.size, 1))
    if shape[0] * shape[1] != f.size:
        raise ValueError(f"{f.signal}: {f.size} doubles but shape {shape}")
    return shape


def literal(x: float) -> str:
    """An exact XML/C literal of a finite double (shortest round trip)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"non-finite start value {x}")
    text = repr(x)
    return text if any(ch in text for ch in ".en") else text + ".0"


def describe_variables(
    api: CApi, data: dict[str, Any], input_starts: Mapping[str, Sequence[float]]
) -> Variables:
    """The FMU variables of the capsule ``api`` (manifest ``data``).

    ``input_starts`` gives start values of inputs by signal (flat, column-major); the others
    start at 0. Parameters start at the manifest's defaults (the spec's values).
    """
    layout = _Layout(data)
    shapes = {s["name"]: tuple(s["shape"]) for s in data["inputs"] + data["outputs"]}
    descriptions = {s["name"]: s["description"] for s in data["inputs"] + data["outputs"]}
    for name, (_, desc) in EXTRA_OUTPUTS.items():
        descriptions[name] = desc
    descriptions["q_cmd_next"] = "joint command to send, q_cmd + period*qdot_d"
    descriptions["tau_y_d_dot"] = "time derivatives of the desired generalised forces"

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
        rows, cols = _shape(f, shapes)  # type: ignore[arg-type]
        name = FMU_NAMES.get(f.signal, f.name)
        block = Block(
            name, f.signal, member, causality, variability, vr, rows, cols, f.scalar, f.check
        )
        blocks.append(block)
        label = layout.labels(f.signal)
        desc = descriptions.get(f.signal, f.signal)
        order = [r + rows * c for r in range(rows) for c in range(cols)]  # row-major listing
        for k in order:
            r, c = k % rows, k // rows
            what, unit = label(r, c)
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
            raise ValueError(f"start of input {f.signal}: {len(starts)} values, need {f.size}")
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
        raise ValueError("two FMU variables with one name")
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
