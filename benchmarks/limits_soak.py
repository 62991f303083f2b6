"""Joint limit handling (issue 11: model/limits.py + model/sns.py, in the step), all in one run:

1. the instructions of the step Function with solver.limits off (today's) and on (and on with
   acceleration limits): CasADi's SX count, and the generated C kernel's per call under
   callgrind (gcc -O2), when valgrind is installed (``python cli.py bench`` measures the whole
   NAME_step both ways);
2. SNS against the LP-then-QP reference (reference/limits_qp.py) at random states and
   set-points of each spec: s_SNS / s_opt with s_opt for ẏ_d° (the issue's comparison) and for
   ẏ* = A q̇⁰ (what SNS scales; equal to ẏ_d° when λ = 0), bounds from the URDF's velocity and
   position limits, and with an acceleration limit after a history from rest;
3. the property soak: N random problems per spec (default 100,000: the issue's count), boxes of
   every kind, set-points from 1e-6 to 1e300 and NaN/inf on some: bound violations, non-finite
   q̇_d, and the direction error |A q̇ − s ẏ*|₁ / (s |ẏ*|₁) where 0 < s < 1;
4. the wired C step in a closed loop (benchmarks/limits_wired.py), N steps per spec (default
   100,000) with the spec's limits and with acceleration limits: every taken step within the
   limits and the NumPy bounds, the task direction kept, holds at rest.

    python benchmarks/limits_soak.py                 (or: make limits-soak)
    python benchmarks/limits_soak.py --problems 10000 --lp 200 --steps 10000
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import itasc_spec  # noqa: E402
from benchmarks.limits_wired import wired_soak  # noqa: E402
from itasc_spec.model.sns import null_space_joints, sns_joint_velocity  # noqa: E402
from itasc_spec.spec.schema import DEFAULT_MOTION_RATIO  # noqa: E402
from reference import limits_qp as ref  # noqa: E402
from reference.problem import ref_problem  # noqa: E402
from sampling.limit_cases import Case, Problems  # noqa: E402
from sampling.states import CYLINDER_SPEC, TWO_TASK_SPEC  # noqa: E402

DBL_MAX = 1.7976931348623157e308
SPECS = {"cylinder_lwr": CYLINDER_SPEC, "two_task_lwr": TWO_TASK_SPEC}


DRIVER = r"""
#include <math.h>
#include <stdlib.h>
KERNEL
static double arg_buf[ARG_SIZE], res_buf[RES_SIZE];
int main(int argc, char **argv) {
    long calls = atol(argv[1]);
    const double *arg[N_IN];
    double *res[N_OUT];
    long o = 0;
    for (int i = 0; i < N_IN; ++i) { arg[i] = arg_buf + o; o += IN_SIZES[i]; }
    o = 0;
    for (int i = 0; i < N_OUT; ++i) { res[i] = res_buf + o; o += OUT_SIZES[i]; }
    for (long k = 0; k < ARG_SIZE; ++k) arg_buf[k] = 0.5 + 0.01 * (double)(k % 17);
    int iw[1];
    double w[1];
    for (long c = 0; c < calls; ++c) {
        arg_buf[c % ARG_SIZE] += 1e-9;
        PREFIX_kernel(arg, res, iw, w);
    }
    return res_buf[0] > 1e300;
}
"""


def c_instructions(f: ca.Function, prefix: str, workdir: Path) -> int | None:
    """Instructions per call of f's generated C kernel (gcc -O2), by callgrind: the difference
    of 2,000 and 1,000 calls, divided by 1,000. None without valgrind or a C compiler."""
    from itasc_spec.backends.c.kernel import dense, generate_kernel

    if shutil.which("valgrind") is None or shutil.which("cc") is None:
        return None
    f = dense(f)
    kernel = generate_kernel(f, prefix)
    ins = [f.nnz_in(i) for i in range(f.n_in())]
    outs = [f.nnz_out(i) for i in range(f.n_out())]
    src = (
        DRIVER.replace("KERNEL", kernel.source)
        .replace("PREFIX_kernel", kernel.function)
        .replace("ARG_SIZE", str(sum(ins)))
        .replace("RES_SIZE", str(sum(outs)))
        .replace("N_IN", str(len(ins)))
        .replace("N_OUT", str(len(outs)))
        .replace("IN_SIZES[i]", "((const long[]){" + ",".join(map(str, ins)) + "})[i]")
        .replace("OUT_SIZES[i]", "((const long[]){" + ",".join(map(str, outs)) + "})[i]")
    )
    (workdir / f"{prefix}.c").write_text(src)
    exe = workdir / prefix
    subprocess.run(
        ["cc", "-O2", "-std=c99", "-o", str(exe), str(workdir / f"{prefix}.c"), "-lm"], check=True
    )
    counts = []
    for calls in (1000, 2000):
        out = workdir / f"{prefix}.{calls}.cg"
        subprocess.run(
            ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", str(exe), str(calls)],
            check=True,
            capture_output=True,
        )
        summary = [ln for ln in out.read_text().splitlines() if ln.startswith("summary:")]
        counts.append(int(summary[0].split()[1]))
    return (counts[1] - counts[0]) // 1000


def instructions(spec_path: Path) -> list[tuple[str, int, int | None]]:
    """The step Function with solver.limits off (today's) and on (the spec's limits: velocity,
    position less the margin), and on with acceleration limits of 20 rad/s²: SX instructions and
    the C kernel's per call."""
    tmp = Path(tempfile.mkdtemp(prefix="limits_soak_"))
    accel = tmp / spec_path.name
    text = spec_path.read_text(encoding="utf-8")
    accel.write_text(text.replace("  nominal_q:", "  acceleration_limits: 20\n  nominal_q:", 1))
    rows = []
    for label, model in (
        ("step, solver.limits: off (today)", itasc_spec.load(spec_path, limits=False)),
        ("step, solver.limits: on", itasc_spec.load(spec_path)),
        ("step, on, acceleration limits 20 rad/s²", itasc_spec.load(accel)),
    ):
        step = model.step_function()
        rows.append((label, step.n_instructions(), c_instructions(step, "step", tmp)))
    shutil.rmtree(tmp)
    return rows


