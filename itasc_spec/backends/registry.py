"""``--target`` name → emitter. Each emitter takes (model, out folder, CLI args)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from itasc_spec.model import Model

if TYPE_CHECKING:
    from itasc_spec.backends.c import CConfig

Emitter = Callable[[Model, Path, argparse.Namespace], list[Path]]


def _casadi(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.casadi import emit

    return emit(model, out)


def _c_config(args: argparse.Namespace) -> CConfig:
    from itasc_spec.backends.c import CConfig

    size = getattr(args, "piece_size", None)
    return CConfig() if size is None else CConfig(piece_size=size)


def _c(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.c import emit

    build = not getattr(args, "no_build", False)
    return emit(model, out, _c_config(args), build_library=build)


def _fmu(model: Model, out: Path, args: argparse.Namespace) -> list[Path]:
    from itasc_spec.backends.fmu import FmuConfig, emit

    build = not getattr(args, "no_build", False)
    return emit(model, out, FmuConfig(c=_c_config(args)), build_library=build)


TARGETS: dict[str, Emitter] = {"casadi": _casadi, "c": _c, "fmu": _fmu}
