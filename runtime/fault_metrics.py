"""The metric kinds of a disturbed run (issue 12's fault scenarios, ``specs/faults``), in the
registry of :mod:`runtime.metrics` like every other kind:

- ``force_deviation``, ``tool_deviation``: the largest change the faults cause, against the same
  scenario run without its faults (:attr:`RunView.base`, run by :func:`runtime.api.run_prepared`
  when a scenario lists one of these kinds);
- ``travel_excess``, ``output_travel``, ``contact_lost_time``: a force output with a travel
  bound (a search distance, ``travel:`` in the spec) that loses its contact;

Each measures on the log and, where the paper's equations say something, predicts.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from itasc_spec.model.status import Status
from runtime.faults import active_steps
from runtime.metric_view import Figure, RunView, force_of, judge, scaled
from runtime.scenario import Metric

BASELINE_KINDS = ("force_deviation", "tool_deviation")  # they need the run without faults


def _base(r: RunView, mt: Metric) -> RunView:
    assert r.base is not None, f"{mt.kind} needs the run without faults (runtime.api)"
    return RunView(r.base, r.model, r.sc)


def force_deviation(r: RunView, mt: Metric) -> Figure:
    """The largest change of the force along the output (``source``) the faults cause.

    Predicted, quasi-statically with a frictionless tip (the robot's stiffness along the output
    is then 1/𝔆_ii; a tip held by friction is stiffer, up to 𝔆_ii (𝔆_y⁻¹)_ii times, 3.1 at
    exp. 6's contact), for a ``zero`` or ``offset`` fault of ``tau_ext`` that starts in the
    window, by what the force branch of eq. 25 does while the measurement is wrong: it moves the
    output at K_p (𝔆_y Δτ_y)_i for the fault's T, Δτ_y the error in the τ_y it sees; the force
    changes by K_p T |(𝔆_y Δτ_y)_i| / 𝔆_ii (a dropout to zero: K_p T |F|). A step the
    controller held (its τ_y not finite) changes nothing: 0."""
    base, i, sel = _base(r, mt), r.row(mt), r.sel(mt)
    log = r.log
    dev = np.abs(force_of(log, mt.source)[sel, i] - force_of(base.log, mt.source)[sel, i])
    pred = None
    period = float(log.t[1] - log.t[0])
    for f in r.sc.faults:
        on = active_steps(f, log.t)
        if f.signal != "tau_ext" or f.kind not in ("zero", "offset") or not on.size:
            continue
        k = int(on[0])
        if not sel[k]:
            continue  # the window is after the fault: no prediction of its own
        c = base.log.C_y[k]
        d_tau = log.tau_y[k] - base.log.tau_y[k]  # what the fault made τ_y read
        if not np.isfinite(d_tau).all():  # held, not computed: the loop never saw it
            pred = 0.0
            continue
        pred = r.kp[i] * period * on.size * abs(float(c[i] @ d_tau)) / float(c[i, i])
    unit = "N" if r.linear(i) else "N·m"
    assert mt.output is not None
    name = f"largest change of τ_{mt.output.name} ({mt.source}) against the run without faults"
    return judge(mt, name, float(dev.max()) if dev.size else math.nan, pred, unit)


def tool_deviation(r: RunView, mt: Metric) -> Figure:
    base, sel = _base(r, mt), r.sel(mt)
    scale, unit = scaled(mt, "mm")
    dev = np.linalg.norm(r.log.tool[sel] - base.log.tool[sel], axis=1)
    value = scale * float(dev.max()) if dev.size else math.nan
    return judge(
        mt, "largest change of the tool position against the run without faults", value, None, unit
    )


def _travel(r: RunView, mt: Metric) -> tuple[int, float | None]:
    i = r.row(mt)
    return i, r.model.rows[i].travel


def travel_excess(r: RunView, mt: Metric) -> Figure:
    """How far the output went beyond its travel band |y − y_d| <= d (0: never); predicted 0."""
    (i, d), sel = _travel(r, mt), r.sel(mt)
    assert d is not None and mt.output is not None  # runtime.scenario.bind
    scale, unit = scaled(mt, "mm" if r.linear(i) else "deg")
    beyond = np.abs(r.log.y[sel, i] - r.log.y_d[sel, i]) - d
    value = scale * max(float(beyond.max()), 0.0) if beyond.size else math.nan
    name = f"{mt.output.name} beyond its travel of {scale * d:g} {unit}"
    return judge(mt, name, value, 0.0, unit)


def output_travel(r: RunView, mt: Metric) -> Figure:
    """How far the output moved from the window's start to its end; with a travel bound d
    predicted to the band's edge: d − |y_d − y| at the start (where a lost contact stops it)."""
    (i, d), sel = _travel(r, mt), r.sel(mt)
    scale, unit = scaled(mt, "mm" if r.linear(i) else "deg")
    idx = np.flatnonzero(sel)
    y, y_d = r.log.y[:, i], r.log.y_d[:, i]
    value = scale * abs(float(y[idx[-1]] - y[idx[0]])) if idx.size else math.nan
    pred = None if d is None or not idx.size else scale * (d - abs(float(y_d[idx[0]] - y[idx[0]])))
    assert mt.output is not None
    return judge(mt, f"travel of {mt.output.name} in the window", value, pred, unit)


def contact_lost_time(r: RunView, mt: Metric) -> Figure:
    """From the window's start to the first step with CONTACT_LOST [s] (inf: never). Predicted
    by eq. 28: in free space (τ_y = 0) the output runs at K_p 𝔆_ii |τ_y,d|, and the bound
    starts to slow it, saying so, once the distance left to the band's edge is below |ẏ|/K_p."""
    (i, d), sel, log = _travel(r, mt), r.sel(mt), r.log
    assert d is not None  # runtime.scenario.bind
    lost = sel & (log.status & int(Status.CONTACT_LOST) != 0)
    t0 = float(log.t[sel][0])
    at = float(log.t[np.argmax(lost)] - t0) if lost.any() else math.inf
    kp = float(r.kp[i])
    k0 = int(np.argmax(sel))
    speed = kp * log.C_y[sel, i, i] * np.abs(log.tau_y_d[sel, i])  # eq. 28 [m/s]
    gone = np.cumsum(speed) * float(log.t[1] - log.t[0])
    left = d - abs(float(log.y_d[k0, i] - log.y[k0, i])) - gone
    reached = np.flatnonzero(left <= speed / kp)
    pred = float(log.t[sel][reached[0]] - t0) if reached.size else None
    return judge(mt, "time to CONTACT_LOST", at, pred, "s")


FAULT_KINDS: dict[str, Callable[[RunView, Metric], Figure]] = {
    "force_deviation": force_deviation,
    "tool_deviation": tool_deviation,
    "travel_excess": travel_excess,
    "output_travel": output_travel,
    "contact_lost_time": contact_lost_time,
}
