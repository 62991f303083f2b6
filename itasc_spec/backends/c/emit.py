"""Emit ``NAME.h``, ``NAME.c``, ``Makefile`` and ``manifest.json``; build ``libNAME.so``."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import jinja2

from itasc_spec.backends.c.api import CApi, ascii_text, describe
from itasc_spec.backends.c.build import BuildResult, build
from itasc_spec.backends.c.checks import with_checks
from itasc_spec.backends.c.config import CConfig
from itasc_spec.backends.c.footprint import measure, target
from itasc_spec.backends.c.kernel import Kernel, generate_kernel
from itasc_spec.backends.casadi.emit import write_manifest
from itasc_spec.backends.staging import staged_dir
from itasc_spec.manifest import manifest
from itasc_spec.model import Model

TEMPLATES = Path(__file__).parent / "templates"


@dataclass(frozen=True)
class Sources:
    """The rendered files of one controller and what they were made from."""

    files: dict[str, str]  # file name → text
    api: CApi
    kernel: Kernel
    manifest_extra: dict[str, Any]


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
    data: dict[str, Any],
    config: CConfig | None = None,
    *,
    startup: ca.Function,
) -> Sources:
    """The C sources of step Function ``f`` and start-up closure Function ``startup``
    (``Model.startup_function()``) with manifest ``data`` (deterministic)."""
    config = config or CConfig()
    name = data["name"]
    checked = with_checks(f)
    kernel = generate_kernel(checked, name, config.piece_size, config.real)
    startup_kernel = generate_kernel(startup, f"{name}_startup", 0, config.real)
    api = describe(checked, data, kernel, config)
    context = {
        "p": name,
        "P": api.upper,
        "s": api.suffix,  # of the precision's literals and math functions: "" or "f"
        "api": api,
        "kernel": kernel,
        "startup": startup_kernel,
        "startup_seeds": data["startup"]["seeds"],
        "startup_iterations": data["startup"]["iterations"],
        "sha256": data["spec_sha256"],
        "spec_file": ascii_text(Path(data["spec"]).name),
        "generator": data["generator"],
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
            raise ValueError(f"generated {fname} is not ASCII")
    extra = {
        "target": "c",
        "c": api.manifest_section(kernel, f"lib{name}.so", config.cflags()),
    }
    return Sources(files, api, kernel, extra)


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


def emit(
    model: Model, out: Path, config: CConfig | None = None, build_library: bool = True
) -> list[Path]:
    """Emit (and unless ``build_library`` is false, build) into ``out``, replaced atomically."""
    written, _ = emit_and_build(model, out, config, build_library)
    return written


def emit_and_build(
    model: Model, out: Path, config: CConfig | None = None, build_library: bool = True
) -> tuple[list[Path], BuildResult | None]:
    """As :func:`emit`, also returning the build's result (its compile time) if it built."""
    config = config or CConfig()
    sources = render(
        model.step_function(), manifest(model), config, startup=model.startup_function()
    )
    name = model.spec.name
    out = Path(out)
    result = None
    with staged_dir(out) as tmp:
        for fname, text in sources.files.items():
            (tmp / fname).write_text(text, encoding="utf-8", newline="\n")
        extra = sources.manifest_extra
        if build_library:
            result = build(tmp, name, config, sources.kernel.parts)
            if config.footprint:
                extra["c"]["footprint"] = footprints(tmp, name, sources.kernel.parts, config)
        write_manifest(model, tmp, extra)
    names = [*sources.files, "manifest.json"]
    if result is not None:
        names.append(result.shared.name)
        if result.static is not None:
            names.append(result.static.name)
    if result is not None:
        result = BuildResult(
            out / result.shared.name,
            None if result.static is None else out / result.static.name,
            result.seconds,
            result.commands,
        )
    return [out / n for n in names], result
