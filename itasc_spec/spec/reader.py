"""Typed access to YAML nodes that turns every mistake into a located :class:`SpecError`."""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Sequence
from typing import Any, TypeVar

from itasc_spec.errors import Location, SpecError
from itasc_spec.ranges import parameter_range
from itasc_spec.spec.collect import Errors, Skipped
from itasc_spec.spec.schema import Pose
from itasc_spec.spec.yaml_source import Node

_E = TypeVar("_E", bound=enum.Enum)


def _type_name(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return f"the string '{value}'"
    return f"{value!r}"


type_name = _type_name  # "a list", "the string 'x'", ...: for messages elsewhere in the loader


class Mapping:
    """A YAML mapping whose keys are checked against the allowed set."""

    def __init__(
        self, node: Node, key: str, allowed: Iterable[str], errors: Errors | None = None
    ) -> None:
        """Raises if ``node`` is not a mapping; an unknown key is raised too, or only recorded
        in ``errors`` (the other keys are still read)."""
        if not isinstance(node.value, dict):
            raise SpecError(node.loc, key, f"expected a mapping, got {_type_name(node.value)}")
        self.node = node
        self.key = key
        self.allowed = tuple(allowed)
        self.unknown: list[str] = []  # recorded unknown keys: maybe a misspelled allowed one
        for name, loc in node.key_locs.items():
            if name not in self.allowed:
                err = SpecError(loc, self.sub(name), "unknown key", ", ".join(self.allowed))
                if errors is None:
                    raise err
                errors.add(err)
                self.unknown.append(name)

    def sub(self, name: str) -> str:
        return f"{self.key}.{name}" if self.key else name

    def has(self, name: str) -> bool:
        return name in self.node.value

    def get(self, name: str) -> Node | None:
        value = self.node.value.get(name)
        return value if isinstance(value, Node) else None

    def require(self, name: str, valid: str) -> Node:
        node = self.get(name)
        if node is None:
            self.skip_if_unknown(name)
            raise SpecError(self.node.loc, self.sub(name), "missing required key", valid)
        return node

    def skip_if_unknown(self, name: str) -> None:
        """Before saying that key ``name`` is missing: if the mapping has an unknown key, which
        may be ``name`` misspelled (already an error of its own), raise :class:`Skipped`."""
        if self.unknown:
            raise Skipped(self.node.loc, self.sub(name), "missing, after an unknown key")

    def key_loc(self, name: str) -> Location:
        return self.node.key_locs.get(name, self.node.loc)


def as_str(node: Node, key: str, valid: str = "a string") -> str:
    if not isinstance(node.value, str) or not node.value:
        raise SpecError(
            node.loc, key, f"expected a non-empty string, got {_type_name(node.value)}", valid
        )
    return node.value


def as_float(node: Node, key: str, valid: str = "a finite number") -> float:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise SpecError(node.loc, key, f"expected a number, got {_type_name(value)}", valid)
    try:
        number = float(value)
    except OverflowError:  # an integer beyond the range of a double
        raise SpecError(node.loc, key, "must be finite, got a huge integer", valid) from None
    if not math.isfinite(number):
        raise SpecError(node.loc, key, f"must be finite, got {value}", valid)
    return number


def as_int(node: Node, key: str, lo: int, hi: int) -> int:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise SpecError(
            node.loc, key, f"expected an integer, got {_type_name(value)}", f"{lo} to {hi}"
        )
    return value


def as_list(node: Node, key: str, valid: str) -> list[Node]:
    if not isinstance(node.value, list):
        raise SpecError(node.loc, key, f"expected a list, got {_type_name(node.value)}", valid)
    return list(node.value)


def as_vector(node: Node, key: str, size: int, valid: str = "") -> tuple[float, ...]:
    """A list of ``size`` finite numbers."""
    valid = valid or f"a list of {size} finite numbers"
    items = as_list(node, key, valid)
    if len(items) != size:
        raise SpecError(node.loc, key, f"expected {size} numbers, got {len(items)}", valid)
    return tuple(as_float(item, f"{key}[{i}]", valid) for i, item in enumerate(items))


def as_broadcast(node: Node, key: str, size: int, positive: bool, unit: str) -> tuple[float, ...]:
    """One number for all, or a list of ``size``; optionally strictly positive."""
    valid = f"a positive number or a list of {size} positive numbers {unit}".strip()
    if isinstance(node.value, list):
        values = as_vector(node, key, size, valid)
    else:
        values = (as_float(node, key, valid),) * size
    if positive:
        for i, v in enumerate(values):
            if v <= 0:
                sub = key if not isinstance(node.value, list) else f"{key}[{i}]"
                loc = node.loc if not isinstance(node.value, list) else node.value[i].loc
                raise SpecError(loc, sub, f"must be > 0, got {v}", valid)
    return values


def check_range(
    node: Node,
    key: str,
    values: Sequence[float],
    name: str,
    period: float = 1.0,
    loc: Location | None = None,
) -> None:
    """Every one of ``values`` (read from ``node``: one number or a list) within the controller's
    range of run-time parameter ``name`` (:mod:`itasc_spec.ranges`; ``period`` for kp), else a
    SpecError at the element. Element ``i`` of a 6×6 compliance is index ``i`` of ``values``
    (row-major, it is symmetric); ``loc`` overrides where the error points."""
    rng = parameter_range(name)
    for i, v in enumerate(values):
        if rng.accepts(v, i, period):
            continue
        listed = isinstance(node.value, list) and len(node.value) == len(values)
        sub = f"{key}[{i}]" if listed else key
        where = loc or (node.value[i].loc if listed else node.loc)
        valid = rng.text(name)
        if rng.per_period:
            valid += f" (here, with period = {period:g} s: {name} <= {rng.hi / period:g})"
        raise SpecError(where, sub, f"{v:g} is out of the controller's range", valid)


def as_pose(node: Node, key: str) -> Pose:
    """``{xyz: [x, y, z], rpy: [r, p, y]}``, each part defaulting to zeros."""
    m = Mapping(node, key, ("xyz", "rpy"))
    xyz_node, rpy_node = m.get("xyz"), m.get("rpy")
    xyz = (0.0, 0.0, 0.0) if xyz_node is None else as_vector(xyz_node, m.sub("xyz"), 3)
    rpy = (0.0, 0.0, 0.0) if rpy_node is None else as_vector(rpy_node, m.sub("rpy"), 3)
    return Pose(xyz=(xyz[0], xyz[1], xyz[2]), rpy=(rpy[0], rpy[1], rpy[2]))


def as_choice(
    m: Mapping, name: str, key: str, kind: type[_E], what: str, valid: str
) -> tuple[_E, Node]:
    """The required string ``name`` of ``m`` as a member of the enum ``kind`` (and its node);
    otherwise a SpecError "unknown WHAT 'text'" naming the valid values."""
    node = m.require(name, valid)
    text = as_str(node, key, valid)
    try:
        return kind(text), node
    except ValueError:
        raise SpecError(node.loc, key, f"unknown {what} '{text}'", valid) from None
