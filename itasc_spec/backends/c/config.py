"""Settings of the C backend and the status codes shared by the generated C and the loader."""

from __future__ import annotations

import enum
from dataclasses import dataclass

# The flags every generated controller must compile cleanly with (issue 3); -Wvla on top.
STRICT_WARNINGS: tuple[str, ...] = (
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wshadow",
    "-Wconversion",
    "-Wmissing-prototypes",
    "-Wvla",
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

    Tolerances are baked into the header as macros (``NAME_CLOSURE_TOL`` …).
    """

    cc: str = "gcc"
    std: str = "-std=c99"
    optimize: tuple[str, ...] = ("-O2",)
    warnings: tuple[str, ...] = STRICT_WARNINGS
    extra_cflags: tuple[str, ...] = ()
    closure_tol: float = 1e-6  # [m|rad] residual above which CLOSURE_NOT_CONVERGED is set
    jf_ratio_tol: float = 1e-3  # Hadamard ratio |det J| / Π‖J_:,i‖ below which J_f is singular
    a_ratio_tol: float = 1e-3  # the same for the rows of A W_q^-1/2 (sqrt(det G / Π G_ii))
    # A step whose |qdot_d,i| exceeds this many times joint i's velocity limit (or, for a joint
    # without one, implausible_qdot [rad/s|m/s]) is beyond what any limit allows: it is held
    # (IMPLAUSIBLE_RESULT), so one absurd sample cannot move q_cmd, and the state, for good.
    implausible_factor: float = 10.0
    implausible_qdot: float = 100.0
    # Kernels longer than 1.5 × this many instructions are cut into pieces of about this size,
    # each compiled as its own unit, in parallel (0: one piece). gcc's time grows faster than a
    # function's length, so this also lowers the total compile time.
    piece_size: int = 1000

    def cflags(self) -> list[str]:
        """Compiler flags for the controller's own source (without -fPIC or sanitizers)."""
        return [self.std, *self.optimize, *self.warnings, *self.extra_cflags]
