"""Instructions per controller step of a built C controller, counted by callgrind.

A closed loop (the robot follows q_cmd, set-points on a 0.5 Hz sine of 1 cm | 0.01 rad as
``bench``'s timing loop, or of ``--amplitude``: 0.5 keeps the joint limit handling at work) is
linked against the controller's ``libNAME.a`` and run under callgrind twice, with 1,000 and
with 2,000 steps; only ``NAME_step`` and what it calls is counted
(``--toggle-collect``). The difference of the two runs divided by 1,000 is the count per
step in the steady state: start-up (``NAME_init``, the loader resolving libm's symbols) and
the driver's own arithmetic drop out. Instruction counts are deterministic, so unlike a time
on a shared machine the figure can be compared from one run to the next.

    python benchmarks/instructions.py specs/cylinder_lwr.yaml [--opt -O2] [--by-function]
        [--amplitude 0.5] [--limits off]
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
STEPS = (1000, 2000)

DRIVER = r"""
/* callgrind driver: PFX_step in a closed loop (the robot follows q_cmd), argv[1] steps,
 * set-points a sine of amplitude argv[2] (m|rad); prints the steps the joint limits acted at */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "PFX.h"

int main(int argc, char **argv) {
    long n, k;
    int i, bad = 0;
    long limited = 0;
    double amplitude;
    PFX_num q0[PFXU_NQ] = {Q0};
    double y0[PFXU_NY];
    PFX_controller *c;
    PFX_inputs in;
    PFX_outputs out;
    const double omega = 2.0 * 3.14159265358979 * 0.5; /* 0.5 Hz */
    unsigned status;
    if (argc != 3) return 2;
    n = atol(argv[1]);
    amplitude = atof(argv[2]);
    c = malloc(sizeof *c);
    if (!c) return 3;
    (void)PFX_init(c, 0, q0);
    for (i = 0; i < PFXU_NY; ++i) y0[i] = (double)c->init_out.y[i];
    for (i = 0; i < PFXU_NQ; ++i) { in.q[i] = q0[i]; in.tau_ext[i] = (PFX_num)0; }
    for (i = 0; i < PFXU_NY; ++i) { in.tau_y_d[i] = (PFX_num)-1; in.tau_y_d_dot[i] = (PFX_num)0; }
    for (k = 0; k < n; ++k) {
        double t = 1e-3 * (double)k;
        for (i = 0; i < PFXU_NY; ++i) {
            in.y_d[i] = (PFX_num)(y0[i] + amplitude * sin(omega * t + i));
            in.y_d_dot[i] = (PFX_num)(amplitude * omega * cos(omega * t + i));
        }
        status = (unsigned)PFX_step(c, &in, &out);
        bad += status & PFXU_HOLDS ? 1 : 0;
        limited += status & (PFXU_SATURATED | PFXU_TASK_SCALED) ? 1 : 0;
        for (i = 0; i < PFXU_NQ; ++i) in.q[i] = out.q_cmd[i];
    }
    printf("%ld\n", limited);
    free(c);
    return bad != 0;
}
"""


@dataclass(frozen=True)
class Count:
    """Instructions per step of ``NAME_step`` (inclusive) and, per function it runs, its own
    (exclusive) share; ``held`` is true if some step of the loop was held (a held step does
    less work, so the count would not be the step's); ``limited`` the share of the steps at
    which the joint limit handling acted (SATURATED or TASK_SCALED)."""

    per_step: float
    by_function: dict[str, float] = field(default_factory=dict)
    held: bool = False
    limited: float = 0.0


def missing() -> str | None:
    """Why instructions cannot be counted here (no valgrind or no C compiler), or None."""
    for tool in ("valgrind", "callgrind_annotate", "cc"):
        if shutil.which(tool) is None:
            return f"{tool} not installed"
    return None


def count(
    folder: Path, name: str, q0: Sequence[float], work: Path, amplitude: float = 0.01
) -> Count:
    """Instructions per step of the controller built in ``folder`` (its ``libNAME.a``), the
    set-points a sine of ``amplitude`` (m|rad) around the start."""
    work.mkdir(parents=True, exist_ok=True)
    text = DRIVER.replace("PFXU", name.upper()).replace("PFX", name)
    text = text.replace("Q0", ", ".join(repr(float(v)) for v in q0))
    driver = work / "callgrind_driver.c"
    driver.write_text(text, encoding="utf-8")
    exe = work / "callgrind_driver"
    lib = folder / f"lib{name}.a"
    cmd = ["cc", "-std=c99", "-O2", f"-I{folder}", str(driver), str(lib), "-o", str(exe), "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    totals: list[int] = []
    functions: list[dict[str, int]] = []
    held, limited = False, 0.0
    for steps in STEPS:
        out = work / f"callgrind.{steps}.out"
        run = [
            "valgrind",
            "--tool=callgrind",
            f"--callgrind-out-file={out}",
            f"--toggle-collect={name}_step",
            str(exe),
            str(steps),
            repr(float(amplitude)),
        ]
        proc = subprocess.run(run, capture_output=True, text=True)
        if proc.returncode not in (0, 1):
            raise RuntimeError(f"callgrind failed ({proc.returncode}): {proc.stderr[-500:]}")
        held |= proc.returncode == 1
        limited = int(proc.stdout.split()[0]) / steps
        totals.append(_summary(out))
        functions.append(_by_function(out))
    span = STEPS[1] - STEPS[0]
    names = set(functions[0]) | set(functions[1])
    by_fn = {f: (functions[1].get(f, 0) - functions[0].get(f, 0)) / span for f in sorted(names)}
    by_fn = {f: v for f, v in sorted(by_fn.items(), key=lambda kv: -kv[1]) if v >= 0.5}
    return Count((totals[1] - totals[0]) / span, by_fn, held, limited)


def _summary(out: Path) -> int:
    for line in out.read_text().splitlines():
        if line.startswith(("summary:", "totals:")):
            return int(line.split()[1])
    raise RuntimeError(f"no summary in {out}")


_ANNOTATE_LINE = re.compile(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(?:\S+:)?(\S+?)(?: \[.*\])?$")


def _by_function(out: Path) -> dict[str, int]:
    """Exclusive instructions per function (``callgrind_annotate``, every function)."""
    proc = subprocess.run(
        ["callgrind_annotate", "--threshold=100", str(out)],
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, int] = {}
    started = False
    for line in proc.stdout.splitlines():
        if "file:function" in line:
            started = True
            continue
        if not started:
            continue
        m = _ANNOTATE_LINE.match(line)
        if m:
            fn = m.group(2)
            result[fn] = result.get(fn, 0) + int(m.group(1).replace(",", ""))
    return result


def measure(
    spec: str | Path,
    optimize: Sequence[str] = ("-O2",),
    modes: dict[str, str] | None = None,
    amplitude: float = 0.01,
    limits: bool | None = None,
    **config: Any,
) -> Count:
    """Emit and build ``spec``'s C controller with ``optimize`` (and other CConfig fields;
    ``limits``: override ``solver.limits``), and count its instructions per step with
    set-points a sine of ``amplitude``."""
    import itasc_spec
    from itasc_spec.backends.c import CConfig, emit_and_build

    model = itasc_spec.load(spec, modes, limits=limits)
    with tempfile.TemporaryDirectory(prefix="itasc_callgrind_") as tmp:
        folder = Path(tmp) / model.spec.name
        emit_and_build(model, folder, CConfig(optimize=tuple(optimize), **config))
        q0 = model.spec.robot.nominal_q
        return count(folder, model.spec.name, q0, Path(tmp) / "run", amplitude)


def shares(c: Count, name: str) -> dict[str, float]:
    """The count per step in three parts: the CasADi kernel (``NAME_kernel`` and its pieces),
    the capsule (the other ``NAME_`` functions: checks, binding, holding) and libm."""
    out = dict.fromkeys(("kernel", "capsule", "libm"), 0.0)
    for fn, v in c.by_function.items():
        if not fn.startswith(f"{name}_"):
            out["libm"] += v
        elif fn.endswith("_kernel") and not fn.startswith(f"{name}_startup"):
            out["kernel"] += v
        else:
            out["capsule"] += v
    return out


def format_count(c: Count, top: int = 12) -> list[str]:
    lines = [f"instructions per step: {c.per_step:,.0f}" + (" (some steps held)" if c.held else "")]
    if c.limited:
        lines.append(f"steps at which the joint limits acted: {c.limited:.0%}")
    for fn, v in list(c.by_function.items())[:top]:
        lines.append(f"  {v:9,.0f}  {fn}")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("spec", help="path to the YAML task spec")
    p.add_argument("--opt", default="-O2", help="the library's optimisation flags (default -O2)")
    p.add_argument("--precision", default="double", choices=("double", "float"))
    p.add_argument("--piece-size", type=int, default=1000)
    p.add_argument("--by-function", action="store_true", help="also list each function's share")
    p.add_argument("--amplitude", type=float, default=0.01, help="of the set-points' sine")
    p.add_argument("--limits", choices=("on", "off"), help="override the spec's solver.limits")
    args = p.parse_args(argv)
    why = missing()
    if why is not None:
        print(f"instructions not counted: {why}")
        return 1
    limits = None if args.limits is None else args.limits == "on"
    c = measure(
        args.spec,
        args.opt.split(),
        amplitude=args.amplitude,
        limits=limits,
        precision=args.precision,
        piece_size=args.piece_size,
    )
    lines = format_count(c, top=40 if args.by_function else 0)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
