"""Latency of one controller step, all measured in one run.

- the generated C: ``NAME_step`` timed one call at a time inside a C loop (≥ 100,000 steps of a
  closed loop in which the robot follows q_cmd), its kernel alone, and the loop's batch mean;
- the same step through the Python loader (``itasc_spec.backends.c.load``);
- the CasADi step Function (named call, and the buffer evaluation the runtime uses);
- the NumPy/Pinocchio reference of docs/math.md (``reference/``);

plus the compile time spec → .so, and the controller's memory and code size.

    python benchmarks/step_latency.py specs/cylinder_lwr.yaml      (or: python cli.py bench SPEC)

``register`` adds the ``bench`` command to the repository's ``cli.py`` (the compiler's hook).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

DRIVER = r"""
/* benchmark driver: NAME_step timed call by call in a closed loop (the robot follows q_cmd) */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "PFX.h"

static double now_ns(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec * 1e9 + (double)t.tv_nsec;
}

static void setpoints(PFX_inputs *in, const double *y0, long k) {
    const double omega = 2.0 * 3.14159265358979 * 0.5; /* 0.5 Hz, 1 cm | 0.01 rad */
    double t = 1e-3 * (double)k;
    int i;
    for (i = 0; i < PFXU_NY; ++i) {
        in->y_d[i] = y0[i] + 0.01 * sin(omega * t + i);
        in->y_d_dot[i] = 0.01 * omega * cos(omega * t + i);
    }
}

