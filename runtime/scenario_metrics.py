"""Reading a scenario's ``metrics`` (kinds, windows, bounds; :mod:`runtime.metrics` measures
them). Every mistake is one located :class:`~itasc_spec.errors.SpecError`."""

from __future__ import annotations

import math
from typing import Protocol

from itasc_spec.errors import SpecError
from itasc_spec.model.status import Status
from itasc_spec.spec.reader import Mapping, as_float, as_str, as_vector, type_name
from itasc_spec.spec.yaml_source import Node
from runtime.scenario import SOURCES, STATS, Bound, Metric, Ref

_COMMON = ("kind", "name", "window", "bound", "note")
# per metric kind: the keys it takes besides _COMMON, and those it needs
METRIC_KEYS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "error": (("output", "stat", "unit", "target"), ("output",)),
    "tool_error": (("task", "stat", "unit", "target"), ()),
    "force": (("output", "source", "stat", "target"), ("output",)),
    "force_error": (("output", "source", "stat", "target"), ("output",)),
    "static_displacement": (("output",), ("output", "window")),
    "stiffness": (("output", "along", "every"), ("output", "window")),
    "damper_velocity": (("output",), ("output", "window")),
    "time_constant": (("output",), ("output", "window")),
    "time_lag": (("output",), ("output", "window")),
    "settling_time": (("output", "source", "since", "tolerance"), ("output", "tolerance")),
    "tool_motion": (("unit", "target"), ()),
    "joint_rate": ((), ()),
    "joint_margin": ((), ()),
    "joint_acceleration": ((), ()),
    "held_steps": ((), ()),
    "status_steps": (("bits", "share"), ("bits",)),
    "error_direction": (("task",), ("window",)),
    "force_deviation": (("output", "source"), ("output",)),
    "tool_deviation": (("unit",), ()),
    "travel_excess": (("output", "unit"), ("output",)),
    "output_travel": (("output", "unit"), ("output", "window")),
    "contact_lost_time": (("output",), ("output", "window")),
}
METRIC_SOURCES = {  # the sources each force metric can take its force from
    "force": SOURCES,
    "force_error": ("controller", "contact"),
    "settling_time": ("controller", "contact"),
    "force_deviation": ("controller", "contact"),
}
UNITS = {"m": 1.0, "mm": 1e3, "rad": 1.0, "deg": 180.0 / math.pi}
STATUS_NAMES = (*(b.name for b in Status if b and b.name), "HOLDS")  # status_steps' bits


class Reader(Protocol):
    """What a metric needs from the scenario's reader: times and windows checked against the
    run's duration."""

    def window(self, node: Node, key: str) -> tuple[float, float]: ...

    def time(self, m: Mapping, name: str, key: str, default: float | None = None) -> float: ...

    def positive(self, m: Mapping, name: str, key: str, unit: str, zero: bool = False) -> float: ...

    def ref(self, node: Node, key: str) -> Ref: ...


