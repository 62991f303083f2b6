"""How many Newton iterations the per-step loop closure needs (docs/math.md's table).

From the loop closed at a random configuration near nominal_q (the start-up closure), every
joint moves by k times its velocity limit over one period, the sign random per joint; the
closure then runs 1 … N Newton iterations from the old χ_f (the warm start a step gets). The
table is the worst whole-SE(3) residual after each count over the configurations.

    python benchmarks/closure_convergence.py [specs/cylinder_lwr.yaml] [--configurations 200]
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import casadi as ca
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FACTORS = (0.25, 1.0, 3.0, 10.0)


def worst_residuals(
    spec: Path, configurations: int, iterations: int, seed: int = 1
) -> dict[float, list[float]]:
    """factor k → the worst residual after 1 … ``iterations`` Newton iterations."""
    import itasc_spec
    from itasc_spec.model.closure import close_loop

    model = itasc_spec.load(spec)
    q, guess = ca.SX.sym("q", model.n), ca.SX.sym("guess", 6)
    task = model.spec.loop_tasks[0]
    t_rob = model._task_pose(task, model.kinematics(q, task.o2))
    prims = [p.type for p in task.vkc]
    residual = [
        ca.Function("r", [q, guess], [close_loop(prims, t_rob, guess, k)[2]])
        for k in range(1, iterations + 1)
    ]
    rng = np.random.default_rng(seed)
    q0 = np.array(model.spec.robot.nominal_q)
    period = float(model.spec.control.period)
    limits = np.array([j.velocity for j in model.spec.robot.joints])
    limits = np.where(np.isfinite(limits), limits, 1.0)
    worst = {k: [0.0] * iterations for k in FACTORS}
    for _ in range(configurations):
        qa = q0 + rng.uniform(-0.4, 0.4, model.n)
        chi = model.closed_chi(qa)
        signs = rng.choice([-1.0, 1.0], model.n)
        for k in FACTORS:
            qb = qa + signs * limits * period * k
            for i, f in enumerate(residual):
                worst[k][i] = max(worst[k][i], float(f(qb, chi[:6])))
    return worst


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("spec", nargs="?", default=str(ROOT / "specs" / "cylinder_lwr.yaml"))
    p.add_argument("--configurations", type=int, default=200)
    p.add_argument("--iterations", type=int, default=4)
    args = p.parse_args(argv)
    worst = worst_residuals(Path(args.spec), args.configurations, args.iterations)
    print("| iterations | " + " | ".join(f"k = {k:g}" for k in FACTORS) + " |")
    print("|---|" + "---|" * len(FACTORS))
    for i in range(args.iterations):
        print(f"| {i + 1} | " + " | ".join(f"{worst[k][i]:.1e}" for k in FACTORS) + " |")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
