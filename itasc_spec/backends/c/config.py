"""Settings of the C backend and the status codes shared by the generated C and the loader."""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

# The flags every generated controller must compile cleanly with (issue 3); -Wvla and
# -Wdouble-promotion (no float silently computed in double: issue 14) on top.
STRICT_WARNINGS: tuple[str, ...] = (
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wshadow",
    "-Wconversion",
    "-Wmissing-prototypes",
    "-Wvla",
    "-Wdouble-promotion",
    "-Werror",
)


def part_macro(prefix: str) -> str:
    """The macro that selects one unit of a controller's source split into parts."""
    return f"{prefix.upper()}_PART"


def part_defines(prefix: str, parts: int) -> list[tuple[str, ...]]:
    """Per compilation unit of ``PREFIX.c``, its -D flag (one unit: no flag)."""
    if parts <= 1:
        return [()]
    return [(f"-D{part_macro(prefix)}={k}",) for k in range(parts)]


# The C types of the generated controller's numbers (``NAME_num`` in the header).
PRECISIONS = ("double", "float")
# Status tolerances that depend on the precision (None in CConfig: this table's value). A float
# step resolves a closure residual of about 1e-7 m|rad (float's epsilon times the link
# lengths), so its closure counts as converged at 1e-5 and the start-up search's at 1e-6.
PRECISION_TOLERANCES: dict[str, dict[str, float]] = {
    "double": {"closure_tol": 1e-6},
    "float": {"closure_tol": 1e-5, "startup_tol": 1e-6},
}


class Status(enum.IntFlag):
    """Bits of the status a controller step returns (``NAME_OK`` … in the C header).

    A step with any of the :data:`HOLDS` bits is held: it outputs the held q_cmd and zero
    velocity and leaves the controller's state as it was. ``SINGULAR_JF``, ``SINGULAR_A``,
    ``VELOCITY_LIMIT`` and ``JOINT_LIMIT`` alone are warnings about a step that was taken.
    A step refused with ``NOT_INITIALISED`` has no state to hold: it outputs q_cmd = q.
    """

    OK = 0
    NONFINITE_INPUT = 1  # a NaN/Inf in the step inputs (q, tau_ext, setpoints)
    CLOSURE_NOT_CONVERGED = 2  # ‖loop-closure error‖ of some task above closure_tol
    SINGULAR_JF = 4  # some task's J_f (= −J_vkc) near-singular: Hadamard ratio < jf_ratio_tol
    SINGULAR_A = 8  # rows of A W_q^-1/2 near-dependent: Hadamard ratio < a_ratio_tol
    NONFINITE_RESULT = 16  # the step produced a NaN/Inf (e.g. exactly at a singularity)
    INVALID_PARAMS = 32  # set_params/init refused: non-finite or out of range parameters
    VELOCITY_LIMIT = 64  # a taken step's |qdot_d| exceeds a joint's velocity limit (a warning)
    JOINT_LIMIT = 128  # a taken step's q_cmd is outside a joint's position limits (a warning)
    # 256, 512: kept for issue 11's SATURATED and TASK_SCALED
    IMPLAUSIBLE_RESULT = 1024  # a |qdot_d| beyond what any limit allows (held)
    NOT_INITIALISED = 2048  # step or set_params on a controller NAME_init did not accept


# A step with one of these bits is held (NAME_HOLDS in the header).
HOLDS = (
    Status.NONFINITE_INPUT
    | Status.CLOSURE_NOT_CONVERGED
    | Status.NONFINITE_RESULT
    | Status.IMPLAUSIBLE_RESULT
    | Status.NOT_INITIALISED
)


@dataclass(frozen=True)
class CConfig:
    """How the C backend emits and builds a controller.

    Tolerances are baked into the header as macros (``NAME_CLOSURE_TOL`` …). ``precision``
    is the C type of every number of the controller (``double``, or ``float`` for an FPU
    without double precision: float literals and math functions, no promotion to double);
    the tolerances left at None take that precision's values (:data:`PRECISION_TOLERANCES`).
    """

    cc: str = "gcc"
    std: str = "-std=c99"
    optimize: tuple[str, ...] = ("-O2",)
    warnings: tuple[str, ...] = STRICT_WARNINGS
    extra_cflags: tuple[str, ...] = ()
    precision: str = "double"  # one of PRECISIONS
    closure_tol: float | None = None  # [m|rad] residual above which CLOSURE_NOT_CONVERGED is set
    jf_ratio_tol: float = 1e-3  # Hadamard ratio |det J| / Π‖J_:,i‖ below which J_f is singular
    a_ratio_tol: float = 1e-3  # the same for the rows of A W_q^-1/2 (sqrt(det G / Π G_ii))
    # A step whose |qdot_d,i| exceeds this many times joint i's velocity limit (or, for a joint
    # without one, implausible_qdot [rad/s|m/s]) is beyond what any limit allows: it is held
    # (IMPLAUSIBLE_RESULT), so one absurd sample cannot move q_cmd, and the state, for good.
    implausible_factor: float = 10.0
    implausible_qdot: float = 100.0
    # [m|rad] the start-up closure's whole-SE(3) residual that counts as closed (None: the
    # model's, itasc_spec.model.startup.TOL, in double; the float table's in float)
    startup_tol: float | None = None
    # Kernels longer than 1.5 × this many instructions are cut into pieces of about this size,
    # each compiled as its own unit, in parallel (0: one piece). gcc's time grows faster than a
    # function's length, so this also lowers the total compile time.
    piece_size: int = 1000
    # Targets (footprint.TARGETS: host, cortex-m7, cortex-m4f) to compile the built library
    # for once more, recording text/data/bss, the worst stack path and the struct sizes of
    # each in the manifest (c.footprint); a target whose compiler is missing is listed as
    # skipped. () records none (each target costs about a second of compiling).
    footprint: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision {self.precision!r}: expected one of {PRECISIONS}")
        for f in fields(self):
            if getattr(self, f.name) is None and f.name in PRECISION_TOLERANCES[self.precision]:
                value = PRECISION_TOLERANCES[self.precision][f.name]
                object.__setattr__(self, f.name, value)  # frozen: set once, here

    @property
    def real(self) -> str:
        """The C type of the controller's numbers."""
        return self.precision

    def tolerance(self, name: str) -> float:
        """A tolerance by field name, resolved for the precision (never None)."""
        value = getattr(self, name)
        assert value is not None, name
        return float(value)

    def cflags(self) -> list[str]:
        """Compiler flags for the controller's own source (without -fPIC or sanitizers)."""
        return [self.std, *self.optimize, *self.warnings, *self.extra_cflags]