def lp_comparison(spec_path: Path, cases: int, seed: int) -> list[tuple[str, ...]]:
    model = itasc_spec.load(spec_path)
    problem = ref_problem(model)
    ratio = model.spec.solver.motion_ratio
    out = []
    for accel in (math.inf, 50.0):
        p = Problems(model, problem, accel)
        for damping in (0.0, None):
            rng = np.random.default_rng(seed)
            vs_y, vs_star, infeasible, capped = [], [], 0, 0
            for _ in range(cases):
                case = p.case(rng, damping)
                qdot, s, _ = p.solve(case)
                assert np.all(qdot >= case.lb) and np.all(qdot <= case.ub)
                for target, ratios in ((case.ydot, vs_y), (case.a @ case.eq8(), vs_star)):
                    # the reference with the same motion cap (docs/math.md, "A blocked task")
                    w = case.joint_weights
                    opt = ref.capped(case.a, target, w, case.lb, case.ub, ratio)
                    if opt is None:
                        infeasible += ratios is vs_y
                        continue
                    capped += ratios is vs_star and opt.capped
                    ratios.append(s / opt.s if opt.s > 0 else 1.0)
            mode = "velocity+position" if math.isinf(accel) else "acceleration 50"
            lam = "λ = 0" if damping == 0.0 else "random λ ≤ 0.1"
            for name, r in (("ẏ_d°", vs_y), ("ẏ*", vs_star)):
                a = np.array(r)
                stats = (a.min(), np.quantile(a, 0.01), np.median(a), a.max())
                row = (mode, lam, name, str(a.size), *(f"{v:.4f}" for v in stats))
                out.append((*row, f"{np.mean(a >= 0.95):.2%}"))
            out.append((mode, lam, "(LP infeasible for ẏ_d°)", str(infeasible), *[""] * 5))
            out.append((mode, lam, "(ẏ*: moved by the motion cap)", str(capped), *[""] * 5))
    return out


