"""The C API of one controller, derived from the step Function and the manifest only.

Which step-Function input goes where: the measured signals and setpoints are the fields of
``NAME_inputs``; ``q_cmd`` and ``chi_f_guess`` are the controller's state; every other input is
a run-time parameter in ``NAME_params``. All outputs go to ``NAME_outputs`` (``q_cmd_next`` as
``q_cmd``), and so do the kernel's extra outputs ``jf_ratio`` and ``a_ratio``, the singularity
measures the status checks compare with their tolerances.
"""

from __future__ import annotations

import math
import re
import unicodedata
from dataclasses import asdict, dataclass
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.backends.c.checks import EXTRA_OUTPUTS
from itasc_spec.backends.c.config import HOLDS, CConfig, Status
from itasc_spec.backends.c.kernel import Kernel
from itasc_spec.ranges import parameter_range
from itasc_spec.spec.names import C_KEYWORDS

INPUT_SIGNALS = ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")
STATE_SIGNALS = {"q_cmd": "q_cmd", "chi_f_guess": "chi_f"}  # step input → controller field
OUTPUT_FIELDS = {"q_cmd_next": "q_cmd"}  # step output → NAME_outputs field, if renamed
REQUIRED_IN = ("q", "q_cmd", "chi_f_guess", "joint_weights")
REQUIRED_OUT = ("q_cmd_next", "qdot_d", "ydot_d", "chi_f", "closure_residual", "J_vkc", "A")


def param_check(signal: str, real: str = "double") -> tuple[str, str]:
    """The C condition (on ``x``, and ``p->period`` for kp) that element ``i`` of parameter
    ``signal`` must meet, in literals of the C type ``real``, and the range in words
    (:mod:`itasc_spec.ranges`). Every condition is false for NaN and +-Inf: the ranges are
    finite.

    Rounding to float is monotonic, so a value a closed bound accepts in double is accepted
    in float too. Not so a product: kp * period of two values rounded to float can exceed 1 by
    one float ulp where the double product is <= 1 (one kp = 1/period in twenty), so in float
    the per-period bound is the next float above hi: whatever the spec (checked in double)
    accepts, the float controller accepts too."""
    r = parameter_range(signal)
    lo, hi = c_literal(r.lo, real), c_literal(r.hi, real)
    low = f"x > {lo}" if r.lo_open else f"x >= {lo}"
    if r.symmetric_off_diagonal:
        low = f"(i % 6 == i / 6 ? x >= {lo} : x >= {c_literal(-r.hi, real)})"
    if r.per_period and real == "float":
        hi = c_literal(float(np.nextafter(np.float32(r.hi), np.float32(np.inf))), real)
    high = f"x * p->period <= {hi}" if r.per_period else f"x <= {hi}"
    return f"{low} && {high}", r.text(signal)


_DIMS: dict[str, tuple[str, ...]] = {  # signal → its array size in the header's macros
    **dict.fromkeys(
        ("q", "q_cmd", "tau_ext", "joint_stiffness", "joint_weights", "qdot_d", "q_cmd_next"),
        ("NQ",),
    ),
    **dict.fromkeys(
        ("y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot", "w", "kp", "conflict_weights", "y"),
        ("NY",),
    ),
    **dict.fromkeys(("ydot_d", "tau_y"), ("NY",)),
    **dict.fromkeys(("chi_f_guess", "chi_f"), ("NCHI",)),
    "closure_residual": ("NT",),
    "C_y": ("NY", "NY"),
    "A": ("NY", "NQ"),
    "J_vkc": ("NCHI", "6"),
    "jf_ratio": ("NT",),
}
_C_KEYWORDS = C_KEYWORDS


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
            "extra_outputs": list(EXTRA_OUTPUTS),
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


def _limits(joints: list[dict[str, Any]], key: str, none: str, real: str) -> tuple[str, ...]:
    """A joint limit of the manifest per joint as a C literal of type ``real``; ``none``
    (±HUGE_VAL, or HUGE_VALF for float: math.h's infinity) where the manifest has null."""
    if real == "float":
        none += "F"
    return tuple(none if j[key] is None else c_literal(j[key], real) for j in joints)


