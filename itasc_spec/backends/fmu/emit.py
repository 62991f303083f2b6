"""Emit ``NAME.fmu`` (FMI 2.0 Co-Simulation) and ``manifest.json``; build its linux64 binary.

The FMU holds the C backend's capsule (``NAME.c``, ``NAME.h``) unchanged, the fmi2 wrapper
``NAME_fmi2.c`` rendered from a template, the FMI 2.0 headers that ship with fmpy and a
``buildDescription.xml``: everything an importer needs to rebuild the binary (``fmpy compile``
does, from the modelDescription's ``SourceFiles``).
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import io
import re
import uuid
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

import casadi as ca
import jinja2
import numpy as np

from itasc_spec.backends.base import Backend, Written, double_only
from itasc_spec.backends.c import BACKEND as C_BACKEND
from itasc_spec.backends.c import render as render_capsule
from itasc_spec.backends.c.api import CApi, ascii_text
from itasc_spec.backends.c.emit import PIECE_SIZE
from itasc_spec.backends.fmu.build import FmuBuild, build_binary
from itasc_spec.backends.fmu.config import (
    FMI_VERSION,
    INDEX_BASE,
    PLATFORM,
    Causality,
    FmuConfig,
    LogCategory,
    Variability,
)
from itasc_spec.backends.fmu.controller import FmuController
from itasc_spec.backends.fmu.variables import Variables, describe_variables
from itasc_spec.errors import GeneratorError
from itasc_spec.manifest import Manifest, read_manifest
from itasc_spec.model import Model
from itasc_spec.provenance import SpecLike

TEMPLATES = Path(__file__).parent / "templates"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # fixed: the archive is byte-identical for the same spec
# The C math library for importers that rebuild from the FMI 2.0 SourceFiles: FMI 2.0 cannot
# name a library (buildDescription.xml, FMI 3.0, does: <Library name="m">), and fmpy compile
# (cmake) links what SourceFiles lists and nothing else, so a host without libm failed to load
# the rebuilt binary (undefined symbol: sincos). A file named *.o is handed to the linker, and
# GNU ld reads a file that is no object as a linker script: INPUT(-lm) links libm.
LINK_LIBM = "link_libm.o"
LINK_LIBM_SCRIPT = """\
/* link_libm.o: a GNU ld linker script, not an object file. It is listed in the
 * modelDescription's SourceFiles so that an FMI 2.0 importer that links the listed files
 * (fmpy compile: cmake hands *.o files to the linker) also links the C math library, which
 * FMI 2.0 has no other way to ask for. Linkers other than GNU ld's family (MSVC, whose C
 * runtime holds the math functions) do not need it: leave it out of their link. */
