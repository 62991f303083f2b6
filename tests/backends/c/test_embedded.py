"""The generated C on two microcontrollers, emulated: a Cortex-M7 with a double FPU (QEMU's
mps2-an500, the double build) and a Cortex-M4F with a single-precision FPU (mps2-an386, the
float build), each running benchmarks/boards/closed_loop.c with newlib and semihosting for a few
hundred closed-loop steps, compared with the same driver on the host; and the footprint the
manifest records. The boards need gcc-arm-none-eabi, libnewlib-arm-none-eabi and
qemu-system-arm (.ci/run installs them); without them those tests skip and say why."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from benchmarks import embedded_support as es
from itasc_spec.backends.c import CConfig, CLibrary, emit_and_build, load
from itasc_spec.backends.c.footprint import TARGETS
from itasc_spec.model import Model
from tests.conftest import CYLINDER_SPEC

STEPS = 300  # closed-loop steps on each board (0.2-0.4 s of QEMU)
BOARDS = {"double": "cortex-m7", "float": "cortex-m4f"}  # the build each board runs
DOUBLE_TOL = 1e-12  # board vs host, double: normwise relative per output


@dataclass
class Built:
    model: Model
    folder: Path
    lib: CLibrary
    parts: int
    config: CConfig
    q0: np.ndarray
    rows: list[dict[str, np.ndarray]]
    host: es.Run


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Built]:
    """Both precisions built (with their footprints) and run by the driver on the host."""
    root = tmp_path_factory.mktemp("embedded")
    model = itasc_spec.load(CYLINDER_SPEC)
    q0 = np.array(model.spec.robot.nominal_q)
    rows = es.make_inputs(model, STEPS)
    out = {}
    for precision in BOARDS:
        folder, work = root / precision, root / f"{precision}_run"
        work.mkdir()
        # the float build's footprint everywhere; the double build's on the Cortex-M4F only
        # (the soft-double helpers that the float build does without)
        footprint = tuple(TARGETS) if precision == "float" else ("cortex-m4f",)
        config = CConfig(precision=precision, footprint=footprint)
        emit_and_build(model, folder, config)
        lib = load(folder)
        es.write_inputs(lib, q0, rows, work / "ed_in.bin")
        host = es.run_host(lib, folder, work, STEPS)
        parts = int(lib.manifest["c"]["kernel_parts"])
        out[precision] = Built(model, folder, lib, parts, config, q0, rows, host)
    return out


def _names(run: es.Run) -> list[str]:
    return [n for n in run.outputs[0] if n != "status"]


@pytest.mark.parametrize("precision", list(BOARDS))
def test_host_driver_is_the_library(builds: dict[str, Built], precision: str) -> None:
    """The host driver's closed loop equals the ctypes loader's, step by step, bit for bit:
    the boards are compared below with the library that the other tests check."""
    b = builds[precision]
    assert b.host.init_status == 0 and "held 0" in b.host.stdout
    want = es.replay(b.lib, b.q0, b.rows)
    for k, (got, ref) in enumerate(zip(b.host.outputs, want, strict=True)):
        for name, value in ref.items():
            np.testing.assert_array_equal(got[name], value, err_msg=f"step {k} {name}")
    assert np.abs(b.host.q_cmd - b.q0).max() > 1e-3  # the robot moved


@pytest.mark.parametrize("precision", list(BOARDS))
def test_closed_loop_on_the_board(builds: dict[str, Built], precision: str, tmp_path: Path) -> None:
    """The board's steps against the host's: double within 1e-12 (normwise, per output);
    float against the host's double build within the closed-loop bounds docs/c_backend.md
    documents (and against the host's float build within the same)."""
    target = BOARDS[precision]
    missing = es.board_tools_missing(target)
    if missing:
        pytest.skip(missing)
    b = builds[precision]
    elf, _ = es.build_board(b.folder, b.lib.name, b.parts, b.config, target, tmp_path)
    es.write_inputs(b.lib, b.q0, b.rows, tmp_path / "ed_in.bin")
    board = es.run_board(b.lib, elf, target, tmp_path, STEPS)
    assert board.init_status == 0 and "held 0" in board.stdout, board.stdout
    assert board.sizes[:3] == b.host.sizes[:3]  # the same struct layouts
    assert board.sizes[3] < b.host.sizes[3]  # 4-byte pointers in the controller
    assert [int(o["status"]) for o in board.outputs] == [int(o["status"]) for o in b.host.outputs]
    names = _names(b.host)
    if precision == "double":
        worst = es.max_rel(board, b.host, names)
        assert max(worst.values()) <= DOUBLE_TOL, worst
        return
    bounds = es.FLOAT_BOUNDS["closed_loop"]
    for ref in (builds["double"].host, b.host):
        worst = es.max_rel(board, ref, names)
        over = {k: (v, bounds[k]) for k, v in worst.items() if not v <= bounds[k]}
        assert not over, over


def test_float_cortex_m4f_object_needs_no_soft_double(builds: dict[str, Built]) -> None:
    """On an FPU without double precision every double operation is a libgcc call
    (__aeabi_dadd, __aeabi_dmul, ...): ``arm-none-eabi-nm -u`` of the float build's objects
    (the footprint's compile for the Cortex-M4F) lists none; the double build's, compiled the
    same way, lists them (so the check can fail)."""
    tgt = TARGETS["cortex-m4f"]
    if not tgt.available():
        pytest.skip(f"{tgt.cc} is not installed")
    helpers = {
        precision: sorted(
            u for u in b.lib.manifest["c"]["footprint"]["cortex-m4f"]["undefined"]
            if u.startswith("__aeabi_d")
        )
        for precision, b in builds.items()
    }  # fmt: skip
    assert helpers["float"] == [], helpers["float"]
    assert "__aeabi_dmul" in helpers["double"] and "__aeabi_dadd" in helpers["double"]
    undefined = builds["float"].lib.manifest["c"]["footprint"]["cortex-m4f"]["undefined"]
    assert {"sinf", "cosf", "sqrtf"} <= set(undefined) and "sin" not in undefined


def test_footprint_in_the_manifest(builds: dict[str, Built]) -> None:
    """text/data/bss, the worst stack path and the struct sizes of every target (or why it
    was skipped); the host's struct sizes are the library's own (NAME_sizes)."""
    assert list(builds["double"].lib.manifest["c"]["footprint"]) == ["cortex-m4f"]
    for precision, b in builds.items():
        fp = b.lib.manifest["c"]["footprint"]
        if precision == "double":
            arm = fp["cortex-m4f"]
            assert "skipped" in arm or any(u.startswith("__aeabi_d") for u in arm["undefined"])
            continue
        assert list(fp) == list(TARGETS)
        host = fp["host"]
        assert host["text"] > 10_000 and host["data"] == 0 and host["bss"] == 0
        assert host["stack_path"][0].startswith(f"{b.lib.name}_")
        assert host["stack_path"][1] == f"{b.lib.name}_kernel"  # step → kernel → a piece
        assert 0 < host["stack_bytes"] < 4096
        assert host["structs"]["controller"] == b.lib.controller_size
        sizes = [host["structs"][s] for s in ("inputs", "params", "outputs")]
        assert sizes == [len(bytes(s())) for s in (b.lib.Inputs, b.lib.Params, b.lib.Outputs)]
        for name in ("cortex-m7", "cortex-m4f"):
            if not TARGETS[name].available():
                assert "not installed" in fp[name]["skipped"]
                continue
            arm = fp[name]
            assert arm["data"] == 0 and arm["bss"] == 0 and arm["text"] > 10_000
            assert arm["structs"]["outputs"] == host["structs"]["outputs"]
            assert arm["structs"]["controller"] < host["structs"]["controller"]
            assert not [u for u in arm["undefined"] if u.startswith("__aeabi_d")]
