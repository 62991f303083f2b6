"""C backend: a self-contained, allocation-free C99 controller and its ctypes loader."""

from itasc_spec.backends.c.build import BuildError, BuildResult, build
from itasc_spec.backends.c.config import CConfig, Status
from itasc_spec.backends.c.emit import BACKEND, FLOAT_BACKEND, emit, emit_and_build, render
from itasc_spec.backends.c.kernel import KernelError
from itasc_spec.backends.c.loader import CController, CLibrary, load

__all__ = [
    "BACKEND",
    "FLOAT_BACKEND",
    "BuildError",
    "BuildResult",
    "CConfig",
    "CController",
    "CLibrary",
    "KernelError",
    "Status",
    "build",
    "emit",
    "emit_and_build",
    "load",
    "render",
]
