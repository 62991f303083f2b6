"""Settings of the FMU backend and the FMI 2.0 constants its templates and loader share."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from itasc_spec.backends.c.config import CConfig

FMI_VERSION = "2.0"
PLATFORM = "linux64"  # binaries/<platform>/ of an FMI 2.0 FMU built here
# modelDescription variable names: FMI's "structured" convention, 1-based as in Modelica:
# q[1] … q[NQ]; matrices by [row,column], e.g. C_y[1,2]; scalars bare (damping, period).
INDEX_BASE = 1
# An output that becomes controller state is named after the state (q_cmd_next → q_cmd), as in
# the C capsule's outputs: itasc_spec.model.signals.published_name.


class Causality(enum.Enum):
    INPUT = "input"
    OUTPUT = "output"
    PARAMETER = "parameter"


class Variability(enum.Enum):
    CONTINUOUS = "continuous"
    DISCRETE = "discrete"
    FIXED = "fixed"
    TUNABLE = "tunable"


class LogCategory(enum.Enum):
    """The FMU's log categories (``fmi2SetDebugLogging``); errors and warnings start enabled."""

    ERROR = ("logStatusError", "refused calls: bad step sizes, out-of-range values, wrong state")
    WARNING = ("logStatusWarning", "held controller steps, a loop that did not close at init")
    CALLS = ("logCalls", "every fmi2 call (debug logging)")

    @property
    def fmi_name(self) -> str:
        return self.value[0]

    @property
    def description(self) -> str:
        return self.value[1]


@dataclass(frozen=True)
class FmuConfig:
    """How the FMU backend emits and builds ``NAME.fmu``.

    ``c`` is the C backend's configuration: the capsule inside the FMU is the same C, built with
    the same flags (and tolerances). The wrapper adds ``-fvisibility=hidden`` so that only the
    fmi2 functions are exported; ``sanitize`` flags (e.g. ``-fsanitize=address,undefined``)
    go on both compile and link lines.
    """

    c: CConfig = field(default_factory=CConfig)
    # fmi2DoStep accepts h as n controller periods if |h - n·period| <= step_tolerance·period
    step_tolerance: float = 1e-6
    # … and at most this many periods in one fmi2DoStep (1 s at 1 kHz; a few ms of work): the
    # inputs are held over the call, so a long one runs the controller blind
    max_steps_per_call: int = 1000
    sanitize: tuple[str, ...] = ()
    hidden_symbols: bool = True
    log_message_size: int = 512  # bytes of the wrapper's message buffer (messages are cut)

    def compile_flags(self) -> list[str]:
        flags = [*self.c.cflags(), "-fPIC", *self.sanitize]
        if self.hidden_symbols:
            flags.append("-fvisibility=hidden")
        return flags

    def link_flags(self) -> list[str]:
        return ["-shared", *self.sanitize]
