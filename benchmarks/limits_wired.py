"""The wired step's limit properties in a long closed loop (issue 11, item 6): the generated C
library of a spec (``solver.limits: on``) steps a robot that follows its command, through random
states (restarts near nominal), set-points near, far and absurd (up to 1e300), NaN on single
steps; every taken step is checked against

- the velocity limits, and the bounds the NumPy reference (reference/limits_qp.py) computes for
  its q_cmd, previous q̇_d and period;
- the position limits less the margin (a command that starts inside stays inside);
- the direction: A q̇_d = s A q̇⁰ within 1e-9 of s |A q̇⁰|₁ (beyond the rounding floor of
  A q̇ itself) where 0 < s < 1, q̇⁰ from the same library built with ``solver.limits: off``
  (the stateless call at the same inputs);
- a held step: the command stands still, and the next step's q̇_d_prev is 0.

Run by ``benchmarks/limits_soak.py`` (``make limits-soak``: 100,000 steps per spec).
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

import itasc_spec
from itasc_spec.backends.c import emit_and_build, load
from itasc_spec.model.limits import joint_limits
from itasc_spec.model.status import HOLDS
from reference import limits_qp as lq


def _spec_variant(spec_path: Path, extra: str, folder: Path) -> Path:
    if not extra:
        return spec_path
    text = spec_path.read_text(encoding="utf-8")
    anchor = "  nominal_q:"
    path = folder / spec_path.name
    path.write_text(text.replace(anchor, extra + anchor, 1), encoding="utf-8")
    return path


def wired_soak(spec_path: Path, steps: int, seed: int, extra: str = "") -> dict[str, Any]:
    """Counts of what happened and of the violations (all 0 when the properties hold)."""
    with tempfile.TemporaryDirectory(prefix="limits_wired_") as tmp:
        path = _spec_variant(spec_path, extra, Path(tmp))
        model = itasc_spec.load(path)
        emit_and_build(model, Path(tmp) / "on")
        emit_and_build(itasc_spec.load(path, limits=False), Path(tmp) / "off")
        lib, today = load(Path(tmp) / "on"), load(Path(tmp) / "off")
        return _loop(model, lib, today, steps, seed)


def _loop(model: Any, lib: Any, today: Any, steps: int, seed: int) -> dict[str, Any]:
    lim = joint_limits(model.spec.robot)
    lower, upper, vel, acc, margin = map(
        np.array, (lim.lower, lim.upper, lim.velocity, lim.acceleration, lim.margin)
    )
    weights = np.asarray(model.spec.solver.joint_weights, dtype=float)
    period = float(model.spec.control.period)
    n, m = model.n, model.m
    rng = np.random.default_rng(seed)
    counts = dict.fromkeys(
        ("steps", "taken", "held", "scaled", "saturated", "direction_checked", "restarts"), 0
    )
    bad = dict.fromkeys(("velocity", "bounds", "position", "direction", "hold"), 0)
    worst = worst_raw = 0.0
    q0 = np.array(model.spec.robot.nominal_q)
    c = q = prev = y0 = y_d = None
    zeros_n, zeros_m = np.zeros(n), np.zeros(m)
    for k in range(steps):
        if k % 500 == 0:  # a restart near nominal
            q = q0 + rng.uniform(-0.3, 0.3, n)
            c = lib.controller()
            c.init(q)
            y0 = c.step(q)["y"].copy()
            q = c.q_cmd
            prev = c.step(q, y_d=y0)["qdot_d"].copy()
            counts["restarts"] += 1
        if k % 25 == 0:
            y_d = y0 + rng.uniform(-1, 1, m) * rng.choice([0.001, 0.05, 0.5, 5.0, 1e3])
        given = y_d.copy()
        kind = rng.random()
        if kind < 0.01:
            given = np.full(m, 1e300) * rng.choice([-1.0, 1.0])
        elif kind < 0.02:
            given[rng.integers(m)] = np.nan
        q_cmd, chi = c.q_cmd, c.chi_f
        lb, ub = lq.joint_velocity_bounds(lower, upper, vel, acc, margin, q_cmd, prev, period)
        out = c.step(q, zeros_n, given)
        counts["steps"] += 1
        status = int(out["status"])
        qd = out["qdot_d"]
        if status & HOLDS:
            counts["held"] += 1
            bad["hold"] += int(qd.any() or not np.array_equal(out["q_cmd_next"], q_cmd))
            prev = np.zeros(n)
            continue
        counts["taken"] += 1
        s = float(out["task_scale"][0])
        tol = 1e-12 * np.maximum(1.0, np.abs(ub))
        bad["velocity"] += int(np.any(np.abs(qd) > vel))
        bad["bounds"] += int(np.any(qd < lb - tol) or np.any(qd > ub + tol))
        inside = (q_cmd >= lower + margin) & (q_cmd <= upper - margin)
        nxt = out["q_cmd_next"]
        bad["position"] += int(np.any(inside & ((nxt < lower + margin) | (nxt > upper - margin))))
        counts["scaled"] += s < 1.0
        counts["saturated"] += bool(out["saturation"].any())
        if 0.0 < s < 1.0:
            ref = today(
                q=q, q_cmd=q_cmd, tau_ext=zeros_n, chi_f_guess=chi, y_d=given, y_d_dot=zeros_m,
                tau_y_d=zeros_m, tau_y_d_dot=zeros_m, **c.params,
            )  # fmt: skip
            a, q0_today = ref["A"], ref["qdot_d"].ravel()
            target = a @ q0_today
            size = s * np.abs(target).sum()
            if np.all(np.isfinite(target)) and size > 0:
                err = np.abs(a @ qd - s * target).sum()
                floor = 1e-13 * np.sqrt(m * np.sum(a**2 / weights)) * np.sqrt(weights @ qd**2)
                rel = max(err - floor, 0.0) / size
                worst = max(worst, rel)
                worst_raw = max(worst_raw, err / size)
                bad["direction"] += int(rel > 1e-9)
                counts["direction_checked"] += 1
        prev = qd.copy()
        q = nxt  # the robot follows its command
    return {
        **counts,
        **{f"violations_{k}": v for k, v in bad.items()},
        "worst_direction": worst,
        "worst_direction_raw": worst_raw,  # the rounding floor not taken off
    }
