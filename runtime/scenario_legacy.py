"""The scenario format before issue 13 (``experiment: N``, ``moves``, ``initial_force``,
``switches`` with ``t``, ``pads``), read into today's :class:`Scenario` while files in it
remain (branches that add experiments in the old format). It has no metrics: such a run
reports the limit margins only. New files use the format of :mod:`runtime.scenario_read`."""

from __future__ import annotations

from pathlib import Path

from itasc_spec.errors import SpecError
from itasc_spec.spec.reader import Mapping, as_float, as_int, as_list, as_str, as_vector
from itasc_spec.spec.yaml_source import Node
from runtime.profiles import Push, SoftPad, SpringHand
from runtime.scenario import (
    SENSING,
    Environment,
    Profile,
    Ref,
    Scenario,
    Segment,
    Switch,
    TableRow,
)

LEGACY_KEYS = (
    "experiment",
    "title",
    "spec",
    "modes",
    "sensing",
    "duration",
    "moves",
    "initial_force",
    "switches",
    "pushes",
    "hands",
    "pads",
    "windows",
)


def load_legacy(path: Path, root: Node) -> Scenario:
    m = Mapping(root, "", LEGACY_KEYS)
    number = as_int(m.require("experiment", "an experiment number"), "experiment", 1, 99)
    spec_node = m.require("spec", "a path to a task spec, relative to this file")
    spec = (path.parent / as_str(spec_node, "spec")).resolve()
    if not spec.is_file():
        raise SpecError(spec_node.loc, "spec", f"no such file {spec}", "a path to a task spec")
    duration = as_float(m.require("duration", "seconds"), "duration")
    sensing = "estimated"
    if (node := m.get("sensing")) is not None:
        sensing = as_str(node, "sensing")
        if sensing not in SENSING:
            raise SpecError(node.loc, "sensing", f"unknown sensing '{sensing}'", ", ".join(SENSING))
    modes = tuple(
        (Ref(k, node.key_locs[k]), as_str(v, f"modes.{k}"))
        for node in [m.get("modes")]
        if node is not None
        for k, v in _dict(node, "modes").items()
    )
    forces: dict[str, list[Segment]] = {}
    if (node := m.get("initial_force")) is not None:
        for k, v in _dict(node, "initial_force").items():
            forces[k] = [Segment("hold", 0.0, as_float(v, f"initial_force.{k}"), loc=v.loc)]
    positions: dict[str, list[Segment]] = {}
    moves = [(n, f"moves[{i}]") for i, n in enumerate(_items(m, "moves"))]
    for n, key in sorted(moves, key=lambda x: _start(x[0], x[1])):
        mm = Mapping(n, key, ("output", "kind", "start", "duration", "to"))
        kind = as_str(mm.require("kind", "position, force"), f"{key}.kind")
        if kind not in ("position", "force"):
            raise SpecError(n.loc, f"{key}.kind", f"unknown kind '{kind}'", "position, force")
        output = as_str(mm.require("output", "an output name"), f"{key}.output")
        seg = Segment(
            "move",
            _start(n, key),
            as_float(mm.require("to", "a value"), f"{key}.to"),
            as_float(mm.require("duration", "s"), f"{key}.duration"),
            loc=n.loc,
        )
        (positions if kind == "position" else forces).setdefault(output, []).append(seg)
    switches = []
    for n, key in ((n, f"switches[{i}]") for i, n in enumerate(_items(m, "switches"))):
        sm = Mapping(n, key, ("t", "output", "weight"))
        out = sm.require("output", "an output name")
        switches.append(
            Switch(
                as_float(sm.require("t", "s"), f"{key}.t"),
                Ref(as_str(out, f"{key}.output"), out.loc),
                as_float(sm.require("weight", "w"), f"{key}.weight"),
                n.loc,
            )
        )
    pushes = []
    for n, key in ((n, f"pushes[{i}]") for i, n in enumerate(_items(m, "pushes"))):
        pm = Mapping(n, key, ("start", "ramp", "hold", "release", "force"))
        f = as_vector(pm.require("force", "[fx, fy, fz]"), f"{key}.force", 3)
        start, ramp, hold, release = (
            as_float(pm.require(k, "s"), f"{key}.{k}") for k in ("start", "ramp", "hold", "release")
        )
        pushes.append(Push(start, ramp, hold, release, (f[0], f[1], f[2])))
    hands = []
    for n, key in ((n, f"hands[{i}]") for i, n in enumerate(_items(m, "hands"))):
        hm = Mapping(n, key, ("start", "stop", "velocity", "stiffness", "damping"))
        vel = as_vector(hm.require("velocity", "[vx, vy, vz]"), f"{key}.velocity", 3)
        hands.append(
            SpringHand(
                as_float(hm.require("start", "s"), f"{key}.start"),
                as_float(hm.require("stop", "s"), f"{key}.stop"),
                (vel[0], vel[1], vel[2]),
                as_float(hm.require("stiffness", "N/m"), f"{key}.stiffness"),
                as_float(hm.require("damping", "N·s/m"), f"{key}.damping"),
            )
        )
    pads = []
    for n, key in ((n, f"pads[{i}]") for i, n in enumerate(_items(m, "pads"))):
        pm = Mapping(n, key, ("z", "stiffness", "damping"))
        z, k_pad, d_pad = (
            as_float(pm.require(k, "a number"), f"{key}.{k}") for k in ("z", "stiffness", "damping")
        )
        pads.append(SoftPad(z, k_pad, d_pad))
    windows: dict[str, tuple[float, float]] = {}
    if (wnode := m.get("windows")) is not None:
        for k, v in _dict(wnode, "windows").items():
            a, b = as_vector(v, f"windows.{k}", 2)
            windows[k] = (a, b)
    title_node = m.get("title")
    return Scenario(
        title=f"experiment {number}" if title_node is None else as_str(title_node, "title"),
        spec=spec,
        duration=duration,
        name=path.stem,
        modes={ref.name: mode for ref, mode in modes},
        mode_locs={ref.name: ref.loc for ref, _ in modes},
        sensing=sensing,
        setpoints=_profiles(positions),
        forces=_profiles(forces),
        switches=tuple(switches),
        pushes=tuple(pushes),
        hands=tuple(hands),
        environment=Environment(pads=tuple(pads)),
        windows=windows,
        table_i=TableRow(number),
        source=str(path),
        spec_loc=spec_node.loc,
    )


def _dict(node: Node, key: str) -> dict[str, Node]:
    return dict(
        Mapping(node, key, tuple(node.value) if isinstance(node.value, dict) else ()).node.value
    )


def _items(m: Mapping, key: str) -> list[Node]:
    node = m.get(key)
    return [] if node is None else as_list(node, key, "a list")


def _start(node: Node, key: str) -> float:
    start = Mapping(node, key, ("output", "kind", "start", "duration", "to")).require("start", "s")
    return as_float(start, f"{key}.start")


def _profiles(by_output: dict[str, list[Segment]]) -> tuple[Profile, ...]:
    return tuple(Profile(Ref(name, segs[0].loc), tuple(segs)) for name, segs in by_output.items())
