"""Compile an FMU's sources into ``binaries/linux64/NAME.so`` (argument lists, never a shell)."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path

from itasc_spec.backends.c.build import run_tool, run_tools
from itasc_spec.backends.c.config import part_defines
from itasc_spec.backends.fmu.config import PLATFORM, FmuConfig


@dataclass(frozen=True)
class FmuBuild:
    path: Path  # the binary while building, NAME.fmu once emitted
    seconds: float  # wall time of compiling and linking
    commands: tuple[tuple[str, ...], ...]


def build_binary(
    tree: Path, name: str, config: FmuConfig | None = None, parts: int = 1
) -> FmuBuild:
    """``tree/sources/{NAME.c, NAME_fmi2.c}`` → ``tree/binaries/linux64/NAME.so``.

    The capsule and the wrapper are compiled with the C backend's flags (strict warnings as
    errors) plus ``-fPIC``, hidden symbols and any sanitizer flags, in parallel, ``NAME.c`` as
    its ``parts`` units (``Kernel.parts``); the object files are kept out of the tree.
    """
    config = config or FmuConfig()
    tree = Path(tree).resolve()
    sources = tree / "sources"
    target = tree / "binaries" / PLATFORM / f"{name}.so"
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"{name}_fmu_build_") as tmp:
        units = [
            (f"{name}.c", d, f"{name}.part{k}.o") for k, d in enumerate(part_defines(name, parts))
        ]
        units.append((f"{name}_fmi2.c", (), f"{name}_fmi2.o"))
        objects = [str(Path(tmp) / obj) for _, _, obj in units]
        compiles = [
            (config.c.cc, *config.compile_flags(), *d, f"-I{sources}", "-c", str(sources / src),
             "-o", obj)
            for (src, d, _), obj in zip(units, objects, strict=True)
        ]  # fmt: skip
        link = (config.c.cc, *config.link_flags(), "-o", str(target), *objects, "-lm")
        seconds = run_tools(compiles) + run_tool(link)
        commands = [*compiles, link]
    return FmuBuild(target, seconds, tuple(commands))
