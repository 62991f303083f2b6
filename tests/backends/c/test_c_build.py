"""The generated C as embedded code: what it includes and allocates, the flags it builds
with (gcc and clang), its Makefile, the one-piece kernel, byte-identical output."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CConfig, emit_and_build, load, render
from itasc_spec.manifest import manifest
from tests.backends.c.conftest import Built, rel_error, states
from tests.conftest import CYLINDER_SPEC, ROOT

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

ISSUE_FLAGS = [  # issue 3, verbatim
    "-std=c99",
    "-O2",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wshadow",
    "-Wconversion",
    "-Wmissing-prototypes",
    "-Werror",
]


# --- the embedded rules ---------------------------------------------------------------------------


def test_sources_are_embedded_clean(built: Built) -> None:
    name = built.model.spec.name
    for path in (built.folder / f"{name}.c", built.folder / f"{name}.h"):
        text = path.read_text(encoding="ascii")
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)  # comments may say "no statics"
        includes = re.findall(r"#\s*include\s*(\S+)", code)
        assert set(includes) <= {"<math.h>", f'"{name}.h"'}, includes
        code = re.sub(r'"[^"\n]*"', '""', code)
        for word in ("malloc", "calloc", "realloc", "free", "alloca", "goto"):
            assert not re.search(rf"\b{word}\b", code), (path.name, word)
        # static for functions (internal linkage) and read-only tables (.rodata, initialised
        # from the header's macros), never a mutable static variable
        for decl in re.findall(r"\bstatic\b[^;{]*", code):
            function = re.fullmatch(r"static (?:int|void|\w+_num) \w+\([^)]*\) ", decl)
            table = re.fullmatch(r"static const \w+_num \w+\[[\w ]+\] = [A-Z0-9_]+", decl)
            assert function or table, decl
        for decl in re.findall(r"\b(?:double|int)\s+\**\s*\w+\s*\[([^\]]*)\]", code):
            assert re.fullmatch(r"[0-9A-Z_ *+?:>()]+", decl), (path.name, decl)  # no VLA
    # no data or bss symbols in the object (no mutable globals or statics), no unbounded stack
    obj = built.folder / "check.o"
    src = built.folder / f"{name}.c"
    cmd = ["gcc", *ISSUE_FLAGS, "-fstack-usage", "-c", src.name, "-o", obj.name]
    subprocess.run(cmd, cwd=built.folder, check=True)
    symbols = subprocess.run(
        ["nm", obj.name], cwd=built.folder, capture_output=True, text=True, check=True
    ).stdout
    kinds = {line.split()[-2] for line in symbols.splitlines() if len(line.split()) >= 2}
    assert kinds <= {"T", "t", "r", "U"}, kinds
    usage = (built.folder / "check.su").read_text().splitlines()
    assert all(line.split("\t")[-1] in ("static", "dynamic,bounded") for line in usage), usage
    # no recursion: no function calls itself (the capsule's call graph is a DAG by construction)
    code = src.read_text(encoding="ascii")
    for fn, body in re.findall(r"^\w[^\n;]*?\b(\w+)\([^;{]*\)\s*\{\n(.*?)^\}", code, re.M | re.S):
        assert not re.search(rf"\b{fn}\(", body), fn


def test_built_with_the_issue_flags_and_clang(built: Built) -> None:
    compile_cmd = built.result.commands[0]
    assert all(flag in compile_cmd for flag in ISSUE_FLAGS), compile_cmd
    assert "-Wvla" in compile_cmd
    clang = shutil.which("clang")
    if clang is None:
        pytest.skip("clang is not installed")
    name = built.model.spec.name
    cmd = [clang, *ISSUE_FLAGS, "-c", f"{name}.c", "-o", os.devnull]
    subprocess.run(cmd, cwd=built.folder, check=True)


def test_makefile_builds_as_the_backend_does(built: Built) -> None:
    make = shutil.which("make")
    if make is None:
        pytest.skip("make is not installed")
    dry = subprocess.run(
        [make, "-n", "-B", "all"], cwd=built.folder, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    for cmd in built.result.commands:
        tool = "ar" if cmd[0].endswith("ar") else cmd[0]
        assert " ".join([tool, *cmd[1:]]) in dry, (cmd, dry)


def test_one_piece_build_matches_the_pieces(built_all: dict[str, Built], tmp_path: Path) -> None:
    """piece_size=0: one kernel function, no part macros, a one-object Makefile; the same
    numbers as the 5-piece library at the same states."""
    pieces = built_all["cylinder"]
    model = pieces.model
    folder = tmp_path / "one"
    _, result = emit_and_build(model, folder, CConfig(piece_size=0))
    assert result is not None and len(result.commands) == 3  # compile, link, archive
    source = (folder / "cylinder_lwr.c").read_text(encoding="ascii")
    assert "CYLINDER_LWR_PART" not in source
    assert "#define CYLINDER_LWR_NPARTS 1" in (folder / "cylinder_lwr.h").read_text("ascii")
    make = shutil.which("make")
    if make is not None:
        dry = subprocess.run([make, "-n", "-B", "all"], cwd=folder, capture_output=True,
                             text=True, check=True).stdout  # fmt: skip
        assert " ".join(result.commands[0]) in dry
    one = load(folder)
    for inputs in states("cylinder")[:50]:
        a, b = one(**inputs), pieces.lib(**inputs)
        for name, value in a.items():
            assert rel_error(value, np.asarray(b[name])) <= 1e-12, name


def test_benchmark_runs(built_all: dict[str, Built], tmp_path: Path) -> None:
    """A smoke run of benchmarks/step_latency.py (speed is measured there, not here)."""
    from benchmarks.step_latency import format_report, run

    report = run(CYLINDER_SPEC, steps=200, python_calls=5, casadi_calls=5, reference_calls=2,
                 out=tmp_path, time_cli=False, footprint=False)  # fmt: skip
    text = format_report(report)
    assert "cylinder_lwr_step, C loop" in text and "NumPy/Pinocchio" in text
    assert report.c_info["init_status"] == 0 and report.c_info["nonzero_status"] == 0
    assert report.sizes["code_data_bytes"] == 0 and report.sizes["code_bss_bytes"] == 0


def test_output_is_byte_identical_and_carries_the_hash(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    first = render(
        model.step_function(), manifest(model), CConfig(), startup=model.startup_function()
    ).files
    again = itasc_spec.load(CYLINDER_SPEC)
    second = render(
        again.step_function(), manifest(again), CConfig(), startup=again.startup_function()
    ).files
    assert first == second
    for fname, text in first.items():
        assert model.spec.sha256 in text, fname
    # and through the CLI, in this process and in another one with another hash seed
    from itasc_spec.cli import main

    args = ["compile", str(CYLINDER_SPEC), "--target", "c", "--no-build", "--out"]
    assert main([*args, str(tmp_path / "a")]) == 0
    root = ROOT
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    cmd = [sys.executable, str(root / "cli.py"), *args, str(tmp_path / "b")]
    subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True)
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["Makefile", "cylinder_lwr.c", "cylinder_lwr.h", "manifest.json"]
    for fname in names:
        assert (tmp_path / "a" / fname).read_bytes() == (tmp_path / "b" / fname).read_bytes()
    assert (tmp_path / "a" / "cylinder_lwr.c").read_text() == first["cylinder_lwr.c"]
