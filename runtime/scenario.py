"""Scenarios as data: what a simulated run does to a spec's controller and what it measures.

A scenario is one YAML file (the format: ``docs/scenarios.md``; the reader:
:mod:`runtime.scenario_read`), written against the spec's own outputs as the signal table
labels them (``cyl.h``, or ``h`` where that is unique; ``posture.joint:wrist_3_joint``). It
names the spec it is written for, mode overrides, the sensing, the duration, set-point and force
profiles per output (hold, trapezoidal move, a CSV time series), pushes and spring hands at the
tool, weight switches over time, measurement faults, the environment (which of the spec's
objects are contact surfaces, their friction, the true-vs-modelled compliance scale, soft pads),
named windows, and the metrics with their windows and bounds.

This module holds the format's data model and the binding of its names to one model
(:func:`bind`: every output, joint and object a scenario names, each a located error if the
model has none); nothing here imports MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING

from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model
from itasc_spec.model.layout import rows_of
from itasc_spec.spec.schema import Spec
from runtime.profiles import Push, Series, SoftPad, SpringHand, Step, Trapezoid

if TYPE_CHECKING:
    from runtime.environment import Surface  # MuJoCo is imported only when a run needs it

EXPERIMENTS = Path(__file__).resolve().parents[1] / "specs" / "experiments"
EXAMPLE_SCENARIOS = Path(__file__).resolve().parents[1] / "specs" / "examples" / "scenarios"
SENSING = ("estimated", "true")
MEASURED = ("q", "tau_ext")  # the signal table's measured inputs, which faults corrupt
FAULT_KINDS = ("nan", "hold", "zero", "offset", "delay")
SURFACE_FAULTS = ("remove",)  # a surface taken away: a loss of contact
SOURCES = ("controller", "contact", "applied", "external")
NOWHERE = Location("<scenario>")  # where a scenario built in code says things are
STATS = ("max", "mean", "rms")
TRAVEL_KINDS = ("travel_excess", "contact_lost_time")  # metrics of an output's travel bound


@dataclass(frozen=True)
class Ref:
    """An output as a scenario names it (a label of the signal table or a unique short name),
    and where."""

    name: str
    loc: Location = NOWHERE
    key: str = ""  # where in the scenario, e.g. setpoints.cyl.h (default: the name)


@dataclass(frozen=True)
class Segment:
    """One piece of a profile: ``hold`` (a step to ``value`` at ``start``), ``move`` (a
    trapezoidal move to ``value`` in ``duration`` s from ``start``) or ``series`` (a CSV time
    series, ``times``/``values``)."""

    kind: str
    start: float
    value: float = math.nan
    duration: float = 0.0
    accel: float = 0.25
    times: tuple[float, ...] = ()
    values: tuple[float, ...] = ()
    loc: Location = NOWHERE

    @property
    def end(self) -> float:
        return self.times[-1] if self.kind == "series" else self.start + self.duration

    def piece(self, previous: float) -> Trapezoid | Step | Series:
        """The generator of :mod:`runtime.profiles`, starting from ``previous``."""
        if self.kind == "hold":
            return Step(self.start, self.value)
        if self.kind == "move":
            return Trapezoid(self.start, self.duration, previous, self.value, self.accel)
        return Series(self.times, self.values)

    @property
    def last(self) -> float:
        return self.values[-1] if self.kind == "series" else self.value


@dataclass(frozen=True)
class Profile:
    """The set-point (y_d) or force set-point (τ_y,d) of one output over time."""

    output: Ref
    segments: tuple[Segment, ...]


@dataclass(frozen=True)
class Switch:
    """At ``at`` s, output's mode weight w becomes ``weight`` (a run-time parameter)."""

    at: float
    output: Ref
    weight: float
    loc: Location = NOWHERE


@dataclass(frozen=True)
class Fault:
    """A measurement fault from ``start`` to ``stop`` s on a measured input (q or tau_ext), on
    ``joints`` (None: all): ``nan`` (the value is NaN), ``hold`` (a stale sensor: the last value
    before the fault repeats), ``zero``, ``offset`` (``value`` added: a spike), ``delay`` (the
    value of ``steps`` periods before). Or, with ``signal == "surface"``, the scenario's surface
    ``object`` taken away (``remove``: nothing touches it) from ``start`` to ``stop``: a loss
    of contact."""

    signal: str
    kind: str
    start: float
    stop: float
    joints: tuple[str, ...] | None = None
    value: tuple[float, ...] = ()
    steps: int = 0
    loc: Location = NOWHERE
    key: str = "faults"
    object: str | None = None