def c_double(x: float) -> str:
    """An exact, deterministic C literal of ``x`` (Python's shortest round-trip repr)."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write the non-finite value {x} into generated C")
    text = repr(x)
    return text if any(c in text for c in ".en") else text + ".0"


def as_real(x: float, real: str = "double") -> float:
    """``x`` as the C type ``real`` holds it (rounded to single precision for float)."""
    return float(np.float32(x)) if real == "float" else float(x)


def c_literal(x: float, real: str = "double") -> str:
    """A C literal of ``x`` of type ``real``: as :func:`c_double`, or for float the shortest
    literal that gives the same float, with the ``f`` suffix (ValueError if ``x`` overflows)."""
    if real != "float":
        return c_double(x)
    value = np.float32(x)
    if not np.isfinite(value):
        raise ValueError(f"cannot write {x} as a float: it is not finite in single precision")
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
        raise ValueError(f"spec name {name!r} is not usable as a C identifier prefix")


def describe(f: ca.Function, data: dict[str, Any], kernel: Kernel, config: CConfig) -> CApi:
    """The C API of the kernel Function ``f`` (the step Function with the outputs of
    :data:`~itasc_spec.backends.c.checks.EXTRA_OUTPUTS` appended) with manifest ``data``."""
    prefix = data["name"]
    check_prefix(prefix)
    up = prefix.upper()
    real = config.real
    nq, ny, nt = int(data["n_joints"]), int(data["n_outputs"]), int(data["n_tasks"])
    nchi = 6 * nt
    names_in, names_out = list(f.name_in()), list(f.name_out())
    missing = [n for n in REQUIRED_IN if n not in names_in]
    missing += [n for n in REQUIRED_OUT if n not in names_out]
    if missing:
        raise ValueError(f"the step Function lacks {missing}, which the C capsule needs")
    signals = {s["name"]: s for s in data["inputs"] + data["outputs"]}
    function_outputs = [s["name"] for s in data["outputs"]]
    if names_out != [*function_outputs, *EXTRA_OUTPUTS]:
        raise ValueError(
            f"kernel outputs {names_out}, expected the step's and {list(EXTRA_OUTPUTS)}"
        )
    for name, (unit, desc) in EXTRA_OUTPUTS.items():
        signals[name] = {"name": name, "unit": unit, "description": desc}
    dim_value = {"NQ": nq, "NY": ny, "NCHI": nchi, "NT": nt}

    def size_expr(name: str, shape: tuple[int, int]) -> str:
        size = shape[0] * shape[1]
        dims = _DIMS.get(name)
        if dims is None:
            return str(size)
        if math.prod(dim_value[d] if d in dim_value else int(d) for d in dims) != size:
            raise ValueError(f"step signal {name} has shape {shape}, expected {dims}")
        return " * ".join(f"{up}_{d}" if d in dim_value else d for d in dims)

    def field(
        c_name: str, signal: str, shape: tuple[int, int], scalar: bool, first: int = -1
    ) -> Field:
        info = signals.get(signal, {})
        desc = info.get("description", signal)
        unit = info.get("unit", "")
        layout = "" if shape[1] == 1 else f", {shape[0]}x{shape[1]} column-major"
        comment = f"{desc} [{unit}]{layout}" if unit else f"{desc}{layout}"
        check, refusal = param_check(signal, real) if first >= 0 else ("", "")
        if refusal:
            comment += f"; {refusal}"
        expr = size_expr(signal, shape)
        return Field(
            c_name,
            signal,
            shape[0] * shape[1],
            expr,
            scalar,
            ascii_text(comment),
            check,
            ascii_text(refusal),
            max(first, 0),
        )

    inputs: list[Field] = []
    params: list[Field] = []
    outputs: list[Field] = []
    arg: list[str] = []
    for i, name in enumerate(names_in):
        shape = (f.size1_in(i), f.size2_in(i))
        if name in INPUT_SIGNALS:
            inputs.append(field(name, name, shape, False))
            arg.append(f"in->{name}")
        elif name in STATE_SIGNALS:
            arg.append(f"c->{STATE_SIGNALS[name]}")
        else:
            first = sum(f.size for f in params)
            p = field(name, name, shape, shape == (1, 1), first)
            params.append(p)
            arg.append(f"{p.ref}c->params.{name}")
    res: list[str] = []
    eval_res: list[str] = []
    for i, name in enumerate(names_out):
        shape = (f.size1_out(i), f.size2_out(i))
        c_name = OUTPUT_FIELDS.get(name, name)
        scalar = name in EXTRA_OUTPUTS and name not in _DIMS and shape == (1, 1)
        out_field = field(c_name, name, shape, scalar)
        outputs.append(out_field)
        res.append(f"{out_field.ref}out->{c_name}")
        extra = name in EXTRA_OUTPUTS
        eval_res.append(f"{out_field.ref}c->init_out.{c_name}" if extra else f"res[{i}]")
    if [x.name for x in inputs] != [n for n in INPUT_SIGNALS if n in names_in]:
        raise ValueError("unexpected order of the step inputs")

    shapes = {s["name"]: tuple(s["shape"]) for s in data["inputs"]}
    defaults: dict[str, tuple[str, ...]] = {}
    for p in params:
        if p.signal not in data["defaults"]:
            raise ValueError(f"the manifest has no default for parameter {p.signal}")
        value = np.asarray(data["defaults"][p.signal], dtype=float).reshape(shapes[p.signal])
        defaults[p.name] = tuple(c_literal(v, real) for v in value.ravel(order="F"))
    warm = tuple(c_literal(v, real) for v in data["warm_start"])
    joints = data["joints"]
    if len(warm) != nchi:
        raise ValueError(f"warm_start has {len(warm)} values, expected {nchi}")

    rows: list[Row] = []
    used: set[str] = set()
    for r in data["rows"]:
        what = r["coord"] if r["coord"] is not None else f"joint_{r['joint']}"
        macro = f"{up}_ROW_{macro_part(r['task'])}_{macro_part(what)}"
        while macro in used:
            macro += "_"
        used.add(macro)
        label = r["coord"] if r["coord"] is not None else f"joint:{r['joint']}"
        comment = f"{r['task']}.{label}: {r['mode']}, y in {r['y_unit']}"
        rows.append(Row(macro, int(r["index"]), ascii_text(comment)))

    meanings = {
        Status.OK: "the step was taken",
        Status.NONFINITE_INPUT: "NaN/Inf in the inputs (held)",
        Status.CLOSURE_NOT_CONVERGED: "a loop-closure residual is above NAME_CLOSURE_TOL (held)",
        Status.SINGULAR_JF: "a task's J_f is near-singular (Hadamard ratio < NAME_JF_RATIO_TOL)",
        Status.SINGULAR_A: "A is near rank-deficient (Hadamard ratio < NAME_A_RATIO_TOL)",
        Status.NONFINITE_RESULT: "the step gave NaN/Inf (held)",
        Status.INVALID_PARAMS: "parameters refused: non-finite or out of range",
        Status.VELOCITY_LIMIT: "a |qdot_d| above its joint's NAME_QDOT_MAX (the step is taken)",
        Status.JOINT_LIMIT: "a q_cmd outside NAME_Q_MIN .. NAME_Q_MAX (the step is taken)",
        Status.IMPLAUSIBLE_RESULT: "a |qdot_d| above NAME_QDOT_IMPLAUSIBLE (held)",
        Status.NOT_INITIALISED: "NAME_init has not accepted this controller (refused)",
    }
    status = tuple(
        (s.name or "", int(s.value), meanings[s].replace("NAME", up))
        for s in Status.__members__.values()
    )
    tolerances = {
        "CLOSURE_TOL": c_literal(config.tolerance("closure_tol"), real),
        "JF_RATIO_TOL": c_literal(config.jf_ratio_tol, real),
        "A_RATIO_TOL": c_literal(config.a_ratio_tol, real),
        "STARTUP_TOL": c_literal(
            float(data["startup"]["tol"]) if config.startup_tol is None else config.startup_tol,
            real,
        ),
    }
    factor, no_limit = config.implausible_factor, config.implausible_qdot
    implausible = [no_limit if j["velocity"] is None else factor * j["velocity"] for j in joints]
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
        eval_res=tuple(eval_res),
        rows=tuple(rows),
        defaults=defaults,
        warm_start=warm,
        qdot_max=_limits(joints, "velocity", "HUGE_VAL", real),
        qdot_implausible=tuple(c_literal(v, real) for v in implausible),
        qdot_implausible_values=tuple(as_real(v, real) for v in implausible),
        implausible_text=f"{config.implausible_factor:g} x the velocity limit; "
        f"{config.implausible_qdot:g} for a joint without one",
        q_min=_limits(joints, "lower", "-HUGE_VAL", real),
        q_max=_limits(joints, "upper", "HUGE_VAL", real),
        status=status,
        holds=int(HOLDS),
        tolerances=tolerances,
        real=real,
    )


def api_dict(api: CApi) -> dict[str, Any]:
    return asdict(api)