def redundancy(cases: int, seed: int) -> list[tuple[str, ...]]:
    """Several degrees of redundancy (rows of the cylinder task, random boxes): SNS proper."""
    model = itasc_spec.load(CYLINDER_SPEC)
    p = Problems(model, ref_problem(model))
    n = model.n
    a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])
    out = []
    for rows in ([0, 1, 2, 3, 4], [0, 1, 2], [3, 4, 5], [0]):
        m = len(rows)
        a, y = ca.SX.sym("A", m, n), ca.SX.sym("ydot", m)
        wq, wy, lam = ca.SX.sym("wq", n), ca.SX.sym("wy", m), ca.SX.sym("damping")
        lb, ub = ca.SX.sym("lb", n), ca.SX.sym("ub", n)
        res = sns_joint_velocity(a, y, wq, wy, lam, lb, ub, null_space_joints(a0[rows]))
        f = ca.Function("sns", [a, y, wq, wy, lam, lb, ub], [res.qdot, res.scale])
        rng = np.random.default_rng(seed)
        ratios = []
        for _ in range(cases):
            c = p.case(rng, 0.0)
            lo, hi = -rng.uniform(0.2, 2, n), rng.uniform(0.2, 2, n)
            case = Case(c.a[rows], c.ydot[rows], np.ones(n), np.ones(m), 0.0, lo, hi)
            q, s = (np.asarray(v).ravel() for v in f(*case.args()))
            assert np.all(q >= lo) and np.all(q <= hi)
            opt = ref.capped(case.a, case.ydot, case.joint_weights, lo, hi, DEFAULT_MOTION_RATIO)
            ratios.append(s[0] / opt.s if opt is not None and opt.s > 0 else 1.0)
        r = np.array(ratios)
        stats = (r.min(), np.quantile(r, 0.01), np.median(r))
        row = (f"{n - m} (rows {rows})", str(r.size), *(f"{v:.4f}" for v in stats))
        out.append((*row, f"{np.mean(r >= 0.95):.2%}", str(f.n_instructions())))
    return out


def soak(spec_path: Path, problems: int, seed: int, per_state: int = 20) -> dict[str, float]:
    model = itasc_spec.load(spec_path)
    p = Problems(model, ref_problem(model))
    rng = np.random.default_rng(seed)
    m, n = p.m, p.n
    stats = {"problems": 0, "violations": 0, "non_finite": 0, "scaled": 0, "stopped": 0}
    worst_dir = worst_raw = 0.0
    batch = 5000
    state: Case | None = None
    while stats["problems"] < problems:
        cases = []
        for k in range(min(batch, problems - stats["problems"])):
            if state is None or k % per_state == 0:
                state = p.case(rng)
            a, y = state.a.copy(), state.ydot * 10 ** rng.uniform(-6, 3)
            kind = k % 10
            if kind == 0:
                y = y * 1e297
            elif kind == 1:
                y[rng.integers(m)] = rng.choice([np.nan, np.inf, -np.inf])
            elif kind == 2:
                a[rng.integers(m), rng.integers(n)] = np.nan
            q_cmd = rng.uniform(np.array(p.limits.lower) - 0.1, np.array(p.limits.upper) + 0.1)
            lb, ub = p.box(q_cmd, np.zeros(n), float(rng.choice([5e-4, 1e-3, 2e-3])))
            if rng.random() < 0.3:  # boxes of every kind
                centre = rng.uniform(-1, 1, n) * rng.choice([0.0, 0.5, 3.0])
                half = rng.uniform(0, 2, n) * rng.choice([1.0, 0.01, 0.0], n, p=[0.8, 0.15, 0.05])
                free = rng.random(n) < 0.05
                lb = np.where(free, -DBL_MAX, centre - half)
                ub = np.where(free, DBL_MAX, centre + half)
            cases.append(
                Case(a, y, state.joint_weights, state.conflict_weights, state.damping, lb, ub)
            )
        args = [
            np.hstack([np.reshape(c.args()[i], (-1, n) if i == 0 else (-1, 1)) for c in cases])
            for i in range(7)
        ]
        q, s, _ = (np.asarray(v) for v in p.sns.map(len(cases))(*args))
        stats["violations"] += int(np.sum(np.any((q < args[5]) | (q > args[6]), axis=0)))
        # a q̇⁰ that is not finite is passed on (the step holds it: NONFINITE_RESULT)
        with np.errstate(all="ignore"):
            today = np.stack([c.eq8() for c in cases], axis=1)
        passed = ~np.all(np.isfinite(q), axis=0)
        bad_today = ~np.all(np.isfinite(today), axis=0) | (np.abs(today).max(0) > 1e300)
        stats["non_finite"] += int(np.sum(passed & ~bad_today))
        stats["passed_on"] = stats.get("passed_on", 0) + int(np.sum(passed))
        q = np.where(passed, 0.0, q)
        stats["stopped"] += int(np.sum(s == 0))
        for k, c in enumerate(cases):
            if k % 10 in (0, 1, 2) or not 0 < s[0, k] < 1:
                continue
            stats["scaled"] += 1
            target = c.a @ c.eq8()
            err = np.abs(c.a @ q[:, k] - s[0, k] * target).sum()
            size = s[0, k] * np.abs(target).sum()
            rounding = 1e-12 * (np.abs(c.a) @ np.abs(q[:, k])).sum()
            worst_dir = max(worst_dir, max(err - rounding, 0.0) / size)
            worst_raw = max(worst_raw, err / size)
        stats["problems"] += len(cases)
    return {**stats, "worst_direction": worst_dir, "worst_direction_raw": worst_raw}


