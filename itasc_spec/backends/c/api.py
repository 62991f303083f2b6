"""The C API of one controller, derived from the manifest's signal table and status rules.

Which step-Function input goes where follows each signal's role: the measured signals and
set-points are the fields of ``NAME_inputs``; the carried state (``q_cmd``, ``chi_f_guess``) is
the controller's (``c->q_cmd``, ``c->chi_f``); the parameters are ``NAME_params``. All outputs
go to ``NAME_outputs``, a state's under the state's name (``q_cmd_next`` as ``q_cmd``). The
status checks of :mod:`itasc_spec.model.status` become the data the template's ``NAME_check``,
``NAME_hold`` and ``NAME_step`` are rendered from.
"""

from __future__ import annotations

import math
import re
import unicodedata
from dataclasses import asdict, dataclass
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.backends.c.config import CConfig
from itasc_spec.backends.c.kernel import Kernel
from itasc_spec.errors import GeneratorError
from itasc_spec.manifest import Manifest
from itasc_spec.model.signals import Role, Signal
from itasc_spec.model.status import (
    DEMANDS,
    FLAGS,
    GUARDED,
    HELD_AT_STATE,
    HOLDS,
    INPUT_BOUNDS,
    JOINT_BOUNDS,
    MEANINGS,
    RESULT_BOUNDS,
    THRESHOLDS,
    Status,
)
from itasc_spec.spec.names import C_KEYWORDS

# an axis of the signal table → the header's dimension macro
DIMENSIONS = {"joint": "NQ", "output": "NY", "feature": "NCHI", "task": "NT"}
_C_KEYWORDS = C_KEYWORDS


def param_check(s: Signal, real: str = "double") -> tuple[str, str]:
    """The C condition (on ``x``, and ``p->period`` for kp) that element ``i`` of parameter
    ``s`` must meet, in literals of the C type ``real``, and the range in words (its signal's,
    :mod:`itasc_spec.ranges`). Every condition is false for NaN and +-Inf: the ranges are
    finite.

    Rounding to float is monotonic, so a value a closed bound accepts in double is accepted
    in float too. Not so a product: kp * period of two values rounded to float can exceed 1 by
    one float ulp where the double product is <= 1 (one kp = 1/period in twenty), so in float
    the per-period bound is the next float above hi: whatever the spec (checked in double)
    accepts, the float controller accepts too."""
    r = s.range
    if r is None:
        raise GeneratorError(f"the manifest gives parameter {s.name} no range")
    lo, hi = c_literal(r.lo, real), c_literal(r.hi, real)
    low = f"x > {lo}" if r.lo_open else f"x >= {lo}"
    if r.symmetric_off_diagonal:
        low = f"(i % 6 == i / 6 ? x >= {lo} : x >= {c_literal(-r.hi, real)})"
    if r.per_period and real == "float":
        hi = c_literal(float(np.nextafter(np.float32(r.hi), np.float32(np.inf))), real)
    high = f"x * p->period <= {hi}" if r.per_period else f"x <= {hi}"
    return f"{low} && {high}", r.text(s.name)


@dataclass(frozen=True)
class Field:
    """One member of a C struct: ``NAME_num NAME[SIZE];`` or ``NAME_num NAME;``."""

    name: str  # C member name
    signal: str  # the step Function's input/output it carries
    size: int  # number of reals (column-major for matrices)
    size_expr: str  # the array size as written in the header, e.g. "CYL_NY * CYL_NY"
    scalar: bool  # declared as a plain real
    comment: str
    check: str = ""  # for parameters: the C condition on x its elements must meet
    refusal: str = ""  # … and that range in words
    first: int = 0  # for parameters: index of its first real in NAME_params

    @property
    def ref(self) -> str:
        """Prefix that turns the member into a ``NAME_num *`` (``&`` for scalars)."""
        return "&" if self.scalar else ""


@dataclass(frozen=True)
class Row:
    macro: str
    index: int
    comment: str


@dataclass(frozen=True)
class Check:
    """One threshold of ``NAME_check``: ``out->FIELD`` OP ``NAME_TOL``, else ``NAME_BIT``."""

    field: str
    op: str
    tolerance: str  # macro suffix, e.g. CLOSURE_TOL
    bit: str  # macro suffix, e.g. CLOSURE_NOT_CONVERGED


