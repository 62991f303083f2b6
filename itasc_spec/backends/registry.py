"""The backends by name (``compile --target``, ``simulate --backend``): one line each.

A backend's module holds ``BACKEND``, an :class:`~itasc_spec.backends.base.Backend`; it is
imported when first asked for (the FMU backend needs fmpy, the C backend a compiler only when
it builds).
"""

from __future__ import annotations

import importlib

from itasc_spec.backends.base import Backend

BACKENDS: dict[str, str] = {  # name → the module holding its BACKEND (or module:attribute)
    "casadi": "itasc_spec.backends.casadi",
    "c": "itasc_spec.backends.c",
    "c-float": "itasc_spec.backends.c:FLOAT_BACKEND",  # the C library built with float reals
    "fmu": "itasc_spec.backends.fmu",
}


def backend(name: str) -> Backend:
    """The backend registered as ``name`` (KeyError naming the valid ones if there is none)."""
    if name not in BACKENDS:
        raise KeyError(f"no backend {name!r}; backends: {', '.join(BACKENDS)}")
    module, _, attribute = BACKENDS[name].partition(":")
    found: Backend = getattr(importlib.import_module(module), attribute or "BACKEND")
    return found
