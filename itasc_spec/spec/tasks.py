"""The spec's ``tasks``: o1, o2, the VKC of six primitives, the warm start and the outputs."""

from __future__ import annotations

from collections.abc import Mapping as AbcMapping
from dataclasses import dataclass
from pathlib import Path

from itasc_spec.errors import SpecError
from itasc_spec.robots import read_urdf
from itasc_spec.spec.collect import Errors, Skipped
from itasc_spec.spec.modes import mode_and_weight, output_override
from itasc_spec.spec.names import IDENT_VALID, identifier
from itasc_spec.spec.reader import (
    Mapping,
    as_broadcast,
    as_choice,
    as_float,
    as_list,
    as_str,
    as_vector,
    check_range,
)
from itasc_spec.spec.schema import (
    OutputSpec,
    Primitive,
    PrimitiveType,
    RobotSpec,
    TaskSpec,
    output_name,
)
from itasc_spec.spec.yaml_source import Node

PRIMS = ", ".join(p.value for p in PrimitiveType)
TASK_KEYS = ("name", "o1", "o2", "vkc", "outputs", "warm_start", "description")
LOOP_KEYS = ("o1", "o2", "vkc", "warm_start")  # a task with none of them is in joint space
JOINT_TASK = "or none of o1, o2, vkc and warm_start for a joint-space task (joint outputs only)"
OUTPUT_KEYS = ("coord", "joint", "mode", "weight", "kp", "conflict_weight", "travel", "range")


@dataclass
class _Scope:
    """What a task is checked against; ``robot`` None: its chain is unknown (an error)."""

    robot: RobotSpec | None
    object_names: list[str] | None  # None: an object's name is in error
    default_kp: float
    overrides: AbcMapping[str, str]
    errors: Errors
    declared: dict[str, str]  # coordinate → task, every VKC written (for messages)
    coords: dict[str, str]  # coordinate → task, the VKCs read so far
    names: set[str]  # task names read so far


def tasks(
    node: Node,
    robot: RobotSpec | None,
    object_names: list[str] | None,
    default_kp: float,
    overrides: AbcMapping[str, str],
    errors: Errors,
) -> tuple[TaskSpec, ...]:
    """The tasks that are complete; an error in one task does not stop the others."""
    items = as_list(node, "tasks", "a list of at least one task")
    if not items:
        raise SpecError(node.loc, "tasks", "the list is empty", "at least one task")
    scope = _Scope(
        robot, object_names, default_kp, overrides, errors, _declared_coords(items), {}, set()
    )
    out = [errors.attempt(_task, i, item, scope) for i, item in enumerate(items)]
    if None not in out and all(t is not None and t.joint_space for t in out):
        raise SpecError(
            node.loc,
            "tasks",
            "every task is a joint-space task: a spec needs at least one task with o1, o2 and "
            "a vkc (the loop the controller closes)",
            "a task with o1, o2 and a vkc of six primitives; joint-space tasks come on top",
        )
    return tuple(t for t in out if t is not None)


def _task(i: int, item: Node, scope: _Scope) -> TaskSpec | None:
    errors = scope.errors
    key = f"tasks[{i}]"
    m = Mapping(item, key, TASK_KEYS, errors)
    name = errors.attempt(_name, m, key, scope)
    if not any(m.has(k) for k in LOOP_KEYS):
        return _joint_task(m, item, key, name, scope)
    o1 = errors.attempt(_o1, m, key, scope)
    o2 = errors.attempt(_o2, m, key, scope)
    before = len(errors)
    vkc_node = errors.attempt(m.require, "vkc", f"a list of six primitives ({PRIMS}); {JOINT_TASK}")
    vkc = (
        None
        if vkc_node is None
        else errors.attempt(vkc_of, vkc_node, f"{key}.vkc", name or key, scope)
    )
    # with a VKC in error the coordinates are unknown: the checks against them are skipped
    coords = [p.coord for p in vkc] if vkc is not None and len(errors) == before else None
    warm = errors.attempt(_warm_start, m.get("warm_start"), key, coords, errors)
    outputs = errors.attempt(
        lambda: _outputs(
            m.require("outputs", "a list of outputs"), f"{key}.outputs", name or key, coords, scope
        )
    )
    # an empty VKC (``vkc: []``) is read as () with its error recorded
    if None in (name, o1, o2, vkc, warm, outputs) or not vkc:
        return None
    assert name and o1 and o2 and vkc and warm and outputs
    return TaskSpec(name, o1, o2, vkc, outputs, warm, item.loc)