@dataclass(frozen=True)
class Held:
    """A guarded output: checked finite by ``NAME_check``, set to ``value`` by ``NAME_hold``."""

    field: str
    value: str  # C expression of element i: c->q_cmd[i], or 0.0


@dataclass(frozen=True)
class Bound:
    """A warning of ``NAME_step`` on a taken step: ``out->FIELD`` leaves a joint limit."""

    field: str
    limit: str  # velocity or position
    bit: str


@dataclass(frozen=True)
class FlagCheck:
    """A flag of ``NAME_step`` on a taken step: ``out->FIELD`` (per joint, per output or scalar)
    is not ``idle``: the limit handling acted (or a travel bound cut the force branch)."""

    field: str
    scalar: bool
    idle: str  # C literal
    size_expr: str  # its elements (a per-joint flag is checked in the joint loop)
    bit: str


@dataclass(frozen=True)
class InputCheck:
    """A per-step input's plausible range (``NAME_<MACRO>_MIN`` .. ``_MAX``, C literals per
    element; ∓HUGE_VAL: none), checked by ``NAME_implausible_inputs`` before the kernel."""

    field: str
    size_expr: str
    macro: str  # e.g. Q_PLAUSIBLE
    bit: str
    lo: tuple[str, ...]
    hi: tuple[str, ...]
    comment: str


@dataclass(frozen=True)
class DemandCheck:
    """A :class:`~itasc_spec.model.status.Demand` as ``NAME_demands`` renders it."""

    field: str  # the input
    kind: str  # torque or rate
    through: str | None  # the output field it goes through (C_y), None: none
    bit: str


@dataclass(frozen=True)
class CApi:
    prefix: str  # spec name, prefix of every C symbol
    upper: str  # prefix of every macro
    nq: int
    ny: int
    nt: int
    nchi: int
    inputs: tuple[Field, ...]
    params: tuple[Field, ...]
    outputs: tuple[Field, ...]
    arg: tuple[str, ...]  # per kernel input, its pointer given (c, in, out)
    res: tuple[str, ...]  # per kernel output, its pointer given (out)
    eval_res: tuple[str, ...]  # per kernel output, its pointer in NAME_eval (res, c)
    rows: tuple[Row, ...]
    defaults: dict[str, tuple[str, ...]]  # parameter → C literals (column-major)
    warm_start: tuple[str, ...]
    qdot_max: tuple[str, ...]  # C literals per joint [rad/s|m/s], HUGE_VAL: no limit
    qdot_implausible: tuple[str, ...]  # |qdot_d| beyond these is held [rad/s|m/s] (C literals)
    qdot_implausible_values: tuple[float, ...]  # … the values the C holds (rounded to real)
    implausible_text: str  # how they were set
    q_min: tuple[str, ...]  # position limits per joint [rad|m], ∓HUGE_VAL: none
    q_max: tuple[str, ...]
    status: tuple[tuple[str, int, str], ...]  # macro suffix, value, meaning
    holds: int  # the status bits that hold a step
    tolerances: dict[str, str]
    # the status rules, as NAME_check / NAME_hold / NAME_step render them
    check_loops: tuple[tuple[str, tuple[Check, ...]], ...]  # per array size: its checks
    scalar_checks: tuple[Check, ...]
    held: tuple[tuple[str, tuple[Held, ...]], ...]  # per array size: its guarded outputs
    finite: tuple[tuple[str, str], ...]  # (field, size) of every guarded output, in order
    result_bounds: tuple[Bound, ...]  # checked on every computed step: they hold it
    bounds: tuple[Bound, ...]  # checked on a taken step: warnings
    flags: tuple[FlagCheck, ...]  # checked on a taken step: what the limit handling did
    limits_text: str  # whether the step keeps qdot_d within the limits (solver.limits)
    input_checks: tuple[InputCheck, ...] = ()  # before the kernel: they hold the step
    tau_plausible: tuple[str, ...] = ()  # |A^T tau_y_d| beyond these is held [N.m|N]
    demands: tuple[DemandCheck, ...] = ()  # after the kernel, through A: they hold the step
    real: str = "double"  # the C type of every number (NAME_num): double or float

    @property
    def suffix(self) -> str:
        """The suffix of this precision's literals and math functions: ``f`` for float."""
        return "f" if self.real == "float" else ""

    def manifest_section(self, kernel: Kernel, library: str, cflags: list[str]) -> dict[str, Any]:
        """What the loader needs: struct layouts, sizes, status bits, library name."""

        def fields(fs: tuple[Field, ...]) -> list[dict[str, Any]]:
            return [
                {"name": f.name, "signal": f.signal, "size": f.size, "scalar": f.scalar} for f in fs
            ]

        return {
            "prefix": self.prefix,
            "header": f"{self.prefix}.h",
            "source": f"{self.prefix}.c",
            "library": library,
            "inputs": fields(self.inputs),
            "params": fields(self.params),
            "outputs": fields(self.outputs),
            "status": {name: value for name, value, _ in self.status},
            "holds": self.holds,
            "qdot_implausible": list(self.qdot_implausible_values),
            "work": {
                "sz_arg": kernel.sz_arg,
                "sz_res": kernel.sz_res,
                "sz_iw": kernel.sz_iw,
                "sz_w": kernel.sz_w,
            },
            "tolerances": dict(self.tolerances),
            "casadi_version": kernel.casadi_version,
            "kernel_instructions": kernel.n_instructions,
            "kernel_parts": kernel.parts,  # units NAME.c compiles as (-DPREFIX_PART=k)
            "cflags": cflags,
            "precision": self.real,  # the C type of NAME_num: every struct member, the kernel
            "real_bytes": 4 if self.real == "float" else 8,
        }


