"""Emit ``NAME.h``, ``NAME.c``, ``Makefile`` and ``manifest.json``; build ``libNAME.so``."""

from __future__ import annotations

import argparse
import functools
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2

from itasc_spec.backends.base import Backend, Option, Written, whole_number
from itasc_spec.backends.c.api import CApi, ascii_text, describe
from itasc_spec.backends.c.build import BuildResult, build
from itasc_spec.backends.c.config import PRECISION_TOLERANCES, PRECISIONS, CConfig
from itasc_spec.backends.c.footprint import measure, target
from itasc_spec.backends.c.kernel import Kernel, generate_kernel
from itasc_spec.backends.c.loader import CController, load
from itasc_spec.errors import GeneratorError
from itasc_spec.manifest import Manifest
from itasc_spec.model import Model
from itasc_spec.provenance import SpecLike

TEMPLATES = Path(__file__).parent / "templates"


@dataclass(frozen=True)
class Sources:
    """The rendered files of one controller and what they were made from."""

    files: dict[str, str]  # file name → text
    api: CApi
    kernel: Kernel
    manifest_extra: dict[str, Any]  # the manifest's "c" section


@functools.cache
def _environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(TEMPLATES)),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def render(
    f: ca.Function,
    data: Manifest,
    config: CConfig | None = None,
    *,
    startup: ca.Function,
) -> Sources:
    """The C sources of step Function ``f`` and start-up closure Function ``startup``
    (``Model.startup_function()``) with manifest ``data`` (deterministic)."""
    config = config or CConfig()
    name = data.name
    kernel = generate_kernel(f, name, config.piece_size, config.real)
    startup_kernel = generate_kernel(startup, f"{name}_startup", 0, config.real)
    api = describe(f, data, kernel, config)
    context = {
        "p": name,
        "P": api.upper,
        "s": api.suffix,  # of the precision's literals and math functions: "" or "f"
        "api": api,
        "kernel": kernel,
        "startup": startup_kernel,
        "startup_seeds": data.startup.seeds,
        "startup_iterations": data.startup.iterations,
        "sha256": data.spec_sha256,
        "spec_file": ascii_text(Path(data.spec).name),
        "generator": data.generator,
        "casadi_version": kernel.casadi_version,
        "cc": config.cc,
        "cflags": " ".join(config.cflags()),
    }
    env = _environment()
    files = {
        f"{name}.h": env.get_template("header.h.j2").render(context),
        f"{name}.c": env.get_template("source.c.j2").render(context),
        "Makefile": env.get_template("Makefile.j2").render(context),
    }
    for fname, text in files.items():
        if not text.isascii():
            raise GeneratorError(f"generated {fname} is not ASCII")
    section = {"c": api.manifest_section(kernel, f"lib{name}.so", config.cflags())}
    return Sources(files, api, kernel, section)


def footprints(folder: Path, name: str, parts: int, config: CConfig) -> dict[str, Any]:
    """Per target of ``config.footprint``: its :class:`~footprint.Footprint` as a dict, or
    ``{"skipped": reason}`` when its compiler or binutils are not installed."""
    out: dict[str, Any] = {}
    for name_ in config.footprint:
        tgt = target(name_)
        if not tgt.available():
            out[name_] = {"skipped": f"{tgt.cc} (and its size, nm) not installed"}
        else:
            out[name_] = measure(folder, name, parts, config, name_).as_dict()
    return out


PIECE_SIZE = Option(
    ("--piece-size",),
    "cut the kernel into pieces of about N instructions that compile in parallel "
    "(default 1000; 0: one function)",
    {"metavar": "N", "type": whole_number},
)
PRECISION = Option(
    ("--precision",),
    "the C type of the controller's numbers (default double; float for an FPU without double "
    "precision, e.g. a Cortex-M4F)",
    {"choices": PRECISIONS},
)
FOOTPRINT = Option(
    ("--footprint",),
    "also compile the library for the host, a Cortex-M7 and a Cortex-M4F (these two when "
    "arm-none-eabi-gcc is installed) and record each build's text/data/bss, worst stack path "
    "and struct sizes in manifest.json",
    {"action": "store_true"},
)


class CBackend(Backend):
    summary = "an allocation-free C99 controller (NAME.c/.h, libNAME.so/.a) and its loader"
    builds = True
    options = (PIECE_SIZE, PRECISION, FOOTPRINT)

    def __init__(self, name: str = "c", precision: str = "double") -> None:
        self.name, self.precision = name, precision
        self.target = precision == "double"  # c-float: --target c --precision float

    @property
    def manifest_target(self) -> str:
        return "c"  # one loader reads either precision (the manifest's c.precision)

    def config(self, args: argparse.Namespace | None = None) -> CConfig:
        from itasc_spec.backends.c.footprint import TARGETS

        size = getattr(args, "piece_size", None)
        precision = getattr(args, "precision", None) or self.precision
        footprint = tuple(TARGETS) if getattr(args, "footprint", False) else ()
        if size is None:
            return CConfig(precision=precision, footprint=footprint)
        return CConfig(piece_size=size, precision=precision, footprint=footprint)

    def manifest(self, model: Model, config: Any) -> Manifest:
        """The model's manifest with its precision's tolerances (float: coarser closure)."""
        data = super().manifest(model, config)
        changed = PRECISION_TOLERANCES[config.precision]
        tolerances = replace(
            data.tolerances, **{k: v for k, v in changed.items() if k != "startup"}
        )
        startup = replace(data.startup, tol=changed.get("startup", data.startup.tol))
        return replace(data, tolerances=tolerances, startup=startup)

    def write(
        self, model: Model, data: Manifest, folder: Path, config: Any, build_it: bool
    ) -> Written:
        sources = render(
            model.step_function(config.real), data, config, startup=model.startup_function()
        )
        for fname, text in sources.files.items():
            (folder / fname).write_text(text, encoding="utf-8", newline="\n")
        result = build(folder, data.name, config, sources.kernel.parts) if build_it else None
        products = []
        if result is not None:
            products.append(result.shared.name)
            if result.static is not None:
                products.append(result.static.name)
            if config.footprint:
                parts = sources.kernel.parts
                sources.manifest_extra["c"]["footprint"] = footprints(
                    folder, data.name, parts, config
                )
        return Written(list(sources.files), sources.manifest_extra, result, products)

    def relocated(self, build_result: Any, folder: Path) -> BuildResult:
        r: BuildResult = build_result
        static = None if r.static is None else folder / r.static.name
        return BuildResult(folder / r.shared.name, static, r.seconds, r.commands)

    def open(
        self, folder: Path, params: Mapping[str, Any] | None = None, spec: SpecLike | None = None
    ) -> CController:
        return load(folder, spec).controller(params)


BACKEND = CBackend()
# the runtime's --backend c-float: the same library with float reals
FLOAT_BACKEND = CBackend("c-float", "float")
emit = BACKEND.emit
emit_and_build = BACKEND.emit_and_build
