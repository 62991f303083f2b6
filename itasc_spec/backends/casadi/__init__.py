"""CasADi backend: the serialised step Function, its manifest, and a controller over it."""

from itasc_spec.backends.casadi.controller import CasadiBatch, CasadiController
from itasc_spec.backends.casadi.emit import BACKEND, emit, emit_and_build, load

__all__ = ["BACKEND", "CasadiBatch", "CasadiController", "emit", "emit_and_build", "load"]