@dataclass(frozen=True)
class Environment:
    """What the plant puts around the robot besides its own model's world (``make_plant``)."""

    surfaces: tuple[Surface, ...] = ()  # the spec's objects the robot can touch
    pads: tuple[SoftPad, ...] = ()


@dataclass(frozen=True)
class Bound:
    """An acceptance rule for a metric: ``below``/``above`` a number (in the metric's unit),
    ``between`` two, or ``relative`` (within this fraction of the prediction)."""

    below: float | None = None
    above: float | None = None
    relative: float | None = None
    ratio: tuple[float, float] | None = None  # lo <= measured / predicted <= hi

    def met(self, measured: float, predicted: float | None) -> bool:
        if math.isnan(measured):
            return False
        ok = True
        if self.below is not None:
            ok &= measured < self.below
        if self.above is not None:
            ok &= measured > self.above
        if self.relative is not None:
            ok &= predicted is not None and abs(measured - predicted) <= self.relative * abs(
                predicted
            )
        if self.ratio is not None:
            lo, hi = self.ratio
            ok &= predicted is not None and lo * predicted <= measured <= hi * predicted
        return bool(ok)

    def text(self, unit: str) -> str:
        unit = f" {unit}" if unit else ""
        parts = []
        if self.above is not None and self.below is not None:
            parts.append(f"in ({self.above:g}, {self.below:g}){unit}")
        elif self.below is not None:
            parts.append(f"< {self.below:g}{unit}")
        elif self.above is not None:
            parts.append(f"> {self.above:g}{unit}")
        if self.relative is not None:
            parts.append(f"within {self.relative:.0%} of prediction")
        if self.ratio is not None:
            parts.append(f"{self.ratio[0]:g} to {self.ratio[1]:g} × prediction")
        return ", ".join(parts)


@dataclass(frozen=True)
class Metric:
    """One figure a run reports: its kind (:data:`runtime.metrics.KINDS`), what it is taken of,
    its window, its bound (None: reported only)."""

    kind: str
    name: str
    output: Ref | None = None
    task: str | None = None
    window: tuple[float, float] | None = None  # None: the whole run
    window_name: str | None = None
    stat: str = "max"
    unit: str | None = None
    source: str = "controller"
    bound: Bound | None = None
    target: float | None = None
    note: str = ""
    since: float | None = None
    tolerance: float | None = None
    along: bool = False
    every: float | None = None  # with along: the length [s] of the blocks measured one by one
    bits: tuple[str, ...] = ()  # status_steps: the status bits counted (names, or HOLDS)
    share: bool = False  # status_steps: the share of the window's steps [%], not their count
    loc: Location = NOWHERE
    key: str = "metrics"


@dataclass(frozen=True)
class TableRow:
    """The scenario's row of the paper's Table I (``reproduce``)."""

    experiment: int
    position: str = ""
    impedance: str = ""
    force: str = ""
    situation: str = ""


@dataclass(frozen=True)
class Scenario:
    title: str
    spec: Path
    duration: float
    name: str = "scenario"
    modes: dict[str, str] = field(default_factory=dict)  # output → mode, as written
    mode_locs: dict[str, Location] = field(default_factory=dict)  # where each is written
    sensing: str = "estimated"
    setpoints: tuple[Profile, ...] = ()
    forces: tuple[Profile, ...] = ()
    switches: tuple[Switch, ...] = ()
    pushes: tuple[Push, ...] = ()
    hands: tuple[SpringHand, ...] = ()
    faults: tuple[Fault, ...] = ()
    environment: Environment = field(default_factory=Environment)
    windows: dict[str, tuple[float, float]] = field(default_factory=dict)
    metrics: tuple[Metric, ...] = ()
    table_i: TableRow | None = None
    variants: tuple[str, ...] = ()  # sensings `reproduce` also runs
    source: str = ""
    spec_loc: Location = NOWHERE

    @property
    def number(self) -> int | None:
        return None if self.table_i is None else self.table_i.experiment

    def mode_refs(self) -> list[tuple[Ref, str]]:
        return [
            (Ref(k, self.mode_locs.get(k, self.spec_loc), f"modes.{k}"), v)
            for k, v in self.modes.items()
        ]

    def shortened(self, duration: float) -> Scenario:
        """The same scenario cut at ``duration`` s (for tests and quick looks)."""
        return replace(self, duration=min(duration, self.duration))

    def with_sensing(self, sensing: str) -> Scenario:
        return replace(self, sensing=sensing)

    def refs(self) -> Iterator[Ref]:
        """Every output the scenario names."""
        yield from (ref for ref, _ in self.mode_refs())
        yield from (p.output for p in (*self.setpoints, *self.forces))
        yield from (s.output for s in self.switches)
        yield from (m.output for m in self.metrics if m.output is not None)


