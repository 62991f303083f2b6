"""A scenario's metrics measured on a run's log, each next to what the paper's equations predict
and judged by its bound (:class:`runtime.scenario.Metric`).

The kinds (``docs/scenarios.md``): ``error``, ``tool_error``, ``force``, ``force_error``,
``static_displacement`` (eq. 26), ``stiffness`` (eq. 27, in a window or along it),
``damper_velocity`` (eq. 28), ``time_constant`` and ``time_lag`` (eq. 25), ``settling_time``,
``tool_motion``, ``joint_rate``, ``joint_margin``, ``joint_acceleration``, ``held_steps``,
``status_steps`` and ``error_direction`` (the joint limits: a task slowed down, not distorted).
Every run also reports the limit margins (``joint_rate``, ``joint_margin``) unless its scenario
lists them itself.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from itasc_spec.model import Model
from itasc_spec.model.status import HOLDS, Status
from runtime.fault_metrics import FAULT_KINDS
from runtime.faults import active_steps
from runtime.loop import RunLog
from runtime.metric_view import Figure, RunView, judge, scaled, stat_of
from runtime.scenario import Metric, Scenario

# ---- errors and forces ---------------------------------------------------------------------------


def error(r: RunView, mt: Metric) -> Figure:
    i, sel = r.row(mt), r.sel(mt)
    scale, unit = scaled(mt, "m" if r.linear(i) else "rad")
    e = r.log.y[sel, i] - r.log.y_d[sel, i]
    value = scale * stat_of(e, mt.stat)
    assert mt.output is not None
    return judge(mt, f"{mt.stat} error of {mt.output.name}", value, mt.target, unit)


def vkc_point(model: Model, task: str, coords: np.ndarray) -> np.ndarray:
    """The position of o2 in o1 (rows of ``coords``: the task's six VKC coordinates)."""
    prims = next(t for t in model.spec.loop_tasks if t.name == task).vkc
    n = coords.shape[0]
    p = np.zeros((n, 3))
    rot = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    for k, prim in enumerate(prims):
        v = coords[:, k]
        ax = prim.type.axis
        if prim.type.is_rotation:
            c, s = np.cos(v), np.sin(v)
            step = np.zeros((n, 3, 3))
            a, b = [(1, 2), (2, 0), (0, 1)][ax]
            step[:, ax, ax] = 1.0
            step[:, a, a], step[:, a, b], step[:, b, a], step[:, b, b] = c, -s, s, c
            rot = rot @ step
        else:
            p = p + rot[:, :, ax] * v[:, None]
    return p


def tool_points(r: RunView, task: str, sel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """o2 in o1 where the outputs are (y) and where the set-points put it (y_d); the task's
    coordinates that are no output as the loop closure has them (χ_f)."""
    log, model = r.log, r.model
    ti = [t.name for t in model.spec.loop_tasks].index(task)
    spec_task = model.spec.loop_tasks[ti]
    assert log.chi_f is not None
    actual = log.chi_f[sel, 6 * ti : 6 * ti + 6].copy()
    wanted = actual.copy()
    for row in model.rows:
        if row.task == task and row.coord is not None:
            k = list(spec_task.coords).index(row.coord)
            actual[:, k], wanted[:, k] = log.y[sel, row.index], log.y_d[sel, row.index]
    return vkc_point(model, task, actual), vkc_point(model, task, wanted)


def tool_error(r: RunView, mt: Metric) -> Figure:
    task = mt.task or r.model.spec.loop_tasks[0].name
    scale, unit = scaled(mt, "mm")
    p, p_d = tool_points(r, task, r.sel(mt))
    e = scale * np.linalg.norm(p - p_d, axis=1)
    return judge(
        mt, f"{mt.stat} tool position error ({task})", stat_of(e, mt.stat), mt.target, unit
    )


def force(r: RunView, mt: Metric) -> Figure:
    i, sel = r.row(mt), r.sel(mt)
    unit = "N" if r.linear(i) else "N·m"
    value = stat_of(r.force(mt.source)[sel, i], mt.stat)
    assert mt.output is not None
    return judge(mt, f"{mt.stat} of τ_{mt.output.name} ({mt.source})", value, mt.target, unit)


def force_error(r: RunView, mt: Metric) -> Figure:
    i, sel = r.row(mt), r.sel(mt)
    unit = "N" if r.linear(i) else "N·m"
    e = r.force(mt.source)[sel, i] - r.log.tau_y_d[sel, i]
    assert mt.output is not None
    name = f"{mt.stat} force error along {mt.output.name} ({mt.source})"
    return judge(mt, name, stat_of(e, mt.stat), mt.target, unit)


def settling_time(r: RunView, mt: Metric) -> Figure:
    """From ``since`` (default: the window's start), how long until |τ − τ_y,d| stays within
    the tolerance to the window's end (NaN: it never does)."""
    i, sel = r.row(mt), r.sel(mt)
    since = mt.since if mt.since is not None else (mt.window or (0.0, 0.0))[0]
    sel &= r.log.t >= since
    t = r.log.t[sel]
    e = np.abs(r.force(mt.source)[sel, i] - r.log.tau_y_d[sel, i])
    assert mt.tolerance is not None and mt.output is not None
    outside = np.flatnonzero(e > mt.tolerance)
    if outside.size == 0:
        value = 0.0
    elif outside[-1] == t.size - 1:
        value = math.nan
    else:
        value = float(t[outside[-1] + 1] - since)
    unit = "N" if r.linear(i) else "N·m"
    name = f"time until τ_{mt.output.name} stays within {mt.tolerance:g} {unit} of τ_d"
    return judge(mt, name, value, None, "s")


def tool_motion(r: RunView, mt: Metric) -> Figure:
    sel = r.sel(mt)
    scale, unit = scaled(mt, "mm")
    tool = r.log.tool[sel]
    value = float(scale * np.abs(tool - tool[0]).max()) if tool.size else math.nan
    return judge(mt, "max tool motion", value, mt.target, unit)


# ---- the paper's equations -----------------------------------------------------------------------


def static_prediction(log: RunLog, sel: np.ndarray) -> np.ndarray:
    """Eq. 26 solved for the displacement of the impedance rows under the external force:
    y − y_d = W/(1 − W) 𝔆_y f, with f the generalised force on the robot (f = −τ_y)."""
    w = log.w[sel].mean(0)
    c_y = log.C_y[sel].mean(0)
    f = log.f_external[sel].mean(0)
    ratio = np.where((w > 0) & (w < 1), w / np.where(w < 1, 1 - w, 1), 0.0)
    return ratio * (c_y @ f)


def static_displacement(r: RunView, mt: Metric) -> Figure:
    i, sel, log = r.row(mt), r.sel(mt), r.log
    disp = (log.y[sel] - log.y_d[sel]).mean(0)
    pred = static_prediction(log, sel)
    assert mt.output is not None
    return judge(
        mt,
        f"static displacement of {mt.output.name} (eq. 26)",
        float(disp[i]),
        float(pred[i]),
        "m" if r.linear(i) else "rad",
    )


def stiffness(r: RunView, mt: Metric) -> Figure:
    """(f + τ_y,d)/(y − y_d) against eq. 27's (1 − w)/(w 𝔆_y,ii), of the window's means; or
    ``along`` it, block by block (``every`` s, default 0.5 s: a contact's force is only right
    on average), the block that departs most from its own prediction."""
    i, sel, log = r.row(mt), r.sel(mt), r.log
    unit = "N/m" if r.linear(i) else "N·m/rad"
    assert mt.output is not None
    if not mt.along:
        f = log.f_external[sel, i] + log.tau_y_d[sel, i]
        disp = (log.y[sel] - log.y_d[sel]).mean(0)
        w_mean = log.w[sel, i].mean()
        pred_k = (1 - w_mean) / (w_mean * log.C_y[sel, i, i].mean())
        name = f"stiffness along {mt.output.name} (eq. 27)"
        return judge(mt, name, float(f.mean() / disp[i]), float(pred_k), unit)
    dt = float(log.t[1] - log.t[0])
    per = max(1, round((mt.every or 0.5) / dt))
    idx = np.flatnonzero(sel)
    blocks = [idx[k : k + per] for k in range(0, idx.size - per + 1, per)] or [idx]
    k_meas, k_pred = [], []
    for b in blocks:
        f = float(np.mean(log.f_external[b, i] + log.tau_y_d[b, i]))
        w = float(log.w[b, i].mean())
        k_meas.append(f / float(np.mean(log.y[b, i] - log.y_d[b, i])))
        k_pred.append((1 - w) / (w * float(log.C_y[b, i, i].mean())))
    worst = int(np.argmax(np.abs(np.array(k_meas) / np.array(k_pred) - 1.0)))
    name = f"stiffness along {mt.output.name} (eq. 27), the block furthest from it"
    return judge(mt, name, k_meas[worst], k_pred[worst], unit)


def damper_velocity(r: RunView, mt: Metric) -> Figure:
    """The slope of y in the window against eq. 28: ẏ = K_p w (𝔆_y f)_i."""
    i, sel, log = r.row(mt), r.sel(mt), r.log
    vel = float(np.polyfit(log.t[sel], log.y[sel, i], 1)[0])
    kp = log.w[sel, i].mean() * r.kp[i]
    pred = float(kp * (log.C_y[sel].mean(0) @ log.f_external[sel].mean(0))[i])
    assert mt.output is not None
    return judge(
        mt,
        f"velocity of {mt.output.name} (eq. 28 damper)",
        vel,
        pred,
        "m/s" if r.linear(i) else "rad/s",
    )


def time_constant(r: RunView, mt: Metric) -> Figure:
    """The free return of an impedance output, e(t) = e0 exp(−t/τ) fitted log-linearly, against
    eq. 25 with no force: τ = 1/((1 − w) K_p)."""
    i, sel, log = r.row(mt), r.sel(mt), r.log
    e = np.abs(log.y[sel, i] - log.y_d[sel, i])
    t = log.t[sel]
    keep = e > 0.02 * e.max()
    slope = np.polyfit(t[keep] - t[0], np.log(e[keep]), 1)[0]
    w = log.w[sel, i].mean()
    pred = 1.0 / ((1 - w) * r.kp[i])
    assert mt.output is not None
    return judge(mt, f"time constant of {mt.output.name}", float(-1.0 / slope), float(pred), "s")


def time_lag(r: RunView, mt: Metric) -> Figure:
    """The delay s [s], up to 2 s, that best aligns y(t) with y_d(t − s), against eq. 25 with
    zero force: w/((1 − w) K_p)."""
    i, sel, log = r.row(mt), r.sel(mt), r.log
    y, yd = log.y[sel, i], log.y_d[sel, i]
    dt = float(log.t[1] - log.t[0])
    shifts = range(min(int(2.0 / dt), y.size // 2))
    errors = [float(np.mean((y[k:] - yd[: yd.size - k]) ** 2)) for k in shifts]
    lag = float(np.argmin(errors)) * dt
    w = float(log.w[sel, i].mean())
    assert mt.output is not None
    return judge(
        mt,
        f"time lag of {mt.output.name} behind its set-point",
        lag,
        w / ((1 - w) * float(r.kp[i])),
        "s",
    )


# ---- limits and status ---------------------------------------------------------------------------


def joint_rate(r: RunView, mt: Metric) -> Figure:
    return _limit(mt, joint_rate_figure(r.log, r.model, r.sel(mt)))


def joint_acceleration(r: RunView, mt: Metric) -> Figure:
    """The largest change of a joint's command rate from one step to the next, over the period
    [rad/s²] (the spec's ``robot.acceleration_limits`` bound it where given)."""
    log, sel = r.log, r.sel(mt)
    q_cmd, t = log.q_cmd[sel], log.t[sel]
    rates = np.diff(q_cmd, axis=0) / np.diff(t)[:, None]
    acc = np.abs(np.diff(rates, axis=0)) / np.diff(t)[1:, None] if len(rates) > 1 else rates[:0]
    if acc.size == 0:
        return judge(mt, "peak joint command acceleration", math.nan, None, "rad/s²")
    j = int(np.argmax(acc.max(axis=0)))
    name = f"peak joint command acceleration ({r.model.spec.robot.joints[j].name})"
    return judge(mt, name, float(acc[:, j].max()), None, "rad/s²")


def joint_margin(r: RunView, mt: Metric) -> Figure:
    return _limit(mt, joint_margin_figure(r.log, r.model, r.sel(mt)))


def _limit(mt: Metric, fig: Figure) -> Figure:
    """A limit figure with the scenario's bound (and name, note) if it gives one, else its own
    bound (below the limit)."""
    judged = judge(mt, fig.name, fig.measured, None, fig.unit, fig.bound)
    passed = fig.passed if mt.bound is None else judged.passed
    return Figure(judged.name, fig.measured, None, fig.unit, judged.bound, passed)


def held_steps(r: RunView, mt: Metric) -> Figure:
    """The steps with a hold status bit; with ``nan`` faults predicted: their steps in the
    window (a non-finite input holds the step, NONFINITE_INPUT)."""
    fig = status_steps(r, replace(mt, bits=("HOLDS",)))
    nan = [active_steps(f, r.log.t) for f in r.sc.faults if f.kind == "nan"]
    if not nan:
        return fig
    pred = float(np.count_nonzero(r.sel(mt)[np.unique(np.concatenate(nan))]))
    return judge(mt, fig.name, fig.measured, pred, fig.unit)


def status_steps(r: RunView, mt: Metric) -> Figure:
    """The steps of the window whose status has one of the metric's ``bits`` (a count, or with
    ``share`` their share of the window's steps)."""
    mask = 0
    for name in mt.bits:
        mask |= int(HOLDS) if name == "HOLDS" else int(Status[name])
    sel = r.sel(mt)
    flagged = np.count_nonzero(r.log.status[sel] & mask)
    what = "a HOLDS status bit" if mt.bits == ("HOLDS",) else " or ".join(mt.bits)
    if mt.share:
        share = 100.0 * flagged / max(int(np.count_nonzero(sel)), 1)
        return judge(mt, f"share of the steps with {what}", share, None, "%")
    held = "held" if mt.bits == ("HOLDS",) else "flagged"
    return judge(mt, f"steps the controller {held} ({what})", float(flagged), None, "steps")


def error_direction(r: RunView, mt: Metric) -> Figure:
    """How well the error y_d − y of the outputs (of ``task``, default all) keeps its direction
    through the window: the least cosine between it at a step and at the window's first step
    (1: the task stopped along its error, not distorted; a task blocked by a joint limit)."""
    rows = [row.index for row in r.model.rows if mt.task is None or row.task == mt.task]
    sel = r.sel(mt)
    e = (r.log.y_d[sel] - r.log.y[sel])[:, rows]
    norm = np.linalg.norm(e, axis=1)
    if e.shape[0] == 0 or norm[0] == 0.0:
        cos = math.nan
    else:
        cos = float(np.min((e @ e[0]) / np.where(norm > 0.0, norm, 1.0) / norm[0]))
    name = f"direction of the error of {mt.task or 'the outputs'} kept: least cos to its first"
    return judge(mt, name, cos, None, "")


def joint_rate_figure(log: RunLog, model: Model, sel: np.ndarray | None = None) -> Figure:
    """The fastest joint command of the run as a fraction of its joint's velocity limit (the
    URDF's or the spec's): at most 1 (the limit handling holds a joint at its limit), no step
    of the generated C/FMU has VELOCITY_LIMIT (|q̇_d| above it); up to the rounding of the
    differences of q_cmd."""
    limits = np.array([j.velocity for j in model.spec.robot.joints])
    q_cmd, t = (log.q_cmd, log.t) if sel is None else (log.q_cmd[sel], log.t[sel])
    rates = np.abs(np.diff(q_cmd, axis=0)) / np.diff(t)[:, None]
    peak = 100.0 * float(np.max(rates / limits)) if len(rates) else 0.0
    name = "peak joint command rate, of its joint's velocity limit"
    ok = peak <= 100.0 * (1.0 + 1e-9)
    return Figure(name, peak, None, "%", "≤ 100 % (no VELOCITY_LIMIT)", ok)


def joint_margin_figure(log: RunLog, model: Model, sel: np.ndarray | None = None) -> Figure:
    """How close the joint command came to a position limit (the URDF's): above 0, no step of
    the generated C/FMU has JOINT_LIMIT."""
    joints = model.spec.robot.joints
    lower = np.array([j.lower for j in joints])
    upper = np.array([j.upper for j in joints])
    q_cmd = log.q_cmd if sel is None else log.q_cmd[sel]
    margin = float(np.min(np.minimum(q_cmd - lower, upper - q_cmd)))
    name = "smallest distance of the joint command to a position limit"
    return Figure(name, margin, None, "rad", "> 0 (no JOINT_LIMIT)", margin > 0.0)


KINDS: dict[str, Callable[[RunView, Metric], Figure]] = {
    "error": error,
    "tool_error": tool_error,
    "force": force,
    "force_error": force_error,
    "static_displacement": static_displacement,
    "stiffness": stiffness,
    "damper_velocity": damper_velocity,
    "time_constant": time_constant,
    "time_lag": time_lag,
    "settling_time": settling_time,
    "tool_motion": tool_motion,
    "joint_rate": joint_rate,
    "joint_margin": joint_margin,
    "joint_acceleration": joint_acceleration,
    "held_steps": held_steps,
    "status_steps": status_steps,
    "error_direction": error_direction,
    **FAULT_KINDS,
}
ALWAYS = ("joint_rate", "joint_margin")  # reported by every run


def figures(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    """The scenario's figures; none if the run stops before one of its windows ends."""
    end = log.t[-1] + 1.5 * (log.t[1] - log.t[0])
    windows = {
        **sc.windows,
        **{
            f"[{a:g}, {b:g}]": (a, b)
            for m in sc.metrics
            if m.window is not None and m.window_name is None
            for a, b in [m.window]
        },
    }
    cut = [name for name, (_, stop) in windows.items() if stop > end]
    if cut:
        return [
            Figure(
                f"not measured: the run ends before window(s) {', '.join(cut)}",
                math.nan,
                None,
                "",
                "reported",
                None,
            )
        ]
    run = RunView(log, model, sc)
    out = []
    for mt in sc.metrics:
        fig = KINDS[mt.kind](run, mt)
        out.append(Figure(fig.name.replace("{sensing}", sc.sensing), *_rest(fig)))
    listed = {mt.kind for mt in sc.metrics}
    out += [KINDS[k](run, Metric(k, "")) for k in ALWAYS if k not in listed]
    return out


def _rest(fig: Figure) -> tuple[float, float | None, str, str, bool | None]:
    return fig.measured, fig.predicted, fig.unit, fig.bound, fig.passed
