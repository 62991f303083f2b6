"""Reading a scenario file (the format: ``docs/scenarios.md``) into a :class:`Scenario`.

Every mistake is one located :class:`~itasc_spec.errors.SpecError` (``file:line:col: key: what
is wrong; valid: ...``), as for specs: the YAML is read by the spec's located reader, every time
is checked against the duration, every window against the run, every CSV against its columns.
The names of outputs, joints and objects are checked against a spec by
:func:`runtime.scenario.bind`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from itasc_spec.errors import SpecError
from itasc_spec.spec.reader import (
    Mapping,
    as_float,
    as_int,
    as_list,
    as_str,
    as_vector,
    type_name,
)
from itasc_spec.spec.yaml_source import Node, read_yaml
from runtime.profiles import Push, SoftPad, SpringHand
from runtime.scenario import (
    FAULT_KINDS,
    MEASURED,
    SENSING,
    SURFACE_FAULTS,
    Environment,
    Fault,
    Profile,
    Ref,
    Scenario,
    Segment,
    Switch,
    TableRow,
)
from runtime.scenario_csv import read_series
from runtime.scenario_metrics import read_metric

if TYPE_CHECKING:
    from runtime.environment import Surface

MAX_DURATION = 300.0  # [s]: 300,000 steps at 1 kHz; the log holds every step in memory
TOP_KEYS = (
    "title",
    "spec",
    "table_i",
    "modes",
    "sensing",
    "duration",
    "setpoints",
    "forces",
    "switches",
    "pushes",
    "hands",
    "faults",
    "environment",
    "windows",
    "metrics",
    "variants",
)


def load_scenario(path: str | Path) -> Scenario:
    """The scenario of the file ``path``; a located SpecError for anything wrong in it."""
    path = Path(path)
    root, _ = read_yaml(path)
    if not isinstance(root.value, dict):
        raise SpecError(
            root.loc,
            "scenario",
            f"expected a mapping, got {type_name(root.value)}",
            "a YAML mapping with title, spec, duration, ...",
        )
    if "experiment" in root.value:  # the format before issue 13, read during the transition
        from runtime.scenario_legacy import load_legacy

        return load_legacy(path, root)
    return _Reader(path, root).scenario()


class _Reader:
    def __init__(self, path: Path, root: Node) -> None:
        self.path = path
        self.m = Mapping(root, "", TOP_KEYS)
        self.duration = math.inf

    # ---- top level
    def scenario(self) -> Scenario:
        m, path = self.m, self.path
        spec_node = m.require("spec", "a path to the task spec, relative to this file")
        spec = (path.parent / as_str(spec_node, "spec")).resolve()
        if not spec.is_file():
            raise SpecError(
                spec_node.loc,
                "spec",
                f"no such file {spec}",
                "a path to the task spec, relative to this file",
            )
        d_node = m.require("duration", f"seconds, 0 < duration <= {MAX_DURATION:g} s")
        self.duration = as_float(d_node, "duration")
        if not 0.0 < self.duration <= MAX_DURATION:
            raise SpecError(
                d_node.loc,
                "duration",
                f"{self.duration:g} s is out of range (the log holds every step)",
                f"0 < duration <= {MAX_DURATION:g} s",
            )
        title = path.stem if (t := m.get("title")) is None else as_str(t, "title")
        windows = self._windows()
        return Scenario(
            title=title,
            spec=spec,
            duration=self.duration,
            name=path.stem,
            modes={ref.name: mode for ref, mode in self._modes()},
            mode_locs={ref.name: ref.loc for ref, _ in self._modes()},
            sensing=self._sensing(m.get("sensing"), "sensing"),
            setpoints=self._profiles("setpoints"),
            forces=self._profiles("forces"),
            switches=tuple(self._switch(n, k) for n, k in self._items("switches")),
            pushes=tuple(self._push(n, k) for n, k in self._items("pushes")),
            hands=tuple(self._hand(n, k) for n, k in self._items("hands")),
            faults=tuple(self._fault(n, k) for n, k in self._items("faults")),
            environment=self._environment(),
            windows=windows,
            metrics=tuple(read_metric(self, n, k, windows) for n, k in self._items("metrics")),
            table_i=self._table_i(),
            variants=tuple(self._sensing(n, k) for n, k in self._items("variants")),
            source=str(path),
            spec_loc=spec_node.loc,
        )

    def _items(self, key: str, m: Mapping | None = None) -> list[tuple[Node, str]]:
        node = (m or self.m).get(key)
        if node is None:
            return []
        full = (m or self.m).sub(key)
        return [(n, f"{full}[{i}]") for i, n in enumerate(as_list(node, full, "a list"))]

    def _mapping(self, key: str) -> dict[str, Node]:
        node = self.m.get(key)
        if node is None:
            return {}
        if not isinstance(node.value, dict):
            raise SpecError(
                node.loc,
                key,
                f"expected a mapping, got {type_name(node.value)}",
                "OUTPUT: ... per output",
            )
        return dict(node.value)

    def ref(self, node: Node, key: str) -> Ref:
        return Ref(as_str(node, key, "an output of the spec"), node.loc, key)

    def _key_ref(self, top: str, name: str) -> Ref:
        node = self.m.get(top)
        assert node is not None
        return Ref(name, node.key_locs.get(name, node.loc), f"{top}.{name}")

    # ---- times
    def time(self, m: Mapping, name: str, key: str, default: float | None = None) -> float:
        node = m.get(name)
        if node is None:
            if default is not None:
                return default
            node = m.require(name, "a time [s]")
        t = as_float(node, f"{key}.{name}", "a time [s]")
        if not 0.0 <= t <= self.duration:
            raise SpecError(
                node.loc,
                f"{key}.{name}",
                f"{t:g} s is outside the run",
                f"0 to the duration, {self.duration:g} s",
            )
        return t

    def span(self, m: Mapping, name: str, key: str, start: float, positive: bool = True) -> float:
        node = m.require(name, "seconds")
        d = as_float(node, f"{key}.{name}", "seconds")
        if d < 0.0 or (positive and d == 0.0):
            raise SpecError(
                node.loc,
                f"{key}.{name}",
                f"{d:g} s is out of range",
                "a positive number of seconds" if positive else ">= 0 s",
            )
        if start + d > self.duration + 1e-12:
            raise SpecError(
                node.loc,
                f"{key}.{name}",
                f"ends at {start + d:g} s, after the run ({self.duration:g} s)",
                f"at most {self.duration - start:g} s from {start:g} s",
            )
        return d

    def window(self, node: Node, key: str) -> tuple[float, float]:
        a, b = as_vector(node, key, 2, "[start, end] in s")
        if not 0.0 <= a < b <= self.duration:
            raise SpecError(
                node.loc,
                key,
                f"[{a:g}, {b:g}] is not a window of the run",
                f"0 <= start < end <= {self.duration:g} s (the duration)",
            )
        return a, b

    def _windows(self) -> dict[str, tuple[float, float]]:
        return {
            name: self.window(n, f"windows.{name}") for name, n in self._mapping("windows").items()
        }

    # ---- what the run does
    def _sensing(self, node: Node | None, key: str) -> str:
        if node is None:
            return "estimated"
        if node.value is True:  # YAML reads an unquoted true as a boolean
            return "true"
        text = as_str(node, key, ", ".join(SENSING))
        if text not in SENSING:
            raise SpecError(node.loc, key, f"unknown sensing '{text}'", ", ".join(SENSING))
        return text

    def _modes(self) -> tuple[tuple[Ref, str], ...]:
        return tuple(
            (
                self._key_ref("modes", name),
                as_str(n, f"modes.{name}", "position, force, impedance:W"),
            )
            for name, n in self._mapping("modes").items()
        )

    def _profiles(self, top: str) -> tuple[Profile, ...]:
        out = []
        for name, node in self._mapping(top).items():
            key = f"{top}.{name}"
            items = as_list(node, key, "a list of pieces: hold, move or csv")
            segments: list[Segment] = []
            for i, item in enumerate(items):
                seg = self._segment(item, f"{key}[{i}]", name)
                if segments and seg.start < segments[-1].end - 1e-12:
                    raise SpecError(
                        item.loc,
                        f"{key}[{i}]",
                        f"starts at {seg.start:g} s, before the previous piece "
                        f"ends ({segments[-1].end:g} s)",
                        "pieces in time order, each after the previous one",
                    )
                segments.append(seg)
            out.append(Profile(self._key_ref(top, name), tuple(segments)))
        return tuple(out)

    def _segment(self, node: Node, key: str, output: str) -> Segment:
        m = Mapping(
            node, key, ("hold", "at", "move", "start", "duration", "accel", "csv", "column", "time")
        )
        kinds = [k for k in ("hold", "move", "csv") if m.has(k)]
        if len(kinds) != 1:
            raise SpecError(
                node.loc,
                key,
                f"expected one of hold, move, csv, got {', '.join(kinds) or 'none'}",
                "{hold: V, at: T}, {move: V, start: T, duration: D} or {csv: FILE}",
            )
        kind = kinds[0]
        allowed = {
            "hold": ("hold", "at"),
            "move": ("move", "start", "duration", "accel"),
            "csv": ("csv", "column", "time"),
        }[kind]
        for other in m.node.value:
            if other not in allowed:
                raise SpecError(
                    m.key_loc(other), f"{key}.{other}", f"not a key of a {kind}", ", ".join(allowed)
                )
        if kind == "hold":
            value = as_float(m.require("hold", "a value"), f"{key}.hold")
            return Segment("hold", self.time(m, "at", key, 0.0), value, loc=node.loc)
        if kind == "move":
            start = self.time(m, "start", key)
            duration = self.span(m, "duration", key, start)
            accel = 0.25
            if (a := m.get("accel")) is not None:
                accel = as_float(a, f"{key}.accel", "0 < accel <= 0.5")
                if not 0.0 < accel <= 0.5:
                    raise SpecError(
                        a.loc,
                        f"{key}.accel",
                        f"{accel:g} is out of range",
                        "the fraction of the move spent accelerating, 0 < accel <= 0.5",
                    )
            value = as_float(m.require("move", "a value"), f"{key}.move")
            return Segment("move", start, value, duration, accel, loc=node.loc)
        file_node = m.require("csv", "a CSV file, relative to this scenario")
        file = self.path.parent / as_str(file_node, f"{key}.csv")
        column = output if (c := m.get("column")) is None else as_str(c, f"{key}.column")
        time = "t" if (c := m.get("time")) is None else as_str(c, f"{key}.time")
        times, values = read_series(file, file_node.loc, column, time, self.duration)
        return Segment("series", times[0], times=times, values=values, loc=node.loc)

    def _switch(self, node: Node, key: str) -> Switch:
        m = Mapping(node, key, ("at", "output", "weight", "mode"))
        at = self.time(m, "at", key)
        ref = self.ref(m.require("output", "an output of the spec"), f"{key}.output")
        if m.has("weight") == m.has("mode"):
            raise SpecError(
                node.loc,
                key,
                "expected one of weight, mode",
                "weight: w in [0, 1], or mode: position, force, impedance:W",
            )
        if (w := m.get("weight")) is not None:
            weight = as_float(w, f"{key}.weight", "w in [0, 1]")
            where = w.loc
        else:
            from itasc_spec.spec.modes import parse_mode

            mode_node = m.require("mode", "position, force, impedance:W")
            where = mode_node.loc
            try:
                mode, given = parse_mode(as_str(mode_node, f"{key}.mode"))
            except ValueError as exc:
                raise SpecError(
                    where,
                    f"{key}.mode",
                    str(exc).split("; valid")[0],
                    "position, force, impedance:W",
                ) from None
            weight = {"position": 0.0, "force": 1.0}.get(mode.value, math.nan)
            if mode.value == "impedance":
                if given is None:
                    raise SpecError(
                        where,
                        f"{key}.mode",
                        "an impedance switch needs its w",
                        "impedance:W with 0 < W < 1",
                    )
                weight = given
        if not 0.0 <= weight <= 1.0:
            raise SpecError(where, key, f"w = {weight:g} is outside [0, 1]", "w in [0, 1]")
        return Switch(at, ref, weight, node.loc)

    def _push(self, node: Node, key: str) -> Push:
        m = Mapping(node, key, ("start", "ramp", "hold", "release", "force"))
        f = as_vector(m.require("force", "[fx, fy, fz] in N, world"), f"{key}.force", 3)
        start = self.time(m, "start", key)
        ramp = self.span(m, "ramp", key, start, positive=False)
        hold = self.span(m, "hold", key, start + ramp, positive=False)
        release = self.span(m, "release", key, start + ramp + hold, positive=False)
        return Push(start, ramp, hold, release, (f[0], f[1], f[2]))

    def _hand(self, node: Node, key: str) -> SpringHand:
        m = Mapping(node, key, ("start", "stop", "velocity", "stiffness", "damping"))
        start, stop = self.interval(m, key)
        v = as_vector(m.require("velocity", "[vx, vy, vz] m/s"), f"{key}.velocity", 3)
        return SpringHand(
            start,
            stop,
            (v[0], v[1], v[2]),
            self.positive(m, "stiffness", key, "N/m"),
            self.positive(m, "damping", key, "N·s/m", zero=True),
        )

    def interval(self, m: Mapping, key: str) -> tuple[float, float]:
        """``start`` and ``stop`` of ``m`` [s], the stop after the start."""
        start, stop = self.time(m, "start", key), self.time(m, "stop", key)
        if stop <= start:
            raise SpecError(
                m.key_loc("stop"),
                f"{key}.stop",
                f"{stop:g} s is not after the start ({start:g} s)",
                "stop > start",
            )
        return start, stop

    def positive(self, m: Mapping, name: str, key: str, unit: str, zero: bool = False) -> float:
        node = m.require(name, unit)
        value = as_float(node, f"{key}.{name}", unit)
        if value < 0.0 or (value == 0.0 and not zero):
            raise SpecError(
                node.loc,
                f"{key}.{name}",
                f"{value:g} is out of range",
                f"{'>= 0' if zero else 'a positive number'} [{unit}]",
            )
        return value

    def _fault(self, node: Node, key: str) -> Fault:
        if isinstance(node.value, dict) and "surface" in node.value:
            return self._surface_fault(node, key)
        m = Mapping(node, key, ("signal", "kind", "start", "stop", "joints", "value", "steps"))
        signal = as_str(m.require("signal", ", ".join(MEASURED)), f"{key}.signal")
        if signal not in MEASURED:
            raise SpecError(
                m.key_loc("signal"),
                f"{key}.signal",
                f"'{signal}' is not a measured input",
                ", ".join(MEASURED),
            )
        kind = _kind(m, key, FAULT_KINDS, "fault")
        start, stop = self.interval(m, key)
        joints = None
        if (j := m.get("joints")) is not None:
            joints = tuple(
                as_str(x, f"{key}.joints[{i}]", "a joint name")
                for i, x in enumerate(as_list(j, f"{key}.joints", "a list of joint names"))
            )
        value: tuple[float, ...] = ()
        if kind == "offset":
            v = m.require("value", "the offset: one number, or one per joint")
            items = v.value if isinstance(v.value, list) else [v]
            value = tuple(as_float(x, f"{key}.value") for x in items)
        elif m.has("value"):
            raise SpecError(
                m.key_loc("value"),
                f"{key}.value",
                f"a {kind} fault takes no value",
                "value only with kind: offset",
            )
        steps = 0
        if kind == "delay":
            steps = _steps(
                m.require("steps", "control periods, 1 to 1000"), f"{key}.steps", 1, 1000
            )
        elif m.has("steps"):
            raise SpecError(
                m.key_loc("steps"),
                f"{key}.steps",
                f"a {kind} fault takes no steps",
                "steps only with kind: delay",
            )
        return Fault(signal, kind, start, stop, joints, value, steps, node.loc, key)

    def _surface_fault(self, node: Node, key: str) -> Fault:
        """``{surface: OBJECT, kind: remove, start, stop}``: a loss of contact."""
        m = Mapping(node, key, ("surface", "kind", "start", "stop"))
        obj = as_str(m.require("surface", "a surface of the environment"), f"{key}.surface")
        kind = _kind(m, key, SURFACE_FAULTS, "surface fault")
        start, stop = self.interval(m, key)
        return Fault("surface", kind, start, stop, loc=node.loc, key=key, object=obj)

    def _environment(self) -> Environment:
        node = self.m.get("environment")
        if node is None:
            return Environment()
        m = Mapping(node, "environment", ("surfaces", "pads"))
        surfaces = [self._surface(n, key) for n, key in self._items("surfaces", m)]
        pads = []
        for n, key in self._items("pads", m):
            pm = Mapping(n, key, ("z", "stiffness", "damping"))
            z = as_float(pm.require("z", "height of the surface [m]"), f"{key}.z")
            pads.append(
                SoftPad(
                    z,
                    self.positive(pm, "stiffness", key, "N/m"),
                    self.positive(pm, "damping", key, "N·s/m", zero=True),
                )
            )
        return Environment(tuple(surfaces), tuple(pads))

    def _surface(self, node: Node, key: str) -> Surface:
        """``OBJECT`` or ``{object, shape, size, offset, friction, compliance_scale}``
        (:func:`runtime.environment.read_surface`); what it means against the spec is checked
        by the plant's builder, located at the key that was written."""
        from runtime.environment import Surface, read_surface

        if isinstance(node.value, str):
            return Surface(as_str(node, key), loc=node.loc, key=key)
        return read_surface(node, key)

    def _table_i(self) -> TableRow | None:
        node = self.m.get("table_i")
        if node is None:
            return None
        m = Mapping(node, "table_i", ("experiment", "position", "impedance", "force", "situation"))
        number = as_int(
            m.require("experiment", "its number in Table I"), "table_i.experiment", 1, 99
        )
        text = {
            k: "" if (n := m.get(k)) is None else as_str(n, f"table_i.{k}")
            for k in ("position", "impedance", "force", "situation")
        }
        return TableRow(number, **text)

    # ---- what the run measures


def _kind(m: Mapping, key: str, kinds: Sequence[str], what: str) -> str:
    """The required ``kind`` of ``m``, one of ``kinds``; otherwise "unknown WHAT 'text'"."""
    node = m.require("kind", ", ".join(kinds))
    kind = as_str(node, f"{key}.kind")
    if kind not in kinds:
        raise SpecError(node.loc, f"{key}.kind", f"unknown {what} '{kind}'", ", ".join(kinds))
    return kind


def _steps(node: Node, key: str, lo: int, hi: int) -> int:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int):
        raise SpecError(
            node.loc, key, f"expected an integer, got {type_name(value)}", f"{lo} to {hi}"
        )
    if not lo <= value <= hi:
        raise SpecError(node.loc, key, f"{value} is out of range", f"{lo} to {hi}")
    return value