int main(int argc, char **argv) {
    long n, k, nonzero = 0;
    int i, init_status, sizes[4];
    double q0[PFXU_NQ] = {Q0};
    double y0[PFXU_NY], t0, t1, batch;
    double *dt;
    PFX_controller *c;
    PFX_inputs in;
    PFX_outputs out;
    FILE *f;
    if (argc != 3) return 2;
    n = atol(argv[1]);
    dt = malloc(sizeof(double) * (size_t)n * 3);
    c = malloc(sizeof *c);
    if (!dt || !c) return 3;
    init_status = PFX_init(c, 0, q0);
    for (i = 0; i < PFXU_NY; ++i) y0[i] = c->init_out.y[i];
    for (i = 0; i < PFXU_NQ; ++i) { in.q[i] = q0[i]; in.tau_ext[i] = 0.0; }
    for (i = 0; i < PFXU_NY; ++i) { in.tau_y_d[i] = -1.0; in.tau_y_d_dot[i] = 0.0; }
    for (k = -2000; k < n; ++k) { /* warm-up, then timed call by call */
        int status;
        setpoints(&in, y0, k);
        t0 = now_ns();
        status = PFX_step(c, &in, &out);
        t1 = now_ns();
        if (k >= 0) { dt[k] = t1 - t0; nonzero += status != 0; }
        for (i = 0; i < PFXU_NQ; ++i) in.q[i] = out.q_cmd[i];
    }
    for (k = 0; k < n; ++k) { /* the CasADi kernel alone, on the last bound inputs */
        t0 = now_ns();
        PFX_eval(c, c->arg, c->res);
        t1 = now_ns();
        dt[n + k] = t1 - t0;
    }
    for (k = 0; k < n; ++k) { /* the timer itself */
        t0 = now_ns();
        t1 = now_ns();
        dt[2 * n + k] = t1 - t0;
    }
    t0 = now_ns(); /* batch: n steps, one pair of timer calls */
    for (k = 0; k < n; ++k) {
        setpoints(&in, y0, n + k);
        nonzero += PFX_step(c, &in, &out) != 0;
        for (i = 0; i < PFXU_NQ; ++i) in.q[i] = out.q_cmd[i];
    }
    batch = (now_ns() - t0) / (double)n;
    f = fopen(argv[2], "wb");
    if (!f || fwrite(dt, sizeof(double), (size_t)n * 3, f) != (size_t)n * 3) return 4;
    fclose(f);
    PFX_sizes(sizes);
    printf("{\"init_status\": %d, \"nonzero_status\": %ld, \"batch_mean_ns\": %.3f, "
           "\"sizeof_inputs\": %d, \"sizeof_params\": %d, \"sizeof_outputs\": %d, "
           "\"sizeof_controller\": %d}\n",
           init_status, nonzero, batch, sizes[0], sizes[1], sizes[2], sizes[3]);
    free(dt);
    free(c);
    return 0;
}
"""


@dataclass
class Row:
    label: str
    samples_ns: np.ndarray  # one per call
    note: str = ""
    instructions: float | None = None  # per call, callgrind (benchmarks/instructions.py)

    @property
    def median(self) -> float:
        return float(np.median(self.samples_ns))

    def pct(self, q: float) -> float:
        return float(np.percentile(self.samples_ns, q))


@dataclass
class Report:
    spec: str
    name: str
    sha256: str
    rows: list[Row] = field(default_factory=list)
    c_info: dict[str, Any] = field(default_factory=dict)
    compile: dict[str, float] = field(default_factory=dict)
    sizes: dict[str, int] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    footprint: dict[str, dict[str, Any]] = field(default_factory=dict)  # "double, host" → …
    instructions: dict[str, float] = field(default_factory=dict)  # of NAME_step: its parts
    # the joint limit handling (issue 11): per build, instructions per NAME_step (callgrind) and
    # the C loop's median latency, solver.limits off and on (bounds inactive, and active)
    limits: list[dict[str, Any]] = field(default_factory=list)


def _time_calls(fn: Callable[[], object], calls: int, warmup: int = 20) -> np.ndarray:
    for _ in range(warmup):
        fn()
    out = np.empty(calls)
    clock = time.perf_counter_ns
    for k in range(calls):
        t0 = clock()
        fn()
        out[k] = clock() - t0
    return out


def _fmt_time(ns: float) -> str:
    if ns < 1e3:
        return f"{ns:.0f} ns"
    if ns < 1e6:
        return f"{ns / 1e3:.3g} µs"
    return f"{ns / 1e6:.3g} ms"


def _code_size(lib_a: Path) -> dict[str, int]:
    """text/data/bss of a static library: the totals over its objects (``size -t``)."""
    size = shutil.which("size")
    if size is None:
        return {}
    cmd = [size, "-t", str(lib_a)]
    text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
    values = text.strip().splitlines()[-1].split()
    return {"text": int(values[0]), "data": int(values[1]), "bss": int(values[2])}


def run(
    spec: str | Path,
    steps: int = 100_000,
    modes: dict[str, str] | None = None,
    out: Path | None = None,
    python_calls: int = 5000,
    casadi_calls: int = 2000,
    reference_calls: int = 300,
    optimize: Sequence[str] = ("-O2",),
    time_cli: bool = True,
    compare_one_piece: bool = True,
    footprint: bool = True,
    compare_limits: bool = True,
) -> Report:
    """Build the C controller of ``spec`` and time every way of taking one step."""
    import casadi as ca

    import itasc_spec
    from benchmarks import instructions as ins
    from itasc_spec.backends.c import CConfig, emit_and_build, load

    spec = Path(spec)
    tmp = tempfile.TemporaryDirectory(prefix="itasc_bench_")
    work = Path(out) if out is not None else Path(tmp.name)
    try:
        config = CConfig(optimize=tuple(optimize))
        # compile time: spec → .so in this process (model, codegen + templates, gcc) ...
        t0 = time.perf_counter()
        model = itasc_spec.load(spec, modes)
        model.step_function()
        t1 = time.perf_counter()
        folder = work / model.spec.name
        _, result = emit_and_build(model, folder, config)
        t2 = time.perf_counter()
        assert result is not None
        report = Report(str(spec), model.spec.name, model.spec.sha256)
        report.compile = {
            "load_and_model_s": t1 - t0,
            "codegen_render_s": t2 - t1 - result.seconds,
            "gcc_s": result.seconds,
            "in_process_s": t2 - t0,
        }
        # ... and through the command line, in a fresh interpreter (imports included)
        cli = [sys.executable, str(ROOT / "cli.py"), "compile", str(spec), "--target", "c"]  # -O2
        cli += ["--out", str(work / "cli_build")]
        for k, v in (modes or {}).items():
            cli += ["--mode", f"{k}={v}"]
        t0 = time.perf_counter()
        if time_cli:
            subprocess.run(cli, check=True, capture_output=True, cwd=ROOT)
        report.compile["cli_wall_s"] = time.perf_counter() - t0 if time_cli else float("nan")

        # the C loop, linked against the built static library (the .so's very code)
        name = model.spec.name
        raw, info = _c_loop(model, folder, work / "driver", steps)
        lib_a = folder / f"lib{name}.a"
        report.c_info = info
        parts = _parts(folder)
        step_row = Row(f"C {name}_step, C loop", raw[0], f"{steps} steps, {parts} pieces")
        report.rows.append(step_row)
        counted = _count_instructions(model, folder, work / "callgrind", report.notes)
        if counted is not None:
            step_row.instructions = counted.per_step
            report.instructions = {"step": counted.per_step, **ins.shares(counted, name)}
        report.rows.append(Row(f"C {name}_eval (kernel only)", raw[1], f"{steps} calls"))
        timer = float(np.median(raw[2]))
        if compare_one_piece and parts > 1:
            # the same kernel as one function: what cutting it into pieces costs per step
            one = work / f"{name}_one_piece"
            _, single = emit_and_build(model, one, replace(config, piece_size=0))
            assert single is not None
            raw1, _ = _c_loop(model, one, work / "driver_one_piece", steps)
            one_row = Row(f"C {name}_step, one-piece kernel", raw1[0], f"{steps} steps, 1 piece")
            if counted is not None:
                q0 = model.spec.robot.nominal_q
                one_row.instructions = ins.count(one, name, q0, work / "cg1").per_step
            report.rows.append(one_row)
            report.compile["gcc_one_piece_s"] = single.seconds

        if compare_limits:
            report.limits = _limits_comparison(model, spec, modes, config, folder, work, steps)

        # the Python loader, the CasADi Function, the reference: one consistent state
        lib = load(folder)
        inputs = model.default_inputs()
        inputs["y_d"] = inputs["y_d"] + 0.01
        inputs["tau_ext"] = np.linspace(-1, 1, model.n)
        ctrl = lib.controller()
        step_args = [inputs[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d")]
        step_args.append(inputs["tau_y_d_dot"])
        report.rows.append(
            Row(
                "Python loader: CController.step",
                _time_calls(lambda: ctrl.step(*step_args), python_calls),
                f"{python_calls} calls",
            )
        )
        report.rows.append(
            Row(
                "Python loader: lib(**inputs)",
                _time_calls(lambda: lib(**inputs), python_calls),
                f"{python_calls} calls",
            )
        )
        f = model.step_function()
        report.rows.append(
            Row(
                "CasADi Function f(**inputs)",
                _time_calls(lambda: f(**inputs), casadi_calls),
                f"{casadi_calls} calls, SX virtual machine",
            )
        )
        buf, evaluate = f.buffer()
        arrays = [np.asarray(inputs[f.name_in(i)], float).ravel(order="F") for i in range(f.n_in())]
        outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        for i, a in enumerate(arrays):
            buf.set_arg(i, memoryview(a))  # type: ignore[call-arg, arg-type]
        for i, o in enumerate(outs):
            buf.set_res(i, memoryview(o))  # type: ignore[call-arg, arg-type]
        report.rows.append(
            Row(
                "CasADi Function buffer eval",
                _time_calls(evaluate, casadi_calls),
                f"{casadi_calls} calls, the runtime's path",
            )
        )
        reference = _reference(model)
        if reference is None:
            report.notes.append(
                "NumPy/Pinocchio reference skipped: reference/ or pinocchio missing"
            )
        else:
            problem, step = reference
            iters = model.spec.solver.closure_iterations
            report.rows.append(
                Row(
                    "NumPy/Pinocchio reference_step",
                    _time_calls(lambda: step(problem, inputs, iters), reference_calls, 5),
                    f"{reference_calls} calls",
                )
            )
        if footprint:  # per target: double as built, and the float build
            from itasc_spec.backends.c.emit import footprints
            from itasc_spec.backends.c.footprint import TARGETS

            every = replace(config, footprint=tuple(TARGETS))
            for k, v in footprints(folder, name, parts, every).items():
                report.footprint[f"double, {k}"] = v
            single = replace(every, precision="float")
            emit_and_build(model, work / f"{name}_float", single)
            fp = load(work / f"{name}_float").manifest["c"]["footprint"]
            report.footprint |= {f"float, {k}": v for k, v in fp.items()}
        code = _code_size(lib_a)
        report.sizes = {
            "controller_bytes": int(info["sizeof_controller"]),
            "inputs_bytes": int(info["sizeof_inputs"]),
            "params_bytes": int(info["sizeof_params"]),
            "outputs_bytes": int(info["sizeof_outputs"]),
            "so_file_bytes": (folder / f"lib{name}.so").stat().st_size,
            **{f"code_{k}_bytes": v for k, v in code.items()},
        }
        report.notes.append(
            f"C timings include one clock_gettime pair: {timer:.0f} ns median (not subtracted); "
            f"batch mean without per-step timers {info['batch_mean_ns']:.0f} ns; "
            f"{info['nonzero_status']} non-OK statuses in {2 * steps} C steps"
        )
        n_ops = lib.manifest.sections["c"]["kernel_instructions"]
        flags = " ".join(config.cflags())
        machine = platform.processor() or platform.machine()
        report.notes.append(
            f"CasADi {ca.CasadiMeta.version()}, kernel {n_ops} SX instructions, flags {flags}; "
            f"{os.cpu_count()} CPUs, {machine}, Python {platform.python_version()}"
        )
        return report
    finally:
        tmp.cleanup()


def _count_instructions(model: Any, folder: Path, work: Path, notes: list[str]) -> Any:
    """Instructions per NAME_step of the library in ``folder`` (callgrind), or None (noted)."""
    from benchmarks import instructions as ins

    why = ins.missing()
    if why is not None:
        notes.append(f"instructions per step not counted: {why}")
        return None
    return ins.count(folder, model.spec.name, model.spec.robot.nominal_q, work)


def _limits_comparison(
    model: Any,
    spec: Path,
    modes: dict[str, str] | None,
    config: Any,
    folder: Path,
    work: Path,
    steps: int,
) -> list[dict[str, Any]]:
    """The step with solver.limits off and on, built alike, in one run: instructions per step
    (callgrind, :mod:`benchmarks.instructions`) and the C loop's median latency; with limits on
    also with set-points 0.5 m|rad away (the bounds active at most steps)."""
    import itasc_spec
    from benchmarks import instructions as ins
    from itasc_spec.backends.c import emit_and_build

    rows = []
    builds = {model.spec.solver.limits: (model, folder)}
    other = itasc_spec.load(spec, modes, limits=not model.spec.solver.limits)
    other_folder = work / f"{model.spec.name}_limits_{'on' if other.spec.solver.limits else 'off'}"
    emit_and_build(other, other_folder, config)
    builds[other.spec.solver.limits] = (other, other_folder)
    counting = ins.missing() is None
    for limits, amplitude in ((False, 0.01), (True, 0.01), (True, 0.5)):
        m, f = builds[limits]
        raw, _ = _c_loop(m, f, work / f"limits_{limits}_{amplitude}", min(steps, 20_000))
        q0 = m.spec.robot.nominal_q
        cg = work / f"cg_{limits}_{amplitude}"
        counted = ins.count(f, m.spec.name, q0, cg, amplitude) if counting else None
        rows.append(
            {
                "limits": "on" if limits else "off",
                "set_points": f"sine of {amplitude:g} m|rad",
                "instructions_per_step": None if counted is None else counted.per_step,
                "flagged_share": None if counted is None else counted.limited,
                "median_ns": float(np.median(raw[0])),
                "sx_instructions": m.step_function().n_instructions(),
            }
        )
    return rows


def _parts(folder: Path) -> int:
    from itasc_spec.manifest import read_manifest

    return int(read_manifest(folder, "c").sections["c"]["kernel_parts"])


def _c_loop(model: Any, folder: Path, work: Path, steps: int) -> tuple[np.ndarray, dict[str, Any]]:
    """Time DRIVER linked against ``folder``'s libNAME.a: samples (step, eval, timer) and info."""
    from itasc_spec.backends.c import CConfig
    from itasc_spec.backends.c.build import build_executable

    work.mkdir(parents=True, exist_ok=True)
    name = model.spec.name
    q0 = ", ".join(repr(float(v)) for v in model.spec.robot.nominal_q)
    driver = work / "bench_driver.c"
    text = DRIVER.replace("PFXU", name.upper()).replace("PFX", name).replace("Q0", q0)
    driver.write_text(text, encoding="utf-8")
    exe = work / "bench_driver"
    driver_config = CConfig(warnings=("-Wall", "-Wextra", "-Werror"))
    build_executable([driver, folder / f"lib{name}.a"], exe, driver_config, include=[folder])
    samples = work / "samples.bin"
    proc = subprocess.run(
        [str(exe), str(steps), str(samples)], capture_output=True, text=True, check=True
    )
    return np.fromfile(samples).reshape(3, steps), json.loads(proc.stdout)