def _joint_task(
    m: Mapping, item: Node, key: str, name: str | None, scope: _Scope
) -> TaskSpec | None:
    """A joint-space task: no o1, o2, VKC or warm start; every output is ``joint: NAME``."""
    outputs = scope.errors.attempt(
        lambda: _outputs(
            m.require("outputs", "a list of joint outputs {joint: NAME, mode: ...}"),
            f"{key}.outputs",
            name or key,
            [],
            scope,
        )
    )
    if name is None or outputs is None:
        return None
    return TaskSpec(name, "", "", (), outputs, (), item.loc)


def _name(m: Mapping, key: str, scope: _Scope) -> str:
    node = m.require("name", IDENT_VALID)
    name = identifier(node, f"{key}.name")
    if name in scope.names:
        raise SpecError(node.loc, f"{key}.name", f"duplicate task name '{name}'", "a unique name")
    scope.names.add(name)
    return name


def _o1(m: Mapping, key: str, scope: _Scope) -> str:
    names = ["world", *(scope.object_names or [])]
    node = m.require("o1", f"{', '.join(names)}; {JOINT_TASK}")
    o1 = as_str(node, f"{key}.o1")
    if o1 not in names and scope.object_names is None:  # maybe the object whose name is wrong
        raise Skipped(node.loc, f"{key}.o1", "not checked: an object's name is in error")
    if o1 not in names:
        raise SpecError(node.loc, f"{key}.o1", f"object '{o1}' does not exist", ", ".join(names))
    return o1


def _o2(m: Mapping, key: str, scope: _Scope) -> str:
    robot = scope.robot
    moved = {} if robot is None else read_urdf(Path(robot.urdf)).links_on(robot.tip)
    valid = "'tool' or a link the robot's joints move" + (
        "" if robot is None else f" ({', '.join(moved)})"
    )
    node = m.require("o2", f"{valid}; {JOINT_TASK}")
    o2 = as_str(node, f"{key}.o2")
    if robot is None:
        return o2
    if o2 == "tool" and robot.tool is None:
        raise SpecError(
            node.loc,
            f"{key}.o2",
            "'tool' needs robot.tool",
            f"a link the robot's joints move ({', '.join(moved)}), or define robot.tool",
        )
    if o2 != "tool" and o2 not in moved:
        if o2 not in robot.links:
            why = f"'{o2}' is not a link of the robot"
        elif not read_urdf(Path(robot.urdf)).movable(o2):
            why = f"link '{o2}' does not move with any joint of the robot"
        else:
            why = (
                f"link '{o2}' is moved by a joint that is not on the chain from the root to "
                f"robot.tip ({robot.tip})"
            )
        raise SpecError(node.loc, f"{key}.o2", why, f"tool, {', '.join(moved)}")
    return o2


def _declared_coords(items: list[Node]) -> dict[str, str]:
    """coordinate → task for every VKC written in the spec, later tasks included (messages only)."""
    out: dict[str, str] = {}
    for item in items:
        task = item.value.get("name") if isinstance(item.value, dict) else None
        vkc = item.value.get("vkc") if isinstance(item.value, dict) else None
        if (
            not isinstance(task, Node)
            or not isinstance(vkc, Node)
            or not isinstance(vkc.value, list)
        ):
            continue
        for prim in vkc.value:
            coord = prim.value.get("coord") if isinstance(prim.value, dict) else None
            if isinstance(coord, Node) and isinstance(coord.value, str):
                out.setdefault(coord.value, str(task.value))
    return out