def row_labels(spec: Spec) -> list[tuple[str, str]]:
    """(label, short name) of every output, in the signal table's order (``cyl.h``, ``h``)."""
    return [(f"{t.name}.{o.name}", o.name) for t in spec.tasks for o in t.outputs]


def output_index(spec: Spec, ref: Ref) -> int:
    """The row of the output ``ref`` names: its label, or its short name if no other output
    has it; a SpecError at ``ref`` naming the valid labels otherwise."""
    labels = row_labels(spec)
    for i, (label, _) in enumerate(labels):
        if ref.name == label:
            return i
    short = [i for i, (_, name) in enumerate(labels) if name == ref.name]
    if len(short) == 1:
        return short[0]
    valid = ", ".join(label for label, _ in labels)
    key = ref.key or ref.name
    if short:
        raise SpecError(ref.loc, key, f"'{ref.name}' names outputs of several tasks", valid)
    raise SpecError(ref.loc, key, f"'{ref.name}' names no output of spec '{spec.name}'", valid)


def bind(scenario: Scenario, spec: Spec) -> None:
    """Every name the scenario uses exists in ``spec`` (outputs, joints, objects, tasks), else
    the located SpecError of the first that does not; the spec's mode overrides are checked
    separately by the spec's loader."""
    for ref in scenario.refs():
        output_index(spec, ref)
    for what, refs in (
        ("modes", [ref for ref, _ in scenario.mode_refs()]),
        ("setpoints", [p.output for p in scenario.setpoints]),
        ("forces", [p.output for p in scenario.forces]),
    ):
        seen: dict[int, str] = {}
        for ref in refs:
            i = output_index(spec, ref)
            if i in seen:
                raise SpecError(
                    ref.loc,
                    f"{what}.{ref.name}",
                    f"the same output as '{seen[i]}'",
                    "each output once",
                )
            seen[i] = ref.name
    linear = [r.linear for r in rows_of(spec)]
    for m in scenario.metrics:
        if m.output is None or m.unit is None:
            continue
        ok = ("m", "mm") if linear[output_index(spec, m.output)] else ("rad", "deg")
        if m.unit not in ok:
            raise SpecError(
                m.loc,
                f"{m.key}.unit",
                f"'{m.unit}' is not a unit of {m.output.name}",
                ", ".join(ok),
            )
    joints = [j.name for j in spec.robot.joints]
    from runtime.plant_build import own_surfaces  # the plant's own model's, by name

    surfaces = [s.object for s in scenario.environment.surfaces]
    surfaces += [name for name in own_surfaces(spec) if name not in surfaces]
    for fault in scenario.faults:
        if fault.signal == "surface":
            if fault.object not in surfaces:
                raise SpecError(
                    fault.loc,
                    f"{fault.key}.surface",
                    f"'{fault.object}' is not a surface of this scenario",
                    ", ".join(surfaces) or "(environment.surfaces is empty)",
                )
            continue
        for j in fault.joints or ():
            if j not in joints:
                raise SpecError(
                    fault.loc,
                    f"{fault.key}.joints",
                    f"'{j}' is not a joint of the robot chain",
                    ", ".join(joints),
                )
        if fault.value and len(fault.value) not in (1, len(fault.joints or joints)):
            n = len(fault.joints or joints)
            raise SpecError(
                fault.loc,
                f"{fault.key}.value",
                f"{len(fault.value)} numbers for {n} joints",
                f"one number, or {n}",
            )
    objects = [o.name for o in spec.objects]
    for s in scenario.environment.surfaces:
        if s.object not in objects:
            raise SpecError(
                s.locs.get("object", s.loc),
                f"{s.key}.object",
                f"'{s.object}' is no object of spec '{spec.name}'",
                ", ".join(objects) or "(the spec has no objects)",
            )
    for m in scenario.metrics:
        if m.kind in TRAVEL_KINDS and m.output is not None:
            row = rows_of(spec)[output_index(spec, m.output)]
            if row.travel is None:
                raise SpecError(
                    m.loc,
                    f"{m.key}.output",
                    f"{m.output.name} has no travel bound in spec '{spec.name}'",
                    "an output with travel: (a force search distance, docs/spec.md)",
                )
    tasks = [t.name for t in spec.loop_tasks]
    for m in scenario.metrics:
        if m.task is not None and m.task not in tasks:
            raise SpecError(
                m.loc,
                f"{m.key}.task",
                f"'{m.task}' is no task of spec '{spec.name}' with a VKC",
                ", ".join(tasks),
            )