def _reference(model: Any) -> tuple[Any, Callable[..., object]] | None:
    """(problem, reference_step) of the NumPy/Pinocchio oracle; None without pinocchio."""
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    try:
        problem_module = importlib.import_module("reference.problem")
        reference = importlib.import_module("reference.numpy_controller")
    except ImportError:
        return None
    problem = problem_module.ref_problem(model)

    def step(problem: Any, inputs: dict[str, np.ndarray], iters: int) -> object:
        return reference.reference_step(problem, inputs, closure_iterations=iters)

    return problem, step


def format_report(r: Report) -> str:
    c_step = r.rows[0].median
    lines = [f"{r.name}  ({r.spec}, spec sha256 {r.sha256[:12]})", ""]
    header = ("one step", "median", "p1 … p99", "instructions", "samples", "× C step")
    table = [header]
    for row in r.rows:
        table.append(
            (
                row.label,
                _fmt_time(row.median),
                f"{_fmt_time(row.pct(1))} … {_fmt_time(row.pct(99))}",
                "" if row.instructions is None else f"{row.instructions:,.0f}",
                row.note,
                f"{row.median / c_step:.3g}×",
            )
        )
    widths = [max(len(t[i]) for t in table) for i in range(len(header))]
    for k, t in enumerate(table):
        cells = [
            t[0].ljust(widths[0]),
            *(t[i].rjust(widths[i]) for i in (1, 2, 3)),
            t[4].ljust(widths[4]),
            t[5].rjust(widths[5]),
        ]
        lines.append("  ".join(cells).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    c = r.compile
    lines += [
        "",
        f"compile spec → .so: {c['cli_wall_s']:.2f} s through `cli.py compile --target c` "
        f"(a fresh interpreter, imports included); in process {c['in_process_s']:.2f} s = "
        f"load + model {c['load_and_model_s']:.2f} s + codegen/templates "
        f"{c['codegen_render_s']:.2f} s + gcc {c['gcc_s']:.2f} s"
        + (
            f" (the one-piece kernel: gcc {c['gcc_one_piece_s']:.2f} s)"
            if "gcc_one_piece_s" in c
            else ""
        ),
    ]
    s = r.sizes
    code = (
        f"code (libNAME.a) text {s['code_text_bytes'] / 1024:.1f} KiB, "
        f"data {s['code_data_bytes']} B, bss {s['code_bss_bytes']} B; "
        if "code_text_bytes" in s
        else ""
    )
    lines.append(
        f"memory: sizeof(controller) {s['controller_bytes']} B (inputs {s['inputs_bytes']} B, "
        f"params {s['params_bytes']} B, outputs {s['outputs_bytes']} B); "
        f"{code}.so file {s['so_file_bytes'] / 1024:.1f} KiB"
    )
    ref = next((row for row in r.rows if row.label.startswith("NumPy")), None)
    target = [
        f"targets: median C step {_fmt_time(c_step)} "
        f"({'meets' if c_step <= 2000 else 'MISSES'} ≤ 2 µs; aim 1 µs)",
    ]
    if ref is not None:
        ratio = ref.median / c_step
        target.append(f"reference/C {ratio:.0f}× ({'meets' if ratio >= 300 else 'MISSES'} ≥ 300×)")
    cli = c["cli_wall_s"]
    if cli == cli:  # not NaN: measured
        target.append(f"compile {cli:.2f} s ({'meets' if cli < 2 else 'MISSES'} < 2 s)")
    lines.append("; ".join(target))
    if r.instructions:
        i = r.instructions
        lines.append(
            f"instructions per {r.name}_step (callgrind, libNAME.a, steps 1,000 → 2,000): "
            f"{i['step']:,.0f} = kernel {i['kernel']:,.0f} + libm {i['libm']:,.0f} + capsule "
            f"{i['capsule']:,.0f} ({'meets' if i['step'] <= 7000 else 'MISSES'} ≤ 7,000)"
        )
    m7, m4f = r.footprint.get("double, cortex-m7"), r.footprint.get("float, cortex-m4f")
    if m7 and m4f and "text" in m7 and "text" in m4f:
        lines.append(
            f"targets (footprint): Cortex-M7 text {m7['text']:,} B "
            f"({'meets' if m7['text'] <= 32 * 1024 else 'MISSES'} ≤ 32 KiB), worst stack "
            f"{m7['stack_bytes']:,} B ({'meets' if m7['stack_bytes'] <= 1536 else 'MISSES'} "
            f"≤ 1.5 KiB); float Cortex-M4F text {m4f['text']:,} B "
            f"({'meets' if m4f['text'] <= 40 * 1024 else 'MISSES'} ≤ 40 KiB)"
        )
    if r.limits:
        lines += _limits_lines(r.limits)
    if r.footprint:
        from itasc_spec.backends.c.footprint import format_table

        lines += ["", "footprint (compile --footprint; libm not included):", ""]
        lines += format_table(r.footprint)
    lines += [f"note: {n}" for n in r.notes]
    return "\n".join(lines)


def _limits_lines(limits: list[dict[str, Any]]) -> list[str]:
    """The table of the step with solver.limits off and on."""
    lines = ["", "the joint limit handling (issue 11), solver.limits off and on, one run:", ""]
    base = limits[0]
    head: tuple[str, ...] = (
        *("limits", "set-points", "instr./step", "× off", "SX instr."),
        *("median", "× off", "steps limited"),
    )
    table: list[tuple[str, ...]] = [head]
    for lim in limits:
        ins, ins0 = lim["instructions_per_step"], base["instructions_per_step"]
        table.append(
            (
                lim["limits"],
                lim["set_points"],
                "-" if ins is None else f"{ins:,.0f}",
                "-" if ins is None or not ins0 else f"{ins / ins0:.3f}",
                f"{lim['sx_instructions']:,}",
                _fmt_time(lim["median_ns"]),
                f"{lim['median_ns'] / base['median_ns']:.2f}",
                "-" if lim["flagged_share"] is None else f"{lim['flagged_share']:.0%}",
            )
        )
    widths = [max(len(t[i]) for t in table) for i in range(len(head))]
    for k, row in enumerate(table):
        lines.append("  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    on = limits[1]["instructions_per_step"]
    if on is not None and base["instructions_per_step"]:
        extra = on / base["instructions_per_step"] - 1
        verdict = "meets" if extra <= 0.60 else "MISSES"
        lines.append(f"limit handling: +{extra:.0%} instructions per step ({verdict} ≤ +60 %)")
    return lines


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """``bench SPEC``: this benchmark as a command of the repository's ``cli.py``."""
    from itasc_spec.cli import spec_arguments
    from itasc_spec.spec.overrides import mode_overrides

    p = sub.add_parser(
        "bench", help="step latency: generated C vs Python loader, CasADi, reference"
    )
    spec_arguments(p)
    add_arguments(p)
    p.set_defaults(func=lambda args: run_from_args(args, mode_overrides(args.mode)))


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--steps", type=int, default=100_000, help="C-loop steps (default 100000)")
    p.add_argument("--python-calls", type=int, default=5000)
    p.add_argument("--casadi-calls", type=int, default=2000)
    p.add_argument("--reference-calls", type=int, default=300)
    p.add_argument("--out", type=Path, help="keep the generated files here (default: temporary)")
    p.add_argument("--opt", default="-O2", help="the library's optimisation flags (default -O2)")
    p.add_argument("--json", type=Path, help="also write the figures as JSON to this file")
    p.add_argument(
        "--no-limits",
        action="store_true",
        help="skip the comparison of the step with solver.limits off and on",
    )
    p.add_argument(
        "--no-one-piece",
        action="store_true",
        help="skip building and timing the kernel as one function for comparison",
    )


def run_from_args(args: argparse.Namespace, modes: dict[str, str] | None = None) -> int:
    """Run and print; ``args`` from :func:`add_arguments` or from ``cli.py bench``."""
    report = run(
        args.spec,
        steps=args.steps,
        modes=modes,
        out=getattr(args, "out", None),
        python_calls=getattr(args, "python_calls", 5000),
        casadi_calls=getattr(args, "casadi_calls", 2000),
        reference_calls=getattr(args, "reference_calls", 300),
        optimize=getattr(args, "opt", "-O2").split(),
        compare_one_piece=not getattr(args, "no_one_piece", False),
        compare_limits=not getattr(args, "no_limits", False),
    )
    print(format_report(report))
    if getattr(args, "json", None) is not None:
        data = {
            "spec": report.spec,
            "name": report.name,
            "sha256": report.sha256,
            "rows": {
                row.label: {"median_ns": row.median, "p1_ns": row.pct(1), "p99_ns": row.pct(99)}
                for row in report.rows
            },
            "compile": report.compile,
            "sizes": report.sizes,
            "c": report.c_info,
            "notes": report.notes,
            "footprint": report.footprint,
            "instructions": report.instructions,
            "limits": report.limits,
        }
        args.json.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = build_parser()
    p.add_argument("spec", help="path to the YAML task spec")
    return run_from_args(p.parse_args(argv))


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