def vkc_of(node: Node, key: str, task: str, scope: _Scope) -> tuple[Primitive, ...]:
    """The primitives that are valid; each wrong one (and a count other than six) is recorded."""
    errors = scope.errors
    valid = f"exactly six primitives {{type: {PRIMS}, coord: NAME}}"
    items = as_list(node, key, valid)
    if len(items) != 6:
        errors.add(
            SpecError(node.loc, key, f"a VKC has exactly six primitives, got {len(items)}", valid)
        )
    prims = [
        errors.attempt(_primitive, item, f"{key}[{j}]", task, scope) for j, item in enumerate(items)
    ]
    return tuple(p for p in prims if p is not None)


def _primitive(item: Node, key: str, task: str, scope: _Scope) -> Primitive | None:
    errors = scope.errors
    m = Mapping(item, key, ("type", "coord"), errors)
    found = errors.attempt(as_choice, m, "type", f"{key}.type", PrimitiveType, "primitive", PRIMS)
    coord_node = m.require("coord", IDENT_VALID)
    coord = identifier(coord_node, f"{key}.coord")
    if coord in scope.coords:
        raise SpecError(
            coord_node.loc,
            f"{key}.coord",
            f"duplicate coordinate '{coord}' (also in task '{scope.coords[coord]}')",
            "names unique across the spec",
        )
    scope.coords[coord] = task
    return None if found is None else Primitive(found[0], coord, item.loc)


def _warm_start(
    node: Node | None, key: str, coords: list[str] | None, errors: Errors
) -> tuple[float, ...]:
    warm = [0.0] * 6
    if node is None:
        return tuple(warm)
    # with the coordinates unknown, only the values are checked
    allowed = (
        coords if coords is not None else list(node.value) if isinstance(node.value, dict) else []
    )
    Mapping(node, f"{key}.warm_start", allowed, errors)  # unknown coordinates are errors
    for c, value_node in node.value.items():
        value = errors.attempt(as_float, value_node, f"{key}.warm_start.{c}")
        if value is not None and coords is not None and c in coords:
            warm[coords.index(c)] = value
    return tuple(warm)


def _outputs(
    node: Node, key: str, task: str, coords: list[str] | None, scope: _Scope
) -> tuple[OutputSpec, ...] | None:
    """The outputs, or None if any is wrong (each wrong one recorded)."""
    errors = scope.errors
    items = as_list(node, key, "a list of outputs")
    if not items:
        raise SpecError(node.loc, key, "the list is empty", "at least one output")
    n_coord = sum(isinstance(i.value, dict) and "coord" in i.value for i in items)
    if n_coord > 6:
        errors.add(
            SpecError(
                node.loc,
                key,
                f"{n_coord} coordinate outputs, but a task constrains at most its six VKC "
                "coordinates",
                "each coordinate of this task once (joint outputs come on top)",
            )
        )
    # beyond six, some coordinate is repeated or unknown: that count is the error to fix first
    seen: set[str] | None = set() if n_coord <= 6 else None
    out = [
        errors.attempt(_output, item, f"{key}[{j}]", task, coords, seen, scope)
        for j, item in enumerate(items)
    ]
    return None if None in out else tuple(o for o in out if o is not None)