def table(headers: tuple[str, ...], rows: list[tuple[str, ...]]) -> str:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    lines = [" | ".join(h.ljust(w) for h, w in zip(headers, widths, strict=True))]
    lines.append("-|-".join("-" * w for w in widths))
    lines += [" | ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--problems", type=int, default=100_000, help="soak problems per spec")
    ap.add_argument("--lp", type=int, default=600, help="LP/QP comparisons per spec and mode")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--steps", type=int, default=100_000, help="closed-loop steps of the wired C")
    args = ap.parse_args(argv)
    for name, path in SPECS.items():
        rows = instructions(path)
        base, c_base = rows[0][1], rows[0][2]
        print(f"\n## {name}: instructions per step, SX and C kernel (gcc -O2, callgrind), one run")
        print(
            table(
                ("Function", "SX", "vs today", "C kernel", "vs today"),
                [
                    (
                        label,
                        str(v),
                        f"{v / base - 1:+.1%}",
                        "-" if c is None else str(c),
                        "-" if c is None or not c_base else f"{c / c_base - 1:+.1%}",
                    )
                    for label, v, c in rows
                ],
            )
        )
        t0 = time.perf_counter()
        print(f"\n## {name}: s_SNS / s_opt, {args.lp} random states and set-points per row")
        print(
            table(
                ("bounds", "damping", "s_opt for", "n", "min", "1 %", "median", "max", "≥ 0.95"),
                lp_comparison(path, args.lp, args.seed),
            )
        )
        result = soak(path, args.problems, args.seed)
        print(f"\n## {name}: property soak")
        print(table(("quantity", "value"), [(k, f"{v:g}") for k, v in result.items()]))
        print(f"({time.perf_counter() - t0:.0f} s)")
        if result["violations"] or result["non_finite"] or result["worst_direction"] > 1e-9:
            return 1
        for label, extra in (("", ""), (", acceleration 20 rad/s²", "  acceleration_limits: 20\n")):
            t0 = time.perf_counter()
            wired = wired_soak(path, args.steps, args.seed, extra)
            print(f"\n## {name}{label}: the wired C step in a closed loop, {args.steps} steps")
            print(table(("quantity", "value"), [(k, f"{v:g}") for k, v in wired.items()]))
            print(f"({time.perf_counter() - t0:.0f} s)")
            if any(v for k, v in wired.items() if k.startswith("violations")):
                return 1
    print(f"\n## cylinder_lwr's rows: s_SNS / s_opt (λ = 0) for n − m > 1, {args.lp} cases each")
    print(
        table(
            ("redundancy", "n", "min", "1 %", "median", "≥ 0.95", "SNS instructions"),
            redundancy(args.lp, args.seed),
        )
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
