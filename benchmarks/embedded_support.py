"""The closed-loop driver benchmarks/boards/closed_loop.c on the host and on emulated Cortex-M
boards (QEMU's mps2-an500 and mps2-an386, newlib with semihosting), and what it wrote.

Shared by benchmarks/float_accuracy.py and tests/backends/c/test_embedded.py (a benchmark
imports nothing from tests/).
"""

from __future__ import annotations

import ctypes
import shutil
import struct
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_spec.backends.c import CConfig, CLibrary
from itasc_spec.backends.c.build import build_executable, run_tool
from itasc_spec.backends.c.footprint import TARGETS, compile_objects
from itasc_spec.model import Model

DRIVER_DIR = Path(__file__).resolve().parent / "boards"  # the driver, start-up, linker script
QEMU = "qemu-system-arm"
# the boards' flags for the driver and start-up code: newlib's semihosting, our own start-up
BOARD_LINK = ("-nostartfiles", "--specs=rdimon.specs", "-Wl,--gc-sections")


def board_tools_missing(target: str) -> str | None:
    """Why the closed loop cannot run on ``target``'s board here (None: it can)."""
    tgt = TARGETS[target]
    if not tgt.available():
        return f"{tgt.cc} (gcc-arm-none-eabi, libnewlib-arm-none-eabi) is not installed"
    if shutil.which(QEMU) is None:
        return f"{QEMU} (qemu-system-arm) is not installed"
    return None


def write_names(folder: Path, name: str) -> None:
    (folder / "ed_names.h").write_text(
        f'#include "{name}.h"\n#define ED(x) {name}_##x\n#define EDU(x) {name.upper()}_##x\n',
        encoding="ascii",
    )


def make_inputs(model: Model, steps: int, seed: int = 5) -> list[dict[str, np.ndarray]]:
    """The driver's inputs of ``steps`` steps: set-points about y at nominal_q (a 1 Hz sine of
    2 cm | 0.02 rad), measured torques, force set-points, and as ``q`` a 1e-4 disturbance that
    the driver adds to the last q_cmd."""
    rng = np.random.default_rng(seed)
    n, m = model.n, model.m
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = np.asarray(model.default_inputs(q0)["y_d"], dtype=float).ravel()
    rows = []
    for k in range(steps):
        phase = 2 * np.pi * 1e-3 * k + np.arange(m)
        rows.append(
            {
                "q": rng.normal(0.0, 1e-4, n),
                "tau_ext": rng.uniform(-3, 3, n),
                "y_d": y0 + 0.02 * np.sin(phase),
                "y_d_dot": 0.02 * 2 * np.pi * np.cos(phase),
                "tau_y_d": rng.uniform(-5, 5, m),
                "tau_y_d_dot": rng.uniform(-1, 1, m),
            }
        )
    return rows


def write_inputs(
    lib: CLibrary, q0: np.ndarray, rows: list[dict[str, np.ndarray]], path: Path
) -> None:
    """The driver's input file in ``lib``'s precision (values rounded to float for float)."""
    with open(path, "wb") as fh:
        fh.write(struct.pack("<i", len(rows)))
        fh.write(np.asarray(q0, dtype=lib.dtype).tobytes())
        for values in rows:
            row = lib.Inputs()
            for f in lib.manifest["c"]["inputs"]:
                getattr(row, f["name"])[:] = np.asarray(values[f["signal"]], float).tolist()
            fh.write(bytes(row))


def replay(lib: CLibrary, q0: np.ndarray, rows: list[dict[str, np.ndarray]]) -> list[dict]:
    """The driver's closed loop through the ctypes loader (q = last q_cmd + disturbance, added
    in the library's precision), for checking the driver itself."""
    c = lib.controller()
    c.init(q0)
    q_cmd = np.asarray(q0, dtype=lib.dtype)
    outputs = []
    for values in rows:
        x = dict(values)
        x["q"] = (q_cmd + np.asarray(values["q"], dtype=lib.dtype)).astype(float)
        out = c.step(**x)
        outputs.append({k: np.asarray(v).ravel(order="F") for k, v in out.items()})
        q_cmd = np.asarray(out["q_cmd_next"], dtype=lib.dtype).ravel()
    return outputs


@dataclass
class Run:
    sizes: tuple[int, int, int, int]
    init_status: int
    outputs: list[dict[str, np.ndarray]]  # per step, by step-Function signal (flat), + status
    q_cmd: np.ndarray
    chi_f: np.ndarray
    stdout: str


def read_outputs(lib: CLibrary, path: Path, steps: int, stdout: str = "") -> Run:
    data = path.read_bytes()
    head = struct.unpack("<5i", data[:20])
    size = ctypes.sizeof(lib.Outputs)
    real = np.dtype(lib.dtype).itemsize
    n, nchi = len(lib.manifest["nominal_q"]), len(lib.manifest["warm_start"])
    if len(data) != 20 + steps * size + (n + nchi) * real:
        raise ValueError(f"{path}: {len(data)} bytes, expected {steps} steps of {size} B")
    outputs = []
    for k in range(steps):
        row = lib.Outputs.from_buffer_copy(data, 20 + k * size)
        out = {f["signal"]: np.array(getattr(row, f["name"]), dtype=float).ravel()
               for f in lib.manifest["c"]["outputs"]}  # fmt: skip
        out["status"] = np.array(row.status)
        outputs.append(out)
    tail = np.frombuffer(data[20 + steps * size :], dtype=lib.dtype).astype(float)
    return Run(head[:4], head[4], outputs, tail[:n], tail[n:], stdout)