def read_metric(r: Reader, node: Node, key: str, windows: dict[str, tuple[float, float]]) -> Metric:
    head = Mapping(node, key, (*_COMMON, *{k for ks, _ in METRIC_KEYS.values() for k in ks}))
    kind_node = head.require("kind", ", ".join(METRIC_KEYS))
    kind = as_str(kind_node, f"{key}.kind")
    if kind not in METRIC_KEYS:
        raise SpecError(
            kind_node.loc, f"{key}.kind", f"unknown metric '{kind}'", ", ".join(METRIC_KEYS)
        )
    own, needed = METRIC_KEYS[kind]
    m = Mapping(node, key, (*_COMMON, *own))
    for name in needed:
        article = "an" if kind[0] in "aeiou" else "a"
        m.require(name, f"{article} {kind} metric needs {name}")
    window, window_name = None, None
    if (w := m.get("window")) is not None:
        if isinstance(w.value, str):
            window_name = w.value
            if window_name not in windows:
                raise SpecError(
                    w.loc,
                    f"{key}.window",
                    f"no window '{window_name}'",
                    ", ".join(windows) or "[start, end] in s (no windows named)",
                )
            window = windows[window_name]
        else:
            window = r.window(w, f"{key}.window")
    output = None if (o := m.get("output")) is None else r.ref(o, f"{key}.output")
    stat = "max"
    if (s := m.get("stat")) is not None:
        stat = as_str(s, f"{key}.stat")
        if stat not in STATS:
            raise SpecError(s.loc, f"{key}.stat", f"unknown statistic '{stat}'", ", ".join(STATS))
    source = "controller"
    if (s := m.get("source")) is not None:
        source = as_str(s, f"{key}.source")
        valid = METRIC_SOURCES[kind]
        if source not in valid:
            raise SpecError(s.loc, f"{key}.source", f"unknown source '{source}'", ", ".join(valid))
    unit = None
    if (u := m.get("unit")) is not None:
        unit = as_str(u, f"{key}.unit")
        if unit not in UNITS:
            raise SpecError(u.loc, f"{key}.unit", f"unknown unit '{unit}'", ", ".join(UNITS))
    along = _flag(m, "along", key, "true: at every sample of the window")
    share = _flag(m, "share", key, "true: the share of the window's steps, in %")
    since = None if (s := m.get("since")) is None else r.time(m, "since", key)
    if since is not None and window is not None and not window[0] <= since < window[1]:
        raise SpecError(
            m.key_loc("since"),
            f"{key}.since",
            f"{since:g} s is outside the window {list(window)}",
            "a time inside the window",
        )
    every = None
    if m.has("every"):
        every = r.positive(m, "every", key, "s, the length of the blocks along the window")
        if not along:
            raise SpecError(
                m.key_loc("every"),
                f"{key}.every",
                "blocks without along: true",
                "along: true, every: seconds",
            )
    tolerance = None
    if m.has("tolerance"):
        tolerance = r.positive(m, "tolerance", key, "the metric's unit")
    return Metric(
        kind=kind,
        name="" if (n := m.get("name")) is None else as_str(n, f"{key}.name"),
        output=output,
        task=None if (t := m.get("task")) is None else as_str(t, f"{key}.task"),
        window=window,
        window_name=window_name,
        stat=stat,
        unit=unit,
        source=source,
        bound=None if (b := m.get("bound")) is None else _bound(b, f"{key}.bound"),
        target=None if (t := m.get("target")) is None else as_float(t, f"{key}.target"),
        note="" if (n := m.get("note")) is None else as_str(n, f"{key}.note"),
        since=since,
        tolerance=tolerance,
        along=along,
        every=every,
        bits=() if (b := m.get("bits")) is None else _bits(b, f"{key}.bits"),
        share=share,
        loc=node.loc,
        key=key,
    )


def _flag(m: Mapping, name: str, key: str, valid: str) -> bool:
    if (a := m.get(name)) is None:
        return False
    if not isinstance(a.value, bool):
        raise SpecError(
            a.loc, f"{key}.{name}", f"expected true or false, got {type_name(a.value)}", valid
        )
    return a.value


def _bits(node: Node, key: str) -> tuple[str, ...]:
    """Status bit names (``TASK_SCALED``, ``SATURATED``, ..., or ``HOLDS``: any hold bit)."""
    items = node.value if isinstance(node.value, list) else [node]
    if not items:
        raise SpecError(node.loc, key, "no status bit given", ", ".join(STATUS_NAMES))
    names = []
    for k, item in enumerate(items):
        where = f"{key}[{k}]" if isinstance(node.value, list) else key
        name = as_str(item, where)
        if name not in STATUS_NAMES:
            raise SpecError(
                item.loc, where, f"unknown status bit '{name}'", ", ".join(STATUS_NAMES)
            )
        names.append(name)
    return tuple(names)


def _bound(node: Node, key: str) -> Bound:
    m = Mapping(node, key, ("below", "above", "relative", "ratio"))
    values = {
        k: as_float(n, f"{key}.{k}")
        for k in ("below", "above", "relative")
        if (n := m.get(k)) is not None
    }
    ratio = None
    if (r := m.get("ratio")) is not None:
        lo, hi = as_vector(r, f"{key}.ratio", 2)
        if not 0.0 <= lo <= hi:
            raise SpecError(
                r.loc, f"{key}.ratio", f"[{lo:g}, {hi:g}]", "[lo, hi] with 0 <= lo <= hi"
            )
        ratio = (lo, hi)
    if not values and ratio is None:
        raise SpecError(
            node.loc,
            key,
            "no bound given",
            "below: X, above: X (in the metric's unit), relative: fraction, ratio: [lo, hi]",
        )
    if values.get("relative", 1.0) <= 0.0:
        raise SpecError(
            m.key_loc("relative"),
            f"{key}.relative",
            f"{values['relative']:g} is out of range",
            "a positive fraction of the prediction, e.g. 0.1",
        )
    if "below" in values and "above" in values and values["above"] >= values["below"]:
        raise SpecError(
            node.loc,
            key,
            f"above {values['above']:g} and below {values['below']:g} leave nothing",
            "above < below",
        )
    return Bound(**values, ratio=ratio)
