"""YAML reading that remembers where every mapping key and sequence item was written."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from itasc_spec.errors import Location, SpecError


class Node:
    """A YAML value with its location; mappings and sequences hold Nodes."""

    __slots__ = ("key_locs", "loc", "value")

    def __init__(self, value: Any, loc: Location, key_locs: dict[str, Location] | None = None):
        self.value = value
        self.loc = loc
        self.key_locs = key_locs or {}

    def plain(self) -> Any:
        """The value with all locations stripped (for hashing and defaults)."""
        if isinstance(self.value, dict):
            return {k: v.plain() for k, v in self.value.items()}
        if isinstance(self.value, list):
            return [v.plain() for v in self.value]
        return self.value


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads ``1e-4`` as a float (YAML 1.1 wants ``1.0e-4``)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)
_CONSTRUCTOR = yaml.constructor.SafeConstructor()


def _loc(file: str, mark: yaml.Mark) -> Location:
    return Location(file, mark.line + 1, mark.column + 1)


MAX_NODES = 100_000  # YAML values after alias expansion: a spec has a few hundred
_MERGE_TAG = "tag:yaml.org,2002:merge"


class _Budget:
    """Guards the conversion against alias cycles (``&a [*a]``) and alias bombs."""

    def __init__(self) -> None:
        self.left = MAX_NODES
        self.active: set[int] = set()


def _construct(file: str, node: yaml.Node) -> Any:
    """A scalar's Python value; a bad tag or value (``!!int abc``) becomes a located SpecError."""
    try:
        return _CONSTRUCTOR.construct_object(node, deep=True)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or node.start_mark
        raise SpecError(_loc(file, mark), "yaml", f"cannot read value: {exc.problem}") from None
    except (ValueError, TypeError, OverflowError) as exc:
        where = _loc(file, node.start_mark)
        raise SpecError(where, "yaml", f"cannot read value {node.value!r}: {exc}") from None


def _convert(file: str, node: yaml.Node, budget: _Budget | None = None, path: str = "") -> Node:
    budget = budget or _Budget()
    loc = _loc(file, node.start_mark)
    budget.left -= 1
    if budget.left < 0:
        raise SpecError(loc, "yaml", f"more than {MAX_NODES} values (aliases expanded)")
    if id(node) in budget.active:
        raise SpecError(loc, "yaml", "an alias refers to a value that contains it")
    budget.active.add(id(node))
    try:
        return _convert_node(file, node, loc, budget, path)
    finally:
        budget.active.discard(id(node))


def _convert_node(file: str, node: yaml.Node, loc: Location, budget: _Budget, path: str) -> Node:
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Node] = {}
        key_locs: dict[str, Location] = {}
        for key_node, value_node in node.value:
            key_loc = _loc(file, key_node.start_mark)
            if key_node.tag == _MERGE_TAG:
                raise SpecError(key_loc, "<<", "YAML merge keys are not supported", "plain keys")
            if not isinstance(key_node, yaml.ScalarNode):
                raise SpecError(key_loc, "yaml", "mapping keys must be strings")
            key = _construct(file, key_node)
            if not isinstance(key, str):
                raise SpecError(key_loc, str(key), "mapping keys must be strings")
            full = f"{path}.{key}" if path else key
            if key in out:
                raise SpecError(key_loc, full, "duplicate key", "each key once per mapping")
            value = _convert(file, value_node, budget, full)
            if isinstance(value_node, yaml.CollectionNode) and not value_node.flow_style:
                value.loc = key_loc  # a block list/mapping is reported at its key's line
            out[key] = value
            key_locs[key] = key_loc
        return Node(out, loc, key_locs)
    if isinstance(node, yaml.SequenceNode):
        items = [_convert(file, x, budget, f"{path}[{i}]") for i, x in enumerate(node.value)]
        return Node(items, loc)
    assert isinstance(node, yaml.ScalarNode)
    return Node(_construct(file, node), loc)


def key_locations(root: Node) -> dict[str, Location]:
    """Where each value was written, by the loader's key: ``robot.tool.rpy[0]``,
    ``tasks[1].warm_start.roll``, ``objects[0].compliance[2]``."""
    out: dict[str, Location] = {}
    stack: list[tuple[str, Node]] = [("", root)]
    while stack:
        key, node = stack.pop()
        if key:
            out[key] = node.loc
        if isinstance(node.value, dict):
            stack.extend((f"{key}.{k}" if key else k, v) for k, v in node.value.items())
        elif isinstance(node.value, list):
            stack.extend((f"{key}[{i}]", v) for i, v in enumerate(node.value))
    return out


def read_yaml(path: Path) -> tuple[Node, str]:
    """Parse ``path``; returns the root node and the raw text (for the spec hash)."""
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(Location(file), "file", "no such file", "a path to a YAML spec") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError(Location(file), "file", f"cannot read: {exc}") from None
    try:
        root = yaml.compose(text, Loader=_Loader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = _loc(file, mark) if mark is not None else Location(file)
        raise SpecError(where, "yaml", f"syntax error: {exc.problem}", "YAML 1.1") from None
    except yaml.YAMLError as exc:
        raise SpecError(Location(file), "yaml", f"syntax error: {exc}") from None
    except RecursionError:
        raise SpecError(Location(file), "yaml", "values are nested too deeply") from None
    if root is None:
        raise SpecError(Location(file, 1, 1), "spec", "the file is empty", "a YAML mapping")
    try:
        return _convert(file, root), text
    except RecursionError:
        raise SpecError(Location(file), "yaml", "values are nested too deeply") from None
    finally:  # the shared constructor caches every object it built
        _CONSTRUCTOR.constructed_objects.clear()
        _CONSTRUCTOR.recursive_objects.clear()
