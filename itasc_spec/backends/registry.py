"""``--target`` name → emitter. Each emitter takes (model, out folder, CLI args)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model

if TYPE_CHECKING:
    from itasc_spec.backends.c import CConfig

Emitter = Callable[[Model, Path, argparse.Namespace], list[Path]]


def _double_only(args: argparse.Namespace, target: str, why: str) -> None:
    """--precision float is for --target c only: a one-line error naming the flag."""
    precision = getattr(args, "precision", None)
    if precision not in (None, "double"):
        raise SpecError(
            Location("<command line>"),
            f"--precision {precision}",
            f"{why}; a {precision} controller is a --target c build",
            f"--precision double (or leave it out) for --target {target}",
        )


def _casadi(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.casadi import emit

    _double_only(args, "casadi", "a CasADi Function computes in double")

    return emit(model, out)


def _c_config(args: argparse.Namespace) -> CConfig:
    from itasc_spec.backends.c import CConfig
    from itasc_spec.backends.c.footprint import TARGETS

    size = getattr(args, "piece_size", None)
    precision = getattr(args, "precision", None) or "double"
    footprint = tuple(TARGETS) if getattr(args, "footprint", False) else ()
    if size is None:
        return CConfig(precision=precision, footprint=footprint)
    return CConfig(piece_size=size, precision=precision, footprint=footprint)


def _c(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.c import emit

    build = not getattr(args, "no_build", False)
    return emit(model, out, _c_config(args), build_library=build)


def _fmu(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.fmu import FmuConfig, emit

    _double_only(args, "fmu", "an FMU's reals are fmi2Real (double)")

    build = not getattr(args, "no_build", False)
    return emit(model, out, FmuConfig(c=_c_config(args)), build_library=build)


TARGETS: dict[str, Emitter] = {"casadi": _casadi, "c": _c, "fmu": _fmu}
