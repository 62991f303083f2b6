"""What single precision costs: the float C library against the double one (docs/c_backend.md's
accuracy table), measured in one run.

- one step at the random-state corpus of the tests (1000 states per spec, cylinder and two-task
  spec): per output the normwise relative difference ‖float − double‖∞ / ‖double‖∞, median and
  worst, and the closure residual the float step reaches;
- the closed loop of benchmarks/boards/closed_loop.c (300 steps, the robot follows q_cmd): the
  float build on the host and, when the ARM toolchain and QEMU are installed, on the emulated
  Cortex-M4F, against the double build on the host; the double build on the Cortex-M7 too.

    python benchmarks/float_accuracy.py [--states 1000]

The Table I experiments with the float controller: ``python cli.py reproduce --backend c-float``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STEPS = 300


def one_step(states: int) -> tuple[dict[str, list[float]], list[float]]:
    """Per output the errors at every state of both specs; the float closure residuals."""
    import itasc_spec
    from itasc_spec.backends.c import CConfig, emit_and_build, load
    from reference.problem import ref_problem
    from sampling.states import CYLINDER_SPEC, TWO_TASK_SPEC, random_state

    errors: dict[str, list[float]] = {}
    residuals: list[float] = []
    with tempfile.TemporaryDirectory(prefix="itasc_float_") as tmp:
        for spec in (CYLINDER_SPEC, TWO_TASK_SPEC):
            model = itasc_spec.load(spec)
            libs = {}
            for precision in ("double", "float"):
                folder = Path(tmp) / f"{model.spec.name}_{precision}"
                emit_and_build(model, folder, CConfig(precision=precision))
                libs[precision] = load(folder)
            problem = ref_problem(model)
            rng = np.random.default_rng(31 + len(model.spec.name))
            for _ in range(states):
                inputs = random_state(model, problem, rng)
                want, got = libs["double"](**inputs), libs["float"](**inputs)
                residuals.append(float(got["closure_residual"].max()))
                for name, value in want.items():
                    if name == "saturation":  # the joints marked differently: their velocities
                        flip = got[name] != value
                        dq = np.abs(got["qdot_d"] - want["qdot_d"])
                        err = dq[flip].max(initial=0.0) / np.abs(want["qdot_d"]).max()
                        errors.setdefault(name, []).append(float(err))
                    elif name != "closure_residual":
                        err = np.abs(got[name] - value).max() / np.abs(value).max()
                        errors.setdefault(name, []).append(float(err))
    return errors, residuals


def closed_loop() -> dict[str, dict[str, float]]:
    """Per comparison (label → per output) the worst normwise difference over the steps."""
    import itasc_spec
    from benchmarks import embedded_support as es
    from itasc_spec.backends.c import CConfig, emit_and_build, load
    from sampling.states import CYLINDER_SPEC

    model = itasc_spec.load(CYLINDER_SPEC)
    q0 = np.array(model.spec.robot.nominal_q)
    rows = es.make_inputs(model, STEPS)
    out: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory(prefix="itasc_float_loop_") as tmp:
        runs, boards = {}, {}
        for precision, target in (("double", "cortex-m7"), ("float", "cortex-m4f")):
            folder, work = Path(tmp) / precision, Path(tmp) / f"{precision}_run"
            work.mkdir()
            config = CConfig(precision=precision)
            emit_and_build(model, folder, config)
            lib = load(folder)
            es.write_inputs(lib, q0, rows, work / "ed_in.bin")
            runs[precision] = es.run_host(lib, folder, work, STEPS)
            if es.board_tools_missing(target) is None:
                parts = int(lib.manifest["c"]["kernel_parts"])
                elf, _ = es.build_board(folder, lib.name, parts, config, target, work)
                boards[precision] = es.run_board(lib, elf, target, work, STEPS)
        names = [n for n in runs["double"].outputs[0] if n != "status"]
        out["float, host vs double, host"] = es.max_rel(runs["float"], runs["double"], names)
        if "float" in boards:
            out["float, Cortex-M4F vs double, host"] = es.max_rel(
                boards["float"], runs["double"], names
            )
            out["float, Cortex-M4F vs float, host"] = es.max_rel(
                boards["float"], runs["float"], names
            )
        if "double" in boards:
            out["double, Cortex-M7 vs double, host"] = es.max_rel(
                boards["double"], runs["double"], names
            )
    return out


def report(states: int) -> str:
    from benchmarks.embedded_support import FLOAT_BOUNDS

    errors, residuals = one_step(states)
    loops = closed_loop()
    lines = [f"one step, {states} random states per spec (2 specs): float vs double", ""]
    lines.append("| output | median | worst | bound | states beyond it |")
    lines.append("|---|---|---|---|---|")
    for name, errs in errors.items():
        bound = FLOAT_BOUNDS["one_step"][name]
        beyond = int(np.sum(np.array(errs) > bound))
        lines.append(
            f"| `{name}` | {np.median(errs):.2g} | {max(errs):.2g} | {bound:.0e} | {beyond} |"
        )
    bound = FLOAT_BOUNDS["one_step"]["closure_residual"]
    lines.append(
        f"| `closure_residual` [m, rad] | {np.median(residuals):.2g} | {max(residuals):.2g} "
        f"| {bound:.0e} |"
    )
    lines += ["", f"closed loop, {STEPS} steps of benchmarks/boards/closed_loop.c: worst", ""]
    labels = list(loops)
    lines.append("| output | " + " | ".join(labels) + " | bound (float) |")
    lines.append("|---|" + "---|" * (len(labels) + 1))
    for name in loops[labels[0]]:
        cells = [f"{loops[label][name]:.2g}" for label in labels]
        lines.append(
            f"| `{name}` | " + " | ".join(cells) + f" | {FLOAT_BOUNDS['closed_loop'][name]:.0e} |"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--states", type=int, default=1000, help="random states per spec")
    args = p.parse_args(argv)
    print(report(args.states))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
