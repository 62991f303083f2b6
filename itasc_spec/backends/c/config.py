"""Settings of the C backend. The status bits and tolerances are the model's, for every backend
(:mod:`itasc_spec.model.status`); a float build coarsens two (:data:`PRECISION_TOLERANCES`)."""

from __future__ import annotations

from dataclasses import dataclass

from itasc_spec.errors import GeneratorError
from itasc_spec.model.status import HOLDS, Status

__all__ = [
    "HOLDS",
    "PRECISIONS",
    "PRECISION_TOLERANCES",
    "STRICT_WARNINGS",
    "CConfig",
    "Status",
    "part_defines",
    "part_macro",
]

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
# What a precision changes in the manifest's status tolerances (``closure``: Tolerances) and
# start-up closure (``startup``: StartupInfo.tol). A float step resolves a closure residual of
# about 1e-7 m|rad (float's epsilon times the link lengths), so its closure counts as converged
# at 1e-5 and the start-up search's at 1e-6.
PRECISION_TOLERANCES: dict[str, dict[str, float]] = {
    "double": {},
    "float": {"closure": 1e-5, "startup": 1e-6},
}


@dataclass(frozen=True)
class CConfig:
    """How the C backend emits and builds a controller.

    The status tolerances (the manifest's, :class:`~itasc_spec.model.status.Tolerances`) are
    baked into the header as macros (``NAME_CLOSURE_TOL`` …). ``precision`` is the C type of
    every number of the controller (``double``, or ``float`` for an FPU without double
    precision: float literals and math functions, no promotion to double); a float build's
    manifest has that precision's tolerances (:data:`PRECISION_TOLERANCES`).
    """

    cc: str = "gcc"
    std: str = "-std=c99"
    optimize: tuple[str, ...] = ("-O2",)
    warnings: tuple[str, ...] = STRICT_WARNINGS
    extra_cflags: tuple[str, ...] = ()
    precision: str = "double"  # one of PRECISIONS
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
            raise GeneratorError(f"precision {self.precision!r}: expected one of {PRECISIONS}")

    @property
    def real(self) -> str:
        """The C type of the controller's numbers."""
        return self.precision

    def cflags(self) -> list[str]:
        """Compiler flags for the controller's own source (without -fPIC or sanitizers)."""
        return [self.std, *self.optimize, *self.warnings, *self.extra_cflags]
