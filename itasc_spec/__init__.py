"""itasc_spec: compile constraint-based hybrid position-impedance-force tasks with CasADi."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from itasc_spec.errors import SpecError, SpecErrors
from itasc_spec.model import Model
from itasc_spec.spec import Spec, load_spec

__all__ = ["Model", "Spec", "SpecError", "SpecErrors", "load", "load_spec"]
__version__ = "0.1.0"


def load(
    path: str | Path, modes: Mapping[str, str] | None = None, *, limits: bool | None = None
) -> Model:
    """Validate the spec at ``path`` and build its symbolic model.

    ``modes`` overrides output modes without editing the file, e.g. ``{"h": "force"}``;
    ``limits`` overrides ``solver.limits`` (False: eq. 8 without the joint limit handling).
    Raises :class:`SpecError`, or :class:`SpecErrors` (``.errors``) when there are several.
    """
    return Model(load_spec(path, modes, limits))