def _target(
    m: Mapping, item: Node, key: str, coords: list[str] | None, seen: set[str] | None, scope: _Scope
) -> tuple[str | None, str | None, str]:
    """(coord, joint, label) of one output."""
    robot = scope.robot
    joint_names = None if robot is None else [j.name for j in robot.joints]
    shown = ", ".join(coords) if coords is not None else "a coordinate of this task's VKC"
    if coords == [] and m.has("coord"):  # a joint-space task
        joints = "a movable joint" if joint_names is None else ", ".join(joint_names)
        raise SpecError(
            item.loc,
            f"{key}.coord",
            "this task has no VKC (a joint-space task): its outputs are joints",
            f"joint: one of {joints}; or give the task o1, o2 and a vkc",
        )
    if m.has("coord") == m.has("joint"):
        raise SpecError(
            item.loc,
            key,
            "give exactly one of 'coord' or 'joint'",
            f"coord: one of {shown}; or joint: a robot joint",
        )
    coord = joint = None
    if m.has("coord"):
        cnode = m.require("coord", shown)
        coord = as_str(cnode, f"{key}.coord")
        if coords is not None and coord not in coords:
            other = {**scope.declared, **scope.coords}.get(coord)
            why = (
                f"coordinate '{coord}' belongs to task '{other}'"
                if other
                else f"coordinate '{coord}' is not in this task's VKC"
            )
            raise SpecError(cnode.loc, f"{key}.coord", why, shown)
        label = coord
    else:
        valid = "a movable joint of the robot" if joint_names is None else ", ".join(joint_names)
        jnode = m.require("joint", valid)
        joint = as_str(jnode, f"{key}.joint")
        if joint_names is not None and joint not in joint_names:
            raise SpecError(
                jnode.loc,
                f"{key}.joint",
                f"joint '{joint}' is not a movable joint of the robot chain",
                valid,
            )
        label = output_name(None, joint)
    if seen is not None and label in seen:
        raise SpecError(
            item.loc,
            key,
            f"'{label}' is already an output of this task",
            "each coordinate or joint once",
        )
    if seen is not None:
        seen.add(label)
    return coord, joint, label


def _conflict_weight(node: Node, key: str) -> float:
    cw = as_broadcast(node, key, 1, True, "")[0]
    check_range(node, key, [cw], "conflict_weights")
    return cw


def _output(
    item: Node, key: str, task: str, coords: list[str] | None, seen: set[str] | None, scope: _Scope
) -> OutputSpec | None:
    errors = scope.errors
    m = Mapping(item, key, OUTPUT_KEYS, errors)
    target = errors.attempt(_target, m, item, key, coords, seen, scope)
    override = None if target is None else output_override(scope.overrides, task, target[2])
    mode = errors.attempt(mode_and_weight, m, key, override)
    kp: float | None = scope.default_kp
    if (knode := m.get("kp")) is not None:
        kp = errors.attempt(lambda: as_broadcast(knode, f"{key}.kp", 1, True, "[1/s]")[0])
    cw: float | None = 1.0
    if (cw_node := m.get("conflict_weight")) is not None:
        cw = errors.attempt(lambda: _conflict_weight(cw_node, f"{key}.conflict_weight"))
    travel: float | None = None
    span: tuple[float, float] | None = None
    refused = False
    if (tnode := m.get("travel")) is not None:
        travel = errors.attempt(_travel, tnode, f"{key}.travel")
        refused |= travel is None
    if (rnode := m.get("range")) is not None:
        span = errors.attempt(_span, rnode, f"{key}.range")
        refused |= span is None
    if target is None or mode is None or kp is None or cw is None or refused:
        return None
    return OutputSpec(task, target[0], target[1], mode[0], mode[1], kp, cw, item.loc, travel, span)


def _travel(node: Node, key: str) -> float:
    """The search distance of a force output: one number > 0 [m|rad]."""
    return as_broadcast(node, key, 1, True, "[m|rad], the search distance from y_d")[0]


def _span(node: Node, key: str) -> tuple[float, float]:
    """A set-point range ``[lo, hi]``, lo < hi [m|rad]."""
    valid = "[lo, hi] with lo < hi [m|rad]: where y_d may lie"
    lo, hi = as_vector(node, key, 2, valid)
    if not lo < hi:
        raise SpecError(node.loc, key, f"[{lo:g}, {hi:g}] is empty", valid)
    return lo, hi
