"""The JSON manifest that travels with every generated controller."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from itasc_spec import __version__
from itasc_spec.model import Model, startup


def manifest(model: Model) -> dict[str, Any]:
    """Everything a backend or the runtime needs besides the step Function itself."""
    spec = model.spec
    defaults = {k: np.atleast_1d(v).tolist() for k, v in model.default_parameters().items()}
    return {
        "generator": f"itasc_spec {__version__}",
        "name": spec.name,
        "spec": spec.source,
        "spec_sha256": spec.sha256,
        "mode_overrides": list(spec.overrides),
        "n_joints": model.n,
        "n_outputs": model.m,
        "n_tasks": model.n_tasks,
        "closure_iterations": spec.solver.closure_iterations,
        "inputs": [_signal(s) for s in model.inputs],
        "outputs": [_signal(s) for s in model.outputs],
        "rows": [
            {
                "index": r.index,
                "task": r.task,
                "coord": r.coord,
                "joint": r.joint,
                "mode": r.mode.value,
                "weight": r.weight,
                "kp": r.kp,
                "conflict_weight": r.conflict_weight,
                "y_unit": r.y_unit,
                "tau_unit": r.tau_unit,
            }
            for r in model.rows
        ],
        "tasks": [
            {
                "name": t.name,
                "o1": t.o1,
                "o2": t.o2,
                "vkc": [{"type": p.type.value, "coord": p.coord} for p in t.vkc],
            }
            for t in spec.loop_tasks  # the loops: χ_f, J_vkc, closure_residual are over these
        ],
        "joints": [
            {
                "name": j.name,
                "kind": j.kind,
                "lower": _limit(j.lower),
                "upper": _limit(j.upper),
                "effort": _limit(j.effort),  # [N·m|N]
                "velocity": _limit(j.velocity),  # [rad/s|m/s]
            }
            for j in spec.robot.joints
        ],
        "robot": {"urdf": spec.robot.urdf_name, "tip": spec.robot.tip},
        "nominal_q": list(spec.robot.nominal_q),
        "warm_start": model.warm_start().tolist(),
        "startup": {  # the start-up closure's branch search (itasc_spec.model.startup)
            "seeds": model.startup_seeds,
            "iterations": startup.ITERATIONS,
            "tol": startup.TOL,
            "max_step": startup.MAX_STEP,
        },
        "defaults": defaults,
    }


def _signal(s: Any) -> dict[str, Any]:
    return {"name": s.name, "shape": list(s.shape), "unit": s.unit, "description": s.description}


def _limit(value: float) -> float | None:
    """A joint limit for JSON: null when there is none (±inf is not JSON)."""
    return float(value) if math.isfinite(value) else None