INPUT(-lm)
"""


@dataclass(frozen=True)
class FmuSources:
    """The rendered files of one FMU (paths inside the archive → text) and their description."""

    name: str
    guid: str
    files: dict[str, str]  # modelDescription.xml, sources/…, documentation/…
    variables: Variables
    api: CApi
    manifest_extra: dict[str, Any]
    parts: int  # units the controller's NAME.c compiles as (Kernel.parts)


def fmi_headers() -> dict[str, str]:
    """The FMI 2.0 headers (2-clause BSD, Modelica Association) shipped inside fmpy."""
    import fmpy

    folder = Path(fmpy.__file__).parent / "c-code"
    missing = [h for h in FMI_HEADERS if not (folder / h).is_file()]
    if missing:
        raise FileNotFoundError(f"fmpy's FMI headers {missing} not found in {folder}")
    return {h: (folder / h).read_text(encoding="utf-8") for h in FMI_HEADERS}


def _license(header: str) -> str:
    """The copyright and license notice of an FMI header, as the license asks to reproduce."""
    match = re.search(r"Copyright \(C\).*?(?=\*/)", header, re.S)
    if match is None:
        raise GeneratorError("no license notice found in the FMI header")
    lines = [line.strip() for line in match.group(0).splitlines()]
    return "FMI 2.0 header files (sources/fmi2*.h)\n\n" + "\n".join(lines).strip() + "\n"


@functools.cache
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )
    env.filters["x"] = lambda s: escape(str(s), {'"': "&quot;"})
    return env


def _kind(causality: Causality, variability: Variability) -> str:
    if causality is Causality.INPUT:
        return "INPUT"
    if causality is Causality.OUTPUT:
        return "OUTPUT"
    return "FIXED" if variability is Variability.FIXED else "TUNABLE"


def _guid(capsule: dict[str, str], variables: Variables, config: FmuConfig) -> str:
    h = hashlib.sha256()
    for name in sorted(capsule):
        h.update(name.encode() + b"\0" + capsule[name].encode() + b"\0")
    h.update(repr(variables).encode())
    for template in ("fmi2.c.j2", "modelDescription.xml.j2"):  # the wrapper's own code
        h.update((TEMPLATES / template).read_bytes())
    h.update(repr((config.step_tolerance, config.max_steps_per_call)).encode())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "itasc_spec:" + h.hexdigest())) + "}"


def render(
    f: ca.Function,
    data: Manifest,
    input_starts: dict[str, Any] | None = None,
    config: FmuConfig | None = None,
    *,
    startup: ca.Function,
) -> FmuSources:
    """The files of the FMU of step Function ``f`` with manifest ``data`` (deterministic).

    ``input_starts``: start values of inputs by signal (e.g. ``y_d`` at the outputs' values at
    nominal_q, so that the FMU holds still when nothing is connected); others start at 0,
    ``q`` at the spec's ``nominal_q``.
    """
    config = config or FmuConfig()
    capsule = render_capsule(f, data, config.c, startup=startup)
    api, name = capsule.api, data.name
    starts = {"q": list(data.nominal_q)}
    for k, v in (input_starts or {}).items():
        starts[k] = np.asarray(v, dtype=float).ravel(order="F").tolist()
    variables = describe_variables(api, data, starts)
    capsule_files = {k: v for k, v in capsule.files.items() if k != "Makefile"}
    if len(variables.blocks) > 255:
        raise GeneratorError(
            f"{len(variables.blocks)} variable blocks: the wrapper indexes 255 at most"
        )
    guid = _guid(capsule_files, variables, config)
    c_sources = [f"{name}.c", f"{name}_fmi2.c"]
    link_inputs = [LINK_LIBM]  # FMI 2.0 SourceFiles only: see LINK_LIBM_SCRIPT
    period = float(np.asarray(data.defaults["period"]).ravel()[0])
    nonzero_starts = {
        b.member: [
            (v.index, v.start)
            for v in variables.variables
            if v.block == b.name and v.start not in (None, "0.0")
        ]
        for b in variables.blocks
        if b.causality is Causality.INPUT
    }
    context = {
        "p": name,
        "P": api.upper,
        "api": api,
        "vars": variables,
        "guid": guid,
        "sha256": data.spec_sha256,
        "spec_file": ascii_text(Path(data.spec).name),
        "description": f"iTaSC controller of the spec {Path(data.spec).name} ("
        + ", ".join(
            f"{k} {what}{'s' if k != 1 else ''}"
            for k, what in (
                (data.n_joints, "joint"),
                (data.n_outputs, "output"),
                (data.n_tasks, "task"),
            )
        )
        + ")",
        "generator": data.generator,
        "casadi_version": capsule.kernel.casadi_version,
        "sources": c_sources,
        "link_inputs": link_inputs,
        "units": variables.units(),
        "categories": list(LogCategory),
        "period": repr(period),
        "outputs": [
            i + 1 for i, v in enumerate(variables.variables) if v.causality is Causality.OUTPUT
        ],
        "kinds": {b.name: _kind(b.causality, b.variability) for b in variables.blocks},
        "block_of": [i for i, b in enumerate(variables.blocks) for _ in range(b.size)],
        "step_tol": repr(float(config.step_tolerance)),
        "max_steps": int(config.max_steps_per_call),
        "msg_size": int(config.log_message_size),
        "index_base": INDEX_BASE,
        "input_starts": nonzero_starts,
        "cflags": " ".join([config.c.std, *config.c.optimize]),  # no -Werror for others
    }
    env = _environment()
    headers = fmi_headers()
    files = {
        "modelDescription.xml": env.get_template("modelDescription.xml.j2").render(context),
        **{f"sources/{k}": v for k, v in capsule_files.items()},
        f"sources/{name}_fmi2.c": env.get_template("fmi2.c.j2").render(context),
        "sources/buildDescription.xml": env.get_template("buildDescription.xml.j2").render(context),
        f"sources/{LINK_LIBM}": LINK_LIBM_SCRIPT,
        **{f"sources/{h}": text for h, text in headers.items()},
        "documentation/licenses/fmi2-headers.txt": _license(headers["fmi2Functions.h"]),
    }
    extra = {
        "fmu": {
            "file": f"{name}.fmu",
            "fmi_version": FMI_VERSION,
            "model_identifier": name,
            "guid": guid,
            "naming": f"structured, {INDEX_BASE}-based: q[1], C_y[row,column]",
            "status_value_reference": variables.status_vr,
            "blocks": [
                {
                    "name": b.name,
                    "signal": b.signal,
                    "causality": b.causality.value,
                    "variability": b.variability.value,
                    "first_value_reference": b.base,
                    "shape": [b.rows, b.cols],
                }
                for b in variables.blocks
            ],
            "step_tolerance": config.step_tolerance,
            "max_steps_per_call": config.max_steps_per_call,
        },
        "c": api.manifest_section(capsule.kernel, f"{name}.fmu", config.c.cflags()),
    }
    return FmuSources(name, guid, files, variables, api, extra, capsule.kernel.parts)


def _zip(files: dict[str, bytes]) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(files):
            info = zipfile.ZipInfo(path, _ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            executable = path.startswith("binaries/")
            info.external_attr = (0o755 if executable else 0o644) << 16
            zf.writestr(info, files[path])
    return buf.getvalue()


class FmuBackend(Backend):
    name = "fmu"
    summary = "an FMI 2.0 Co-Simulation FMU holding the C capsule (NAME.fmu), run through fmpy"
    builds = True
    options = (PIECE_SIZE,)  # the capsule's: the C backend's option

    def config(self, args: argparse.Namespace | None = None) -> FmuConfig:
        double_only(args, "fmu", "an FMU's reals are fmi2Real (double)")
        return FmuConfig(c=C_BACKEND.config(args))

    def write(
        self, model: Model, data: Manifest, folder: Path, config: Any, build: bool
    ) -> Written:
        y_d = model.default_inputs()["y_d"]
        startup = model.startup_function()
        sources = render(model.step_function(), data, {"y_d": y_d}, config, startup=startup)
        name = sources.name
        tree = folder / ".fmu"
        for path, text in sources.files.items():
            target = tree / path
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8", newline="\n")
        result = build_binary(tree, name, config, sources.parts) if build else None
        content = {
            p.relative_to(tree).as_posix(): p.read_bytes() for p in tree.rglob("*") if p.is_file()
        }
        (folder / f"{name}.fmu").write_bytes(_zip(content))
        sections = dict(sources.manifest_extra)
        sections["fmu"] = {
            **sections["fmu"],
            "platforms": [PLATFORM] if build else [],
            "files": sorted(content),
        }
        for p in sorted(tree.rglob("*"), reverse=True):
            p.unlink() if p.is_file() else p.rmdir()
        tree.rmdir()
        return Written([f"{name}.fmu"], sections, result)

    def relocated(self, build_result: Any, folder: Path) -> FmuBuild:
        r: FmuBuild = build_result
        return FmuBuild(folder / f"{r.path.stem}.fmu", r.seconds, r.commands)

    def open(
        self, folder: Path, params: Mapping[str, Any] | None = None, spec: SpecLike | None = None
    ) -> FmuController:
        data = read_manifest(folder, "fmu", spec)
        return FmuController(Path(folder) / data.sections["fmu"]["file"], params)


BACKEND = FmuBackend()
emit = BACKEND.emit
emit_and_build = BACKEND.emit_and_build
