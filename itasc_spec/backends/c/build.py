"""Compile a generated controller: the compiler is run with an argument list, never a shell."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from itasc_spec.backends.c.config import CConfig, part_defines
from itasc_spec.errors import BuildFailure


class BuildError(BuildFailure):
    """The C compiler (or archiver) failed; the message holds its command and output."""


@dataclass(frozen=True)
class BuildResult:
    shared: Path  # libNAME.so
    static: Path | None  # libNAME.a (None without an archiver)
    seconds: float  # wall time of compiling and linking
    commands: tuple[tuple[str, ...], ...]


def run_tool(cmd: Sequence[str | Path], cwd: Path | None = None) -> float:
    """Run one build command; its wall time in seconds, or a BuildError with its output."""
    args = [str(a) for a in cmd]
    start = time.perf_counter()
    try:
        proc = subprocess.run(args, cwd=cwd, capture_output=True, text=True, check=False)
    except FileNotFoundError as exc:
        raise BuildError(f"{args[0]}: not found ({exc})") from exc
    if proc.returncode != 0:
        output = (proc.stderr or proc.stdout).strip().splitlines()
        shown = "\n".join(output[:40])
        raise BuildError(f"{' '.join(args)}\nexited with {proc.returncode}:\n{shown}")
    return time.perf_counter() - start


def run_tools(cmds: Sequence[Sequence[str | Path]], cwd: Path | None = None) -> float:
    """Run independent build commands, as many at a time as there are CPUs; the wall time."""
    start = time.perf_counter()
    if len(cmds) == 1:
        run_tool(cmds[0], cwd=cwd)
    else:
        with ThreadPoolExecutor(max_workers=min(len(cmds), os.cpu_count() or 1)) as pool:
            for job in [pool.submit(run_tool, cmd, cwd) for cmd in cmds]:
                job.result()  # the first BuildError, after all have ended
    return time.perf_counter() - start


def build(folder: Path, name: str, config: CConfig | None = None, parts: int = 1) -> BuildResult:
    """``NAME.c`` in ``folder`` → ``libNAME.so`` (and ``libNAME.a``), the Makefile's recipe:
    one object per unit of the source (``parts``, see ``Kernel.parts``), compiled in parallel."""
    config = config or CConfig()
    folder = Path(folder)
    defines = part_defines(name, parts)
    objects = [f"{name}.o"] if parts <= 1 else [f"{name}.part{k}.o" for k in range(parts)]
    shared = folder / f"lib{name}.so"
    compiles: list[tuple[str, ...]] = [
        (config.cc, *config.cflags(), "-fPIC", *d, "-c", f"{name}.c", "-o", obj)
        for d, obj in zip(defines, objects, strict=True)
    ]
    links: list[tuple[str, ...]] = [(config.cc, "-shared", "-o", shared.name, *objects, "-lm")]
    ar = shutil.which("ar")
    static = folder / f"lib{name}.a" if ar else None
    if static is not None and ar is not None:
        links.append((ar, "rcs", static.name, *objects))
    seconds = run_tools(compiles, cwd=folder)
    seconds += sum(run_tool(cmd, cwd=folder) for cmd in links)
    for obj in objects:
        (folder / obj).unlink()
    return BuildResult(shared, static, seconds, (*compiles, *links))


def build_executable(
    sources: Sequence[Path],
    output: Path,
    config: CConfig | None = None,
    extra: Sequence[str] = (),
    include: Sequence[Path] = (),
) -> float:
    """Compile ``sources`` (e.g. a test or benchmark driver and a controller) to ``output``."""
    config = config or CConfig()
    cmd: list[str | Path] = [config.cc, *config.cflags(), *extra]
    cmd += [f"-I{d}" for d in include]
    cmd += [*sources, "-o", output, "-lm"]
    return run_tool(cmd)
