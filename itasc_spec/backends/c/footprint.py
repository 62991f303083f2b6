"""What a generated controller costs on a target: code and data sizes, worst stack path, structs.

The controller's source is compiled once more for each target (the host's gcc, or the ARM
cross compiler for two microcontrollers) with the backend's flags plus ``-fstack-usage
-fcallgraph-info=su``; then

- ``size`` gives text, data and bss of the objects (the library's own code: libm not included);
- the call graphs (``.ci``) and the frame sizes in them give the deepest path from any API
  function (``NAME_step``, ``NAME_init`` …) through the library, libm's frames not included;
- a probe object ``char NAME_sizeof_T[sizeof(NAME_T)]`` per struct, read back with ``nm -S``,
  gives the struct sizes as the target's compiler lays them out (pointers are 4 bytes on ARM);
- ``nm -u`` lists the symbols the objects need from outside (libm, the soft-float helpers).

Everything runs with argument lists, never a shell, in a temporary folder.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from itasc_spec.backends.c.build import run_tool, run_tools
from itasc_spec.backends.c.config import CConfig, part_defines
from itasc_spec.errors import GeneratorError

STRUCTS = ("inputs", "params", "outputs", "controller")


@dataclass(frozen=True)
class Target:
    """A compiler and the flags that select a CPU, its FPU and its calling convention."""

    name: str
    cc: str
    flags: tuple[str, ...]
    description: str
    tool_prefix: str = ""  # of size, nm: "arm-none-eabi-"
    board: str = ""  # the QEMU machine that emulates it (tests/backends/c/test_embedded.py)

    def tool(self, name: str) -> str:
        return self.tool_prefix + name

    def available(self) -> bool:
        return all(shutil.which(t) for t in (self.cc, self.tool("size"), self.tool("nm")))


ARM_FLAGS = ("-mthumb", "-mfloat-abi=hard")
TARGETS: dict[str, Target] = {
    "host": Target("host", "gcc", ("-fPIC",), "the host (x86_64), as the library is built"),
    "cortex-m7": Target(
        "cortex-m7",
        "arm-none-eabi-gcc",
        ("-mcpu=cortex-m7", "-mfpu=fpv5-d16", *ARM_FLAGS),
        "Cortex-M7, double-precision FPU (FPv5-D16)",
        "arm-none-eabi-",
        "mps2-an500",
    ),
    "cortex-m4f": Target(
        "cortex-m4f",
        "arm-none-eabi-gcc",
        ("-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", *ARM_FLAGS),
        "Cortex-M4F, single-precision FPU (FPv4-SP-D16)",
        "arm-none-eabi-",
        "mps2-an386",
    ),
}


@dataclass(frozen=True)
class Footprint:
    target: str
    compiler: str  # its --version line
    flags: tuple[str, ...]
    text: int  # bytes, the library's objects (no libm)
    data: int
    bss: int
    stack_bytes: int  # the deepest call path through the library (libm's frames not included)
    stack_path: tuple[str, ...]  # that path, caller first
    structs: dict[str, int]  # sizeof NAME_inputs, _params, _outputs, _controller
    undefined: tuple[str, ...]  # symbols the objects need from elsewhere (libm, libgcc)

    def as_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["flags"] = list(self.flags)
        data["stack_path"] = list(self.stack_path)
        data["undefined"] = list(self.undefined)
        return data


def target(name: str) -> Target:
    if name not in TARGETS:
        raise KeyError(f"unknown target {name!r}; targets: {', '.join(TARGETS)}")
    return TARGETS[name]


def compile_objects(
    folder: Path,
    name: str,
    parts: int,
    config: CConfig,
    tgt: Target,
    out: Path,
    extra: Sequence[str] = (),
) -> list[Path]:
    """``folder/NAME.c`` compiled for ``tgt`` into ``out``, one object per unit (in parallel)."""
    folder, out = Path(folder).resolve(), Path(out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    objects, cmds = [], []
    for k, defines in enumerate(part_defines(name, parts)):
        obj = out / (f"{name}.o" if parts <= 1 else f"{name}.part{k}.o")
        objects.append(obj)
        cmds.append(
            [tgt.cc, *tgt.flags, *config.cflags(), *extra, *defines, f"-I{folder}", "-c",
             str(folder / f"{name}.c"), "-o", str(obj)]
        )  # fmt: skip
    run_tools(cmds, cwd=out)
    return objects


def measure(folder: Path, name: str, parts: int, config: CConfig, target_name: str) -> Footprint:
    """The footprint of the controller in ``folder`` (its ``NAME.c`` in ``parts`` units) on the
    target ``target_name`` (see :data:`TARGETS`; check :meth:`Target.available` first)."""
    tgt = target(target_name)
    with tempfile.TemporaryDirectory(prefix=f"{name}_{tgt.name}_") as tmp:
        work = Path(tmp)
        extra = ("-fstack-usage", "-fcallgraph-info=su")
        objects = compile_objects(folder, name, parts, config, tgt, work, extra)
        text, data, bss = _sizes(tgt, objects)
        frames, edges = _call_graph([obj.with_suffix(".ci") for obj in objects])
        roots = [f for f in frames if f.startswith(f"{name}_") and f.count("_kernel") == 0]
        stack, path = _deepest(roots or list(frames), frames, edges)
        structs = _struct_sizes(folder, name, config, tgt, work)
        undefined = _undefined(tgt, objects)
    version = subprocess.run(
        [tgt.cc, "--version"], capture_output=True, text=True, check=False
    ).stdout.splitlines()
    return Footprint(
        tgt.name,
        version[0] if version else tgt.cc,
        (*tgt.flags, *config.cflags()),
        text,
        data,
        bss,
        stack,
        path,
        structs,
        undefined,
    )


def _sizes(tgt: Target, objects: list[Path]) -> tuple[int, int, int]:
    out = subprocess.run(
        [tgt.tool("size"), "-t", *map(str, objects)], capture_output=True, text=True, check=True
    ).stdout
    total = out.strip().splitlines()[-1].split()
    return int(total[0]), int(total[1]), int(total[2])


_NODE = re.compile(r'node: \{ title: "([^"]+)" label: "[^"]*?\\n(?:[^"]*?\\n)?(\d+) bytes')
_EDGE = re.compile(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"')


def _call_graph(files: list[Path]) -> tuple[dict[str, int], dict[str, set[str]]]:
    """Frame size of every function defined in the objects, and who calls whom (all files)."""
    frames: dict[str, int] = {}
    edges: dict[str, set[str]] = {}
    for path in files:
        text = path.read_text(encoding="utf-8", errors="replace")
        for fn, size in _NODE.findall(text):
            frames[fn] = max(frames.get(fn, 0), int(size))
        for src, dst in _EDGE.findall(text):
            edges.setdefault(src, set()).add(dst)
    return frames, edges


def _deepest(
    roots: list[str], frames: dict[str, int], edges: dict[str, set[str]]
) -> tuple[int, tuple[str, ...]]:
    """The largest sum of frames along a call path from a root (the graph is acyclic: the
    generated C has no recursion; a cycle would raise), with that path."""
    memo: dict[str, tuple[int, tuple[str, ...]]] = {}
    active: set[str] = set()

    def visit(fn: str) -> tuple[int, tuple[str, ...]]:
        if fn in memo:
            return memo[fn]
        if fn in active:
            raise GeneratorError(f"the generated C recurses through {fn}: no stack bound")
        active.add(fn)
        best: tuple[int, tuple[str, ...]] = (0, ())
        for callee in sorted(edges.get(fn, ())):
            if callee in frames:  # functions of the library (libm's are not measured)
                best = max(best, visit(callee))
        active.discard(fn)
        memo[fn] = (frames.get(fn, 0) + best[0], (fn, *best[1]))
        return memo[fn]

    results = [visit(r) for r in sorted(roots)]
    return max(results) if results else (0, ())


def _struct_sizes(
    folder: Path, name: str, config: CConfig, tgt: Target, work: Path
) -> dict[str, int]:
    probe = work / f"{name}_sizeof.c"
    lines = [f'#include "{name}.h"\n']
    lines += [f"char {name}_sizeof_{s}[sizeof({name}_{s})];\n" for s in STRUCTS]
    probe.write_text("".join(lines), encoding="ascii")
    obj = work / f"{name}_sizeof.o"
    run_tool([tgt.cc, *tgt.flags, config.std, f"-I{Path(folder).resolve()}", "-c", str(probe),
              "-o", str(obj)])  # fmt: skip
    out = subprocess.run(
        [tgt.tool("nm"), "-S", "--defined-only", str(obj)],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    sizes = {}
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4 and parts[3].startswith(f"{name}_sizeof_"):
            sizes[parts[3].removeprefix(f"{name}_sizeof_")] = int(parts[1], 16)
    return {s: sizes[s] for s in STRUCTS}


def _undefined(tgt: Target, objects: list[Path]) -> tuple[str, ...]:
    """What the objects need and do not define among themselves (libm, libgcc, libc)."""

    def symbols(*flags: str) -> set[str]:
        out = subprocess.run(
            [tgt.tool("nm"), *flags, *map(str, objects)],
            capture_output=True,
            text=True,
            check=True,
        ).stdout
        return {line.split()[-1] for line in out.splitlines() if len(line.split()) >= 2}

    return tuple(sorted(symbols("-u") - symbols("--defined-only")))


def format_table(rows: dict[str, dict[str, Any]]) -> list[str]:
    """Lines of a table of footprints (``Footprint.as_dict()`` or ``{"skipped": why}``) by a
    label such as ``double, cortex-m7``."""
    header = ("build", "text", "data", "bss", "worst stack path", "sizeof controller")
    table: list[tuple[str, ...]] = [header]
    for label, fp in rows.items():
        if "skipped" in fp:
            table.append((label, "-", "-", "-", f"skipped: {fp['skipped']}", "-"))
            continue
        path = " → ".join(fp["stack_path"])
        table.append(
            (label, f"{fp['text']:,} B", str(fp["data"]), str(fp["bss"]),
             f"{fp['stack_bytes']:,} B {path}", f"{fp['structs']['controller']:,} B")
        )  # fmt: skip
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return lines