def _limits(values: list[float], none: str, real: str) -> tuple[str, ...]:
    """A joint limit per joint as a C literal of type ``real``; ``none`` (±HUGE_VAL, or
    HUGE_VALF for float: math.h's infinity) where there is none (±inf)."""
    if real == "float":
        none += "F"
    return tuple(c_literal(v, real) if math.isfinite(v) else none for v in values)


def c_double(x: float) -> str:
    """An exact, deterministic C literal of ``x`` (Python's shortest round-trip repr)."""
    x = float(x)
    if not math.isfinite(x):
        raise GeneratorError(f"cannot write the non-finite value {x} into generated C")
    text = repr(x)
    return text if any(c in text for c in ".en") else text + ".0"


def as_real(x: float, real: str = "double") -> float:
    """``x`` as the C type ``real`` holds it (rounded to single precision for float)."""
    return float(np.float32(x)) if real == "float" else float(x)


def c_literal(x: float, real: str = "double") -> str:
    """A C literal of ``x`` of type ``real``: as :func:`c_double`, or for float the shortest
    literal that gives the same float, with the ``f`` suffix (GeneratorError if ``x`` overflows)."""
    if real != "float":
        return c_double(x)
    value = np.float32(x)
    if not np.isfinite(value):
        raise GeneratorError(f"cannot write {x} as a float: it is not finite in single precision")
    text = str(value)
    return (text if any(c in text for c in ".en") else text + ".0") + "f"


_ASCII = {
    "·": "*", "‖": "|", "λ": "lambda", "−": "-", "⁻¹": "^-1", "⁻ᵀ": "^-T", "ᵀ": "^T",
    "χ": "chi", "τ": "tau", "→": "->", "…": "...", "×": "x", "≤": "<=", "≥": ">=", "𝔆": "C",
}  # fmt: skip


def ascii_text(text: str) -> str:
    """``text`` for a C comment: ASCII only (units and symbols spelled out)."""
    for k, v in _ASCII.items():
        text = text.replace(k, v)
    text = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    return text.replace("*/", "* /")


