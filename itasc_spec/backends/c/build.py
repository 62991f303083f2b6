"""Compile a generated controller: the compiler is run with an argument list, never a shell."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
import threading
import time
from collections.abc import Iterator, Sequence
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
    return run_tools([cmd], cwd=cwd)


def run_tools(cmds: Sequence[Sequence[str | Path]], cwd: Path | None = None) -> float:
    """Run independent build commands, as many at a time as there are CPUs; the wall time.

    The first failure is raised as a BuildError once the commands already running have ended
    (no new ones are started). Any other exception (KeyboardInterrupt, SystemExit from SIGTERM)
    stops the running commands (SIGTERM, then SIGKILL after 5 s) and waits for them before it
    propagates, so that no compiler writes into a folder that is being removed.
    """
    start = time.perf_counter()
    pending = [[str(a) for a in cmd] for cmd in cmds]
    jobs = max(1, min(len(pending), os.cpu_count() or 1))
    running: list[tuple[list[str], subprocess.Popen[str]]] = []
    failure: BuildError | None = None
    try:
        while pending or running:
            while pending and len(running) < jobs:
                args = pending.pop(0)
                with _signals_deferred():  # a compiler started is a compiler tracked
                    running.append((args, _start(args, cwd)))
            args, proc = running[0]
            stdout, stderr = proc.communicate()
            running.pop(0)
            if proc.returncode != 0 and failure is None:
                failure = _failure(args, proc.returncode, stdout, stderr)
                pending.clear()
    except BaseException:
        _stop([proc for _, proc in running])
        raise
    if failure is not None:
        raise failure
    return time.perf_counter() - start


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """SIGINT and SIGTERM recorded, and raised again on exit, in the main thread.

    A signal while ``Popen`` forks and waits for the exec would raise out of it with the child
    already running but its ``Popen`` lost, so that nobody stops it (seen: the second of two
    compilers outlived a SIGTERM'd CLI 4 times in 8). The signal mask is not touched, so the
    compiler itself still dies of SIGTERM.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []

    def record(signum: int, frame: object) -> None:
        caught.append(signum)

    previous = {s: signal.signal(s, record) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler if handler is not None else signal.SIG_DFL)
        for signum in caught:
            signal.raise_signal(signum)


def _start(args: list[str], cwd: Path | None) -> subprocess.Popen[str]:
    try:
        return subprocess.Popen(
            args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
    except FileNotFoundError as exc:
        raise BuildError(f"{args[0]}: not found ({exc})") from exc


def _failure(args: list[str], code: int, stdout: str, stderr: str) -> BuildError:
    shown = "\n".join((stderr or stdout).strip().splitlines()[:40])
    return BuildError(f"{' '.join(args)}\nexited with {code}:\n{shown}")


def _stop(procs: list[subprocess.Popen[str]]) -> None:
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()  # gcc removes its temporary files on SIGTERM
    for proc in procs:
        try:
            proc.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()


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
