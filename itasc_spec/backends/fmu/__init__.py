"""FMU backend: the C capsule as an FMI 2.0 Co-Simulation FMU, and an fmpy-driven controller."""

from itasc_spec.backends.fmu.build import FmuBuild, build_binary
from itasc_spec.backends.fmu.config import FmuConfig
from itasc_spec.backends.fmu.emit import BACKEND, FmuSources, emit, emit_and_build, render

__all__ = [
    "BACKEND",
    "FmuBuild",
    "FmuConfig",
    "FmuSources",
    "build_binary",
    "emit",
    "emit_and_build",
    "render",
]