def macro_part(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_").upper()


def check_prefix(name: str) -> None:
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in _C_KEYWORDS:
        raise GeneratorError(f"spec name {name!r} is not usable as a C identifier prefix")


def _grouped(items: list[tuple[str, Any]]) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    """(size, item) pairs grouped by size, in the order each size first appears."""
    groups: dict[str, list[Any]] = {}
    for size, item in items:
        groups.setdefault(size, []).append(item)
    return tuple((size, tuple(group)) for size, group in groups.items())


def describe(f: ca.Function, data: Manifest, kernel: Kernel, config: CConfig) -> CApi:
    """The C API of the step Function ``f`` (the kernel) with manifest ``data``."""
    prefix = data.name
    check_prefix(prefix)
    up = prefix.upper()
    real = config.real
    nq, ny, nt = data.n_joints, data.n_outputs, data.n_tasks
    nchi = 6 * nt
    for what, names, table in (
        ("inputs", f.name_in(), data.inputs),
        ("outputs", f.name_out(), data.outputs),
    ):
        if list(names) != [s.name for s in table]:
            raise GeneratorError(
                f"kernel {what} {list(names)}, the manifest's {[s.name for s in table]}"
            )
    shapes = [(f.size1_in(i), f.size2_in(i)) for i in range(f.n_in())]
    shapes += [(f.size1_out(i), f.size2_out(i)) for i in range(f.n_out())]
    for s, shape in zip((*data.inputs, *data.outputs), shapes, strict=True):
        if shape != s.shape:
            raise GeneratorError(f"step signal {s.name} has shape {shape}, the manifest {s.shape}")

    def size_expr(s: Signal) -> str:
        if not any(isinstance(a, str) for a in s.axes):
            return str(s.size)
        return " * ".join(f"{up}_{DIMENSIONS[a]}" if isinstance(a, str) else str(a) for a in s.axes)

    def field(c_name: str, s: Signal, first: int = -1) -> Field:
        layout = "" if s.shape[1] == 1 else f", {s.shape[0]}x{s.shape[1]} column-major"
        comment = f"{s.description} [{s.unit}]{layout}" if s.unit else f"{s.description}{layout}"
        check, refusal = param_check(s, real) if first >= 0 else ("", "")
        if refusal:
            comment += f"; {refusal}"
        return Field(
            c_name,
            s.name,
            s.size,
            size_expr(s),
            s.scalar,
            ascii_text(comment),
            check,
            ascii_text(refusal),
            max(first, 0),
        )

    inputs: list[Field] = []
    params: list[Field] = []
    outputs: list[Field] = []
    arg: list[str] = []
    for s in data.inputs:
        if s.role.per_step:
            inputs.append(field(s.name, s))
            arg.append(f"in->{s.name}")
        elif s.role is Role.STATE:
            arg.append(f"c->{s.state}")
        else:
            p = field(s.name, s, sum(x.size for x in params))
            params.append(p)
            arg.append(f"{p.ref}c->params.{s.name}")
    res: list[str] = []
    for s in data.outputs:
        out_field = field(s.published, s)
        outputs.append(out_field)
        res.append(f"{out_field.ref}out->{out_field.name}")

    defaults: dict[str, tuple[str, ...]] = {}
    for p in params:
        if p.signal not in data.defaults:
            raise GeneratorError(f"the manifest has no default for parameter {p.signal}")
        flat = data.signal(p.signal).flatten(data.defaults[p.signal])
        defaults[p.name] = tuple(c_literal(v, real) for v in flat)
    warm = tuple(c_literal(v, real) for v in data.warm_start)
    if len(warm) != nchi:
        raise GeneratorError(f"warm_start has {len(warm)} values, expected {nchi}")

    rows: list[Row] = []
    used: set[str] = set()
    for r in data.rows:
        macro = f"{up}_ROW_{macro_part(r.task)}_{macro_part(r.name)}"
        while macro in used:
            macro += "_"
        used.add(macro)
        comment = f"{r.label}: {r.mode.value}, y in {r.y_unit}"
        rows.append(Row(macro, r.index, ascii_text(comment)))

    status = tuple(
        (s.name or "", int(s.value), MEANINGS[s].replace("NAME", up))
        for s in Status.__members__.values()
    )
    tol = data.tolerances
    tolerances = {
        f"{t.tolerance.upper()}_TOL": c_literal(getattr(tol, t.tolerance), real) for t in THRESHOLDS
    }
    tolerances["STARTUP_TOL"] = c_literal(data.startup.tol, real)
    implausible = [float(v) for v in data.joint_limits().implausible]

    by_signal = {f.signal: f for f in outputs}
    checks = [
        (
            by_signal[t.signal],
            Check(by_signal[t.signal].name, t.op, f"{t.tolerance.upper()}_TOL", t.bit.name or ""),
        )
        for t in THRESHOLDS
    ]
    zero = c_literal(0.0, real)
    held = []
    for g in GUARDED:
        f_out, s = by_signal[g], data.signal(g)
        value = f"c->{s.state}[i]" if g in HELD_AT_STATE and s.state else zero
        held.append((f_out.size_expr, Held(f_out.name, value)))
    in_fields = {f.signal: f for f in inputs}
    input_checks = []
    for ib in INPUT_BOUNDS:
        sig = data.signal(ib.signal)
        if sig.plausible is None or ib.signal not in in_fields:
            continue
        lo, hi = zip(*sig.plausible, strict=True)
        input_checks.append(
            InputCheck(
                in_fields[ib.signal].name,
                in_fields[ib.signal].size_expr,
                f"{macro_part(ib.signal)}_PLAUSIBLE",
                ib.bit.name or "",
                _limits(list(lo), "-HUGE_VAL", real),
                _limits(list(hi), "HUGE_VAL", real),
                ascii_text(f"{sig.description} [{sig.unit}]"),
            )
        )
    torque = data.joint_limits().torque
    demands = tuple(
        DemandCheck(
            in_fields[d.signal].name,
            d.kind,
            None if d.through is None else by_signal[d.through].name,
            d.bit.name or "",
        )
        for d in DEMANDS
        if d.signal in in_fields
    )
    return CApi(
        prefix=prefix,
        upper=up,
        nq=nq,
        ny=ny,
        nt=nt,
        nchi=nchi,
        inputs=tuple(inputs),
        params=tuple(params),
        outputs=tuple(outputs),
        arg=tuple(arg),
        res=tuple(res),
        eval_res=tuple(f"res[{i}]" for i in range(len(outputs))),
        rows=tuple(rows),
        defaults=defaults,
        warm_start=warm,
        qdot_max=_limits([j.velocity for j in data.joints], "HUGE_VAL", real),
        qdot_implausible=tuple(c_literal(v, real) for v in implausible),
        qdot_implausible_values=tuple(as_real(v, real) for v in implausible),
        implausible_text=f"{tol.implausible_factor:g} x the velocity limit; "
        f"{tol.implausible_qdot:g} for a joint without one",
        q_min=_limits([j.lower for j in data.joints], "-HUGE_VAL", real),
        q_max=_limits([j.upper for j in data.joints], "HUGE_VAL", real),
        status=status,
        holds=int(HOLDS),
        tolerances=tolerances,
        real=real,
        check_loops=_grouped([(f.size_expr, c) for f, c in checks if not f.scalar]),
        scalar_checks=tuple(c for f, c in checks if f.scalar),
        held=_grouped(held),
        finite=tuple((h.field, size) for size, h in held),
        result_bounds=tuple(
            Bound(by_signal[b.signal].name, b.limit, b.bit.name or "") for b in RESULT_BOUNDS
        ),
        bounds=tuple(
            Bound(by_signal[b.signal].name, b.limit, b.bit.name or "") for b in JOINT_BOUNDS
        ),
        flags=tuple(
            FlagCheck(
                by_signal[f.signal].name,
                by_signal[f.signal].scalar,
                c_literal(f.idle, real),
                by_signal[f.signal].size_expr,
                f.bit.name or "",
            )
            for f in FLAGS
        ),
        limits_text=(
            "The step keeps qdot_d within the joint limits\n * (solver.limits: on): the "
            "saturation output and the SATURATED and TASK_SCALED bits say\n * when that acted."
            if data.limits
            else "qdot_d itself is not limited (solver.limits: off)."
        ),
        input_checks=tuple(input_checks),
        tau_plausible=_limits([float(t) for t in np.ravel(torque)], "HUGE_VAL", real)
        if torque is not None
        else (),
        demands=demands,
    )


def api_dict(api: CApi) -> dict[str, Any]:
    return asdict(api)