def run_host(lib: CLibrary, folder: Path, work: Path, steps: int) -> Run:
    """The driver built with the host's gcc against ``folder``'s libNAME.a, run on the input
    file ``work/ed_in.bin``."""
    name = lib.name
    write_names(work, name)
    exe = work / "closed_loop_host"
    config = CConfig(precision=lib.precision, warnings=("-Wall", "-Wextra", "-Werror"))
    build_executable([DRIVER_DIR / "closed_loop.c", folder / f"lib{name}.a"], exe, config,
                     include=[work, folder])  # fmt: skip
    out = work / "host_out.bin"
    proc = subprocess.run([str(exe), str(work / "ed_in.bin"), str(out)], capture_output=True,
                          text=True, check=True, timeout=120)  # fmt: skip
    return read_outputs(lib, out, steps, proc.stdout)


def build_board(
    folder: Path, name: str, parts: int, config: CConfig, target: str, work: Path
) -> tuple[Path, list[Path]]:
    """The library compiled for ``target`` (the backend's flags) and linked with the driver
    and the start-up code into an ELF for its QEMU board; (the ELF, the library's objects)."""
    tgt = TARGETS[target]
    objects = compile_objects(folder, name, parts, config, tgt, work / f"{target}_lib")
    write_names(work, name)
    elf = work / f"closed_loop_{target}.elf"
    sources = [DRIVER_DIR / "closed_loop.c", DRIVER_DIR / "startup.c"]
    run_tool([tgt.cc, *tgt.flags, "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror",
              "-ffunction-sections", f"-I{work}", f"-I{folder}", *map(str, sources),
              *map(str, objects), "-T", str(DRIVER_DIR / "mps2.ld"), *BOARD_LINK, "-lm",
              "-o", str(elf)])  # fmt: skip
    return elf, objects


def run_board(lib: CLibrary, elf: Path, target: str, work: Path, steps: int) -> Run:
    """``elf`` on ``target``'s QEMU board, reading ``work/ed_in.bin`` and writing
    ``work/ed_out.bin`` through semihosting."""
    board = TARGETS[target].board
    out = work / "ed_out.bin"
    out.unlink(missing_ok=True)
    cmd = [QEMU, "-M", board, "-nographic", "-monitor", "none", "-serial", "none",
           "-semihosting-config", "enable=on,target=native", "-kernel", str(elf)]  # fmt: skip
    proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True, check=False, timeout=300)
    if proc.returncode != 0 or "done" not in proc.stdout:
        raise RuntimeError(f"{board}: exit {proc.returncode}: {proc.stdout[-500:]}{proc.stderr}")
    return read_outputs(lib, out, steps, proc.stdout)


def max_rel(a: Run, b: Run, names: list[str]) -> dict[str, float]:
    """Per output, the largest normwise relative difference ‖a − b‖∞ / ‖b‖∞ over the steps
    (the closure residual, about 0 in double, absolutely)."""
    worst: dict[str, float] = {}
    for x, y in zip(a.outputs, b.outputs, strict=True):
        for name in names:
            diff = float(np.abs(x[name] - y[name]).max())
            scale = 1.0 if name == "closure_residual" else float(np.abs(y[name]).max())
            worst[name] = max(worst.get(name, 0.0), diff / scale if scale > 0 else diff)
    return worst


# What single precision costs, as docs/c_backend.md's accuracy table documents it (the measured
# worst, benchmarks/float_accuracy.py, with a margin of 2-5x): per output, the largest normwise
# relative difference ‖float − double‖∞ / ‖double‖∞ of one step over the random-state corpus,
# and over the 300 closed-loop steps of benchmarks/boards/closed_loop.c; the float closure
# residual [m|rad], absolute.
FLOAT_BOUNDS: dict[str, dict[str, float]] = {
    "one_step": {
        **dict.fromkeys(("q_cmd_next", "chi_f", "y", "J_vkc"), 1e-6),
        **dict.fromkeys(("C_y", "A"), 5e-6),
        **dict.fromkeys(("ydot_d", "tau_y", "ydot_cut"), 3e-5),
        # the limit handling (issue 11) at random states, most of them saturated: qdot_d (worst
        # 1.1e-4 over the tests' 300 states after issue 14's kernel); the saturation mask where
        # it differs, the joints' velocities (at a bound within rounding)
        **dict.fromkeys(("qdot_d", "saturation"), 2e-4),
        "task_scale": 5e-5,
        "jf_ratio": 2e-6,  # the status checks' ratios are step outputs (issue 15)
        "a_ratio": 2e-5,
        "closure_residual": 1e-6,
    },
    "closed_loop": {
        **dict.fromkeys(("q_cmd_next", "chi_f", "y", "J_vkc", "C_y", "A", "jf_ratio"), 5e-6),
        **dict.fromkeys(("tau_y", "a_ratio"), 2e-5),
        **dict.fromkeys(("qdot_d", "ydot_d", "ydot_cut"), 2e-4),
        "task_scale": 1e-6,  # no bound is active there: s = 1 in both
        "saturation": 1e-6,  # … and no joint saturated (a mask that differs differs by 1)
        "closure_residual": 1e-6,
    },
}
