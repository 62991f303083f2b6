"""What issue 12's plausibility checks cost per step, in instructions, in one run.

The spec's C controller is built as generated and, from the same ``NAME.c``, with each check
taken out of ``NAME_step`` (its call replaced by "nothing implausible"): the inputs' ranges, the
parameters' ranges (checked at every step: a C user may write ``c->params`` behind
``NAME_set_params``), the set-points' demands through A (with A's finiteness test that guards
them), and all three. Each build's steady-state instructions per taken step are counted by
callgrind as ``benchmarks/instructions.py`` counts them (a closed loop, set-points on a sine,
1,000 and 2,000 steps); a check's cost is the difference to the build without it, so what gcc
inlines is counted where it runs. Prints a table with each part's share of the step. Needs
valgrind and a C compiler.

    python benchmarks/guard_cost.py [SPEC]
"""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import itasc_spec  # noqa: E402
from benchmarks.instructions import count, missing  # noqa: E402
from itasc_spec.backends.c import CConfig, emit_and_build  # noqa: E402
from itasc_spec.backends.c.build import build  # noqa: E402


def _cuts(name: str) -> dict[str, tuple[str, str]]:
    """Per part: the text of ``NAME_step`` (a regular expression) and what replaces it."""
    u = name.upper()
    return {
        "inputs": (
            rf"status = {name}_implausible_inputs\(c, in\);",
            f"status = 0 ? {name}_implausible_inputs(c, in) : {u}_OK;",  # referred to, not run
        ),
        "params": (
            rf"if \(!{name}_params_ok\(&c->params\)\)",
            f"if (0 && !{name}_params_ok(&c->params))",
        ),
        "demands": (
            rf"if \({name}_finite\(out->A, [^)]*\)\) \{{\s*status \|= {name}_demands\(in, out\);"
            r"[^\n]*\n\s*\}",
            f"(void)&{name}_demands;",
        ),
    }


# the builds, each taking one more check out than the one before it, and what the difference
# to the one before it costs (the inputs' ranges run the parameters' check: it goes out first)
STEPS = (
    ("params", "the parameters' ranges, at every step"),
    ("inputs", "the inputs' plausible ranges (q, tau_ext, y_d, y_d_dot, ...)"),
    ("demands", "the set-points' demands through A (and A's finiteness)"),
)


def _variant(source: str, name: str, cut: tuple[str, ...]) -> str:
    for part in cut:
        pattern, new = _cuts(name)[part]
        source, n = re.subn(pattern, new, source)
        if n != 1:
            raise RuntimeError(f"guard_cost: '{part}' found {n} times in {name}.c, not once")
    return source


def measure(spec: Path) -> list[tuple[str, float]]:
    """(part, instructions per step): the whole step first, then each part's cost."""
    model = itasc_spec.load(spec)
    name = model.spec.name
    q0 = model.spec.robot.nominal_q
    config = CConfig()
    rows: list[tuple[str, float]] = []
    with tempfile.TemporaryDirectory(prefix="guard_cost_") as tmp:
        folder = Path(tmp) / "as_generated"
        emit_and_build(model, folder, config)
        whole = count(folder, name, q0, Path(tmp) / "run")
        if whole.held:
            raise RuntimeError("guard_cost: a step of the loop was held; the count is not a step's")
        rows.append(("the whole step (NAME_step and everything it calls)", whole.per_step))
        header = (folder / f"{name}.h").read_text(encoding="utf-8")
        found = re.search(rf"#define {name.upper()}_NPARTS (\d+)", header)
        parts = int(found.group(1)) if found else 1
        source = (folder / f"{name}.c").read_text(encoding="utf-8")
        before: float = whole.per_step
        cut: tuple[str, ...] = ()
        for k, (part, label) in enumerate(STEPS):
            cut = (*cut, part)
            other = Path(tmp) / f"without_{k}"
            emit_and_build(model, other, config, build_library=False)
            (other / f"{name}.c").write_text(_variant(source, name, cut), encoding="utf-8")
            build(other, name, config, parts)
            now = count(other, name, q0, other / "run").per_step
            rows.append((label, before - now))
            before = now
        rows.append(("the three together", whole.per_step - before))
    return rows


def main(argv: list[str]) -> int:
    why = missing()
    if why is not None:
        print(f"guard_cost: instructions not counted: {why}")
        return 0
    spec = Path(argv[0]) if argv else ROOT / "specs" / "cylinder_lwr.yaml"
    rows = measure(spec)
    total = rows[0][1]
    print(f"## {spec.name}: instructions per taken step (gcc -O2, callgrind), one run\n")
    print("| part | instructions | share of the step |")
    print("|---|---|---|")
    for label, value in rows:
        print(f"| {label} | {value:,.0f} | {value / total:.1%} |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
