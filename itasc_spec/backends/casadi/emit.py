"""Write ``NAME.casadi`` and ``manifest.json``.

``NAME.casadi`` holds the serialised step Function, then the start-up closure's
(``Model.startup_function()``): ``casadi.Function.load`` reads the first, the step.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import casadi as ca

from itasc_spec.backends.base import Backend, Written, double_only
from itasc_spec.backends.casadi.controller import CasadiController
from itasc_spec.manifest import Manifest, read_manifest
from itasc_spec.model import Model
from itasc_spec.provenance import SpecLike


class CasadiBackend(Backend):
    name = "casadi"
    summary = "the step Function serialised by CasADi (NAME.casadi), run from Python"

    def config(self, args: argparse.Namespace | None = None) -> None:
        double_only(args, "casadi", "a CasADi Function computes in double")
        return None

    def write(
        self, model: Model, data: Manifest, folder: Path, config: Any, build: bool
    ) -> Written:
        file = f"{data.name}.casadi"
        packed = ca.FileSerializer(str(folder / file))
        packed.pack(model.step_function())
        packed.pack(model.startup_function())
        del packed  # written and closed
        return Written([file], {"function_file": file, "functions": ["step", "startup"]})

    def open(
        self, folder: Path, params: Mapping[str, Any] | None = None, spec: SpecLike | None = None
    ) -> CasadiController:
        data = read_manifest(folder, self.name, spec)
        packed = ca.FileDeserializer(str(Path(folder) / data.sections["function_file"]))
        function, startup = packed.unpack(), packed.unpack()
        return CasadiController(function, data, params, startup=startup)


BACKEND = CasadiBackend()
emit = BACKEND.emit
emit_and_build = BACKEND.emit_and_build


def load(folder: str | Path, spec: SpecLike | None = None) -> tuple[ca.Function, dict[str, Any]]:
    """The step Function and the manifest, as the JSON of ``manifest.json``, of a folder written
    by :func:`emit` (for a controller: ``BACKEND.open(folder)``); with ``spec``, a
    :class:`~itasc_spec.provenance.StaleBuild` if it was built from another version of it."""
    data = read_manifest(folder, "casadi", spec)
    function = ca.Function.load(str(Path(folder) / data.sections["function_file"]))
    return function, data.to_json()
