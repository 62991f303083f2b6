"""What the input plausibility checks cost per step (issue 12), in instructions, in one run.

The C capsule of a spec is compiled with gcc -O2 into a loop of ``NAME_step`` calls on regular
inputs (every check passes, the step is taken) and run under callgrind for 1,000 and 3,000
steps; the difference, per step and per function, is each part's cost: the kernel (the CasADi
step), the status checks of the results, and the plausibility checks (the inputs' ranges, the
parameters' ranges, the set-point demands through A). Prints a table with each part's share of
the step. Needs valgrind and a C compiler.

    python benchmarks/guard_cost.py [SPEC]
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import itasc_spec
from itasc_spec.backends.c import emit_and_build

ROOT = Path(__file__).resolve().parents[1]
LOOP = r"""
#include <stdio.h>
#include <stdlib.h>
#include "NAME.h"
int main(int argc, char **argv) {
    static NAME_controller c;
    NAME_inputs in;
    NAME_outputs out;
    const NAME_num q0[UP_NQ] = NOMINAL;
    int n = argc > 1 ? atoi(argv[1]) : 1000, k, i, s = 0;
    NAME_init(&c, 0, q0);
    for (i = 0; i < UP_NQ; ++i) { in.q[i] = q0[i]; in.tau_ext[i] = 0.1 * i; }
    for (i = 0; i < UP_NY; ++i) {
        in.y_d[i] = c.init_out.y[i]; in.y_d_dot[i] = 0.0; in.tau_y_d[i] = -1.0;
        in.tau_y_d_dot[i] = 0.0;
    }
    for (k = 0; k < n; ++k) s |= NAME_step(&c, &in, &out);
    printf("%d\n", s);
    return 0;
}
"""
# the capsule's functions, by part (the kernel's pieces are NAME_k<i>_kernel)
PARTS = {
    "plausibility: the inputs' ranges": ("implausible_inputs",),
    "plausibility: the parameters' ranges": ("params_ok",),
    "plausibility: the set-points through A": ("demands",),
    "status checks of the results": ("check",),
}


def per_function(out: Path) -> dict[str, int]:
    text = subprocess.run(
        ["callgrind_annotate", str(out)], capture_output=True, text=True, check=True
    ).stdout
    counts: dict[str, int] = {}
    for m in re.finditer(r"^\s*([\d,]+) \([^)]*\)\s+\S*:(\w+)", text, re.M):
        name = m.group(2).removesuffix(".part.0")
        counts[name] = counts.get(name, 0) + int(m.group(1).replace(",", ""))
    total = re.search(r"^\s*([\d,]+) \([^)]*\)\s+PROGRAM TOTALS", text, re.M)
    assert total is not None
    counts["TOTAL"] = int(total.group(1).replace(",", ""))
    return counts


def measure(spec: Path) -> list[tuple[str, float]]:
    model = itasc_spec.load(spec)
    name = model.spec.name
    work = Path(tempfile.mkdtemp(prefix="guard_cost_"))
    emit_and_build(model, work / "c", build_library=False)
    nominal = "{" + ", ".join(repr(float(v)) for v in model.spec.robot.nominal_q) + "}"
    src = LOOP.replace("NAME", name).replace("UP_", name.upper() + "_").replace("NOMINAL", nominal)
    (work / "loop.c").write_text(src)
    exe = work / "loop"
    cmd = ["cc", "-std=c99", "-O2", f"-I{work / 'c'}", str(work / "loop.c")]
    subprocess.run([*cmd, str(work / "c" / f"{name}.c"), "-o", str(exe), "-lm"], check=True)
    runs = {}
    for n in (1000, 3000):
        out = work / f"cg.{n}"
        subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), str(n)],
            check=True,
            capture_output=True,
        )
        runs[n] = per_function(out)
    diff = {k: (runs[3000].get(k, 0) - runs[1000].get(k, 0)) / 2000 for k in runs[3000]}
    rows = [("the whole step (NAME_step and everything it calls)", diff["TOTAL"])]
    kernel = sum(
        v for k, v in diff.items() if re.fullmatch(rf"{name}_k\d+_kernel|{name}_kernel", k)
    )
    libm = sum(v for k, v in diff.items() if not k.startswith(name) and k != "TOTAL")
    rows.append(("the kernel (CasADi's step), its math library calls included", kernel + libm))
    for label, funcs in PARTS.items():
        rows.append((label, sum(diff.get(f"{name}_{f}", 0.0) for f in funcs)))
    rows.append(
        (
            "NAME_step itself (the rules, the finiteness of inputs and A)",
            diff.get(f"{name}_step", 0.0),
        )
    )
    shutil.rmtree(work, ignore_errors=True)
    return rows


def main(argv: list[str]) -> int:
    if shutil.which("valgrind") is None or shutil.which("cc") is None:
        print("guard_cost: needs valgrind and a C compiler")
        return 0
    spec = Path(argv[0]) if argv else ROOT / "specs" / "cylinder_lwr.yaml"
    rows = measure(spec)
    total = rows[0][1]
    print(f"## {spec.name}: instructions per taken step (gcc -O2, callgrind), one run\n")
    print("| part | instructions | share of the step |")
    print("|---|---|---|")
    for label, value in rows:
        print(f"| {label} | {value:,.0f} | {value / total:.1%} |")
    guard = sum(v for label, v in rows if label.startswith("plausibility"))
    print(f"\nthe plausibility checks: {guard:,.0f} instructions, {guard / total:.1%} of the step")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