def check_spec_matches(scenario: Scenario, spec_name: str, spec_path: Path) -> None:
    """A scenario is written for one spec (its ``spec:``, compared by the spec's ``name``): run
    on a spec of another name, a located error at the scenario's ``spec`` key."""
    from itasc_spec.spec.yaml_source import read_yaml

    root, _ = read_yaml(scenario.spec)
    own = root.value.get("name") if isinstance(root.value, dict) else None
    own_name = getattr(own, "value", None)
    if own_name != spec_name:
        raise SpecError(
            scenario.spec_loc,
            "spec",
            f"this scenario is written for spec '{own_name}' ({scenario.spec}), not for "
            f"'{spec_name}' ({spec_path})",
            f"a scenario whose spec: names a spec called '{spec_name}'",
        )


def model_for(
    scenario: Scenario,
    spec: Path | None = None,
    modes: dict[str, str] | None = None,
    limits: bool | None = None,
) -> Model:
    """The model a scenario runs on: ``spec`` (default: the scenario's own) with the scenario's
    mode overrides, then ``modes`` (the command line's, which win), every name checked first;
    ``limits`` overrides the spec's ``solver.limits`` (False: eq. 8 without the joint limits)."""
    import itasc_spec
    from itasc_spec.spec import load_spec

    path = scenario.spec if spec is None else Path(spec)
    plain = load_spec(path)
    if spec is not None:
        check_spec_matches(scenario, plain.name, path)
    bind(scenario, plain)
    _check_modes(scenario)
    overrides = _full_labels(scenario.mode_refs(), plain)
    given = [
        (Ref(k, Location("<command line>"), f"--mode {k}"), v) for k, v in (modes or {}).items()
    ]
    overrides.update(_full_labels(given, plain))
    return itasc_spec.load(path, overrides, limits=limits)


def _full_labels(refs: list[tuple[Ref, str]], spec: Spec) -> dict[str, str]:
    labels = row_labels(spec)
    return {labels[output_index(spec, ref)][0]: mode for ref, mode in refs}


def _check_modes(scenario: Scenario) -> None:
    from itasc_spec.spec.modes import MODES, parse_mode

    for ref, mode in scenario.mode_refs():
        try:
            _, weight = parse_mode(mode)
            if weight is not None and not 0.0 < weight < 1.0:
                raise ValueError(f"impedance needs 0 < w < 1, got {weight:g}")
        except ValueError as exc:
            raise SpecError(
                ref.loc,
                f"modes.{ref.name}",
                str(exc).split("; valid")[0],
                f"{MODES}, impedance:W with 0 < W < 1",
            ) from None


def scenario_path(number: int) -> Path:
    """Table I's experiment ``number``: ``specs/experiments/expN.yaml``."""
    return EXPERIMENTS / f"exp{number}.yaml"


def load_scenario(path: str | Path) -> Scenario:
    """The scenario of the file ``path`` (:func:`runtime.scenario_read.load_scenario`)."""
    from runtime.scenario_read import load_scenario as read

    return read(path)
