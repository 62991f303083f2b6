"""Load and validate a YAML task spec into :class:`~itasc_spec.spec.schema.Spec`."""

from __future__ import annotations

import enum
import hashlib
import math
import re
from collections.abc import Mapping as AbcMapping
from dataclasses import replace
from pathlib import Path
from typing import TypeVar

import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.ranges import parameter_range
from itasc_spec.robots import BUILTIN_ROBOTS, read_urdf, resolve_urdf
from itasc_spec.spec.names import C_KEYWORDS, CASADI_RESERVED
from itasc_spec.spec.reader import (
    Mapping,
    as_broadcast,
    as_float,
    as_int,
    as_list,
    as_str,
    as_vector,
    check_range,
    type_name,
)
from itasc_spec.spec.schema import (
    ControlSpec,
    JointInfo,
    Mode,
    ObjectSpec,
    OutputSpec,
    Pose,
    Primitive,
    PrimitiveType,
    RobotSpec,
    SolverSpec,
    Spec,
    TaskSpec,
)
from itasc_spec.spec.yaml_source import Node, read_yaml

_E = TypeVar("_E", bound=enum.Enum)
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_IDENT_VALID = "a C identifier: letters, digits, '_', not starting with a digit"
# CasADi's rule for Function names (letters, digits, no '__'), and no trailing '_' so that
# suffixes such as NAME_analysis stay valid
_NAME = re.compile(r"^[A-Za-z](?:_?[A-Za-z0-9])*$")
_NAME_VALID = (
    "letters, digits and single '_', starting with a letter, not ending in '_' "
    "(not null, jac, hess or a C keyword)"
)
_PRIMS = ", ".join(p.value for p in PrimitiveType)
_MODES = ", ".join(m.value for m in Mode)
DEFAULT_KP = 2.0  # [1/s]
DEFAULT_DAMPING = 0.01
DEFAULT_CLOSURE_ITERATIONS = 4
DEFAULT_PERIOD = 0.001  # [s], the LWR's FRI at 1 kHz


def load_spec(path: str | Path, overrides: AbcMapping[str, str] | None = None) -> Spec:
    """Read, validate and freeze a spec. ``overrides`` maps an output to a mode, e.g.
    ``{"h": "force", "cyl.theta": "impedance:0.5"}``; see :func:`apply_mode_override`."""
    path = Path(path)
    root, text = read_yaml(path)
    if not isinstance(root.value, dict):
        raise SpecError(
            root.loc,
            "spec",
            f"expected a mapping, got {type_name(root.value)}",
            "a YAML mapping with name, robot and tasks",
        )
    top = Mapping(
        root, "", ("name", "description", "robot", "objects", "tasks", "solver", "control")
    )
    name = _function_name(top.require("name", _NAME_VALID))
    robot = _robot(top.require("robot", "a mapping with urdf, tip, ..."), path.parent)
    objects = _objects(top.get("objects"))
    control_node = top.get("control")
    control, default_kp = _control(control_node)
    tasks = _tasks(
        top.require("tasks", "a list of tasks"), robot, objects, default_kp, overrides or {}
    )
    solver = _solver(top.get("solver"), len(robot.joints))
    _check_output_kp(tasks, control.period)
    _check_overrides_used(overrides or {}, tasks, path)
    digest = hashlib.sha256(text.encode("utf-8"))
    for key in sorted((overrides or {}).items()):
        digest.update(repr(key).encode())
    return Spec(
        name=name,
        source=str(path),
        sha256=digest.hexdigest(),
        robot=robot,
        objects=objects,
        tasks=tasks,
        solver=solver,
        control=control,
        overrides=tuple(f"{k}={v}" for k, v in sorted((overrides or {}).items())),
    )


def _identifier(node: Node, key: str) -> str:
    value = as_str(node, key, _IDENT_VALID)
    if not _IDENT.match(value):
        raise SpecError(node.loc, key, f"'{value}' is not an identifier", _IDENT_VALID)
    return value


def _function_name(node: Node) -> str:
    """The spec's name names the CasADi Functions (NAME, NAME_analysis) and the C prefix."""
    value = as_str(node, "name", _NAME_VALID)
    if not _NAME.match(value) or value in CASADI_RESERVED or value in C_KEYWORDS:
        raise SpecError(node.loc, "name", f"'{value}' is not a valid Function name", _NAME_VALID)
    return value


def _pose(node: Node, key: str) -> Pose:
    m = Mapping(node, key, ("xyz", "rpy"))
    xyz_node, rpy_node = m.get("xyz"), m.get("rpy")
    xyz = (0.0, 0.0, 0.0) if xyz_node is None else as_vector(xyz_node, m.sub("xyz"), 3)
    rpy = (0.0, 0.0, 0.0) if rpy_node is None else as_vector(rpy_node, m.sub("rpy"), 3)
    return Pose(xyz=(xyz[0], xyz[1], xyz[2]), rpy=(rpy[0], rpy[1], rpy[2]))


def _robot(node: Node, spec_dir: Path) -> RobotSpec:
    m = Mapping(
        node,
        "robot",
        ("urdf", "tip", "tool", "base", "joint_stiffness", "nominal_q", "velocity_limits"),
    )
    urdf_valid = f"a built-in robot ({', '.join(BUILTIN_ROBOTS)}) or a path to a URDF file"
    urdf_node = m.require("urdf", urdf_valid)
    urdf_name = as_str(urdf_node, "robot.urdf", urdf_valid)
    try:
        urdf_path = resolve_urdf(urdf_name, spec_dir)
        is_file = urdf_path.is_file()
    except (OSError, ValueError):  # name too long, NUL byte, ...
        is_file = False
    if not is_file:
        raise SpecError(
            urdf_node.loc, "robot.urdf", f"no such robot or file '{urdf_name}'", urdf_valid
        )
    try:
        urdf = read_urdf(urdf_path)
    except ValueError as exc:
        raise SpecError(urdf_node.loc, "robot.urdf", str(exc), "a valid URDF") from None
    tip_node = m.require("tip", "a link of the URDF")
    tip = as_str(tip_node, "robot.tip")
    if tip not in urdf.links:
        raise SpecError(
            tip_node.loc,
            "robot.tip",
            f"link '{tip}' does not exist in {urdf_path.name}",
            ", ".join(urdf.links),
        )
    movable = urdf.movable(tip)
    if not movable:
        raise SpecError(tip_node.loc, "robot.tip", f"no movable joint between the root and '{tip}'")
    n = len(movable)
    joints = tuple(
        JointInfo(j.name, j.kind, j.lower, j.upper, j.effort, j.velocity) for j in movable
    )
    if m.has("velocity_limits"):
        vel_node = m.get("velocity_limits")
        assert vel_node is not None
        limits = as_broadcast(vel_node, "robot.velocity_limits", n, True, "[rad/s or m/s]")
        joints = tuple(replace(j, velocity=v) for j, v in zip(joints, limits, strict=True))
    tool_node, base_node = m.get("tool"), m.get("base")
    tool = None if tool_node is None else _pose(tool_node, "robot.tool")
    base = Pose() if base_node is None else _pose(base_node, "robot.base")
    stiff_node = m.require("joint_stiffness", f"a positive number or {n} of them [N·m/rad]")
    stiffness = as_broadcast(stiff_node, "robot.joint_stiffness", n, True, "[N·m/rad]")
    check_range(stiff_node, "robot.joint_stiffness", stiffness, "joint_stiffness")
    nominal = (0.0,) * n
    if m.has("nominal_q"):
        nq_node = m.get("nominal_q")
        assert nq_node is not None
        nominal = as_vector(nq_node, "robot.nominal_q", n, f"a list of {n} joint values [rad or m]")
        for i, (value, joint) in enumerate(zip(nominal, joints, strict=True)):
            if not joint.lower <= value <= joint.upper:
                raise SpecError(
                    nq_node.value[i].loc,
                    f"robot.nominal_q[{i}]",
                    f"{value} is outside the limits of {joint.name}",
                    f"[{joint.lower}, {joint.upper}]",
                )
    return RobotSpec(
        urdf=str(urdf_path),
        urdf_name=urdf_name,
        tip=tip,
        tool=tool,
        base=base,
        joints=joints,
        joint_stiffness=stiffness,
        nominal_q=nominal,
        links=urdf.links,
        loc=node.loc,
    )


def _compliance(node: Node, key: str) -> tuple[tuple[float, ...], ...]:
    valid = (
        "6 non-negative diagonal values or a symmetric positive semi-definite 6×6 matrix "
        "[m/N, rad/(N·m)]"
    )
    items = as_list(node, key, valid)
    if len(items) == 6 and all(not isinstance(i.value, list) for i in items):
        diag = as_vector(node, key, 6, valid)
        for i, v in enumerate(diag):
            if v < 0:
                raise SpecError(items[i].loc, f"{key}[{i}]", f"must be >= 0, got {v}", valid)
        check_range(node, key, [diag[i] if i == j else 0.0 for i in range(6) for j in range(6)],
                    "compliance", loc=node.loc)  # fmt: skip
        return tuple(tuple(diag[i] if i == j else 0.0 for j in range(6)) for i in range(6))
    if len(items) != 6:
        raise SpecError(node.loc, key, f"expected 6 rows or values, got {len(items)}", valid)
    rows = tuple(as_vector(row, f"{key}[{i}]", 6, valid) for i, row in enumerate(items))
    mat = np.array(rows)
    scale = max(1.0, float(np.abs(mat).max()))
    if not np.allclose(mat, mat.T, rtol=0.0, atol=1e-12 * scale):
        raise SpecError(node.loc, key, "matrix is not symmetric", valid)
    if float(np.linalg.eigvalsh(mat).min()) < -1e-12 * scale:
        raise SpecError(node.loc, key, "matrix is indefinite (negative eigenvalue)", valid)
    check_range(node, key, [v for row in rows for v in row], "compliance", loc=node.loc)
    return rows


def _objects(node: Node | None) -> tuple[ObjectSpec, ...]:
    if node is None:
        return ()
    out: list[ObjectSpec] = []
    for i, item in enumerate(as_list(node, "objects", "a list of objects")):
        key = f"objects[{i}]"
        m = Mapping(item, key, ("name", "pose", "compliance", "description"))
        name_node = m.require("name", _IDENT_VALID)
        name = _identifier(name_node, f"{key}.name")
        if name == "world" or any(o.name == name for o in out):
            raise SpecError(
                name_node.loc,
                f"{key}.name",
                f"duplicate object name '{name}'",
                "a unique name other than 'world'",
            )
        pose = _pose(m.require("pose", "{xyz: [x, y, z], rpy: [r, p, y]}"), f"{key}.pose")
        zero = tuple((0.0,) * 6 for _ in range(6))
        comp_node = m.get("compliance")
        compliance = zero if comp_node is None else _compliance(comp_node, f"{key}.compliance")
        out.append(ObjectSpec(name, pose, compliance, item.loc))
    return tuple(out)


def _control(node: Node | None) -> tuple[ControlSpec, float]:
    if node is None:
        return ControlSpec(DEFAULT_PERIOD), DEFAULT_KP
    m = Mapping(node, "control", ("period", "kp"))
    period, kp = DEFAULT_PERIOD, DEFAULT_KP
    if (pnode := m.get("period")) is not None:
        period = as_broadcast(pnode, "control.period", 1, True, "[s]")[0]
        check_range(pnode, "control.period", [period], "period")
    if (knode := m.get("kp")) is not None:
        kp = as_broadcast(knode, "control.kp", 1, True, "[1/s]")[0]
        check_range(knode, "control.kp", [kp], "kp", period)
    return ControlSpec(period), kp


def _solver(node: Node | None, n: int) -> SolverSpec:
    weights: tuple[float, ...] = (1.0,) * n
    damping, iters = DEFAULT_DAMPING, DEFAULT_CLOSURE_ITERATIONS
    if node is None:
        return SolverSpec(weights, damping, iters)
    m = Mapping(node, "solver", ("joint_weights", "damping", "closure_iterations"))
    if (wnode := m.get("joint_weights")) is not None:
        weights = as_broadcast(wnode, "solver.joint_weights", n, True, "")
        check_range(wnode, "solver.joint_weights", weights, "joint_weights")
    if m.has("damping"):
        dnode = m.get("damping")
        assert dnode is not None
        damping = as_float(dnode, "solver.damping", "a number >= 0")
        if damping < 0:
            raise SpecError(
                dnode.loc, "solver.damping", f"must be >= 0, got {damping}", "a number >= 0"
            )
        check_range(dnode, "solver.damping", [damping], "damping")
    if m.has("closure_iterations"):
        inode = m.get("closure_iterations")
        assert inode is not None
        iters = as_int(inode, "solver.closure_iterations", 1, 50)
    return SolverSpec(weights, damping, iters)


def parse_mode(text: str) -> tuple[Mode, float | None]:
    """'position', 'force', 'impedance' or 'impedance:W' → (mode, weight or None)."""
    head, _, tail = text.partition(":")
    try:
        mode = Mode(head)
    except ValueError:
        raise ValueError(f"unknown mode '{head}'; valid: {_MODES} (impedance:W)") from None
    if not tail:
        return mode, None
    if mode is not Mode.IMPEDANCE:
        raise ValueError(f"only impedance takes a weight, got '{text}'")
    try:
        weight = float(tail)
    except ValueError:
        raise ValueError(f"weight '{tail}' is not a number") from None
    return mode, weight


def _output_override(overrides: AbcMapping[str, str], task: str, name: str) -> str | None:
    for key in (f"{task}.{name}", name):
        if key in overrides:
            return overrides[key]
    return None


def _check_overrides_used(
    overrides: AbcMapping[str, str], tasks: tuple[TaskSpec, ...], path: Path
) -> None:
    labels = set()
    for t in tasks:
        for o in t.outputs:
            short = o.coord if o.coord else f"joint:{o.joint}"
            labels.update({short, f"{t.name}.{short}"})
    for key in overrides:
        if key not in labels:
            raise SpecError(
                Location(str(path)),
                f"--mode {key}",
                "names no output of the spec",
                ", ".join(sorted(labels)),
            )


def _tasks(
    node: Node,
    robot: RobotSpec,
    objects: tuple[ObjectSpec, ...],
    default_kp: float,
    overrides: AbcMapping[str, str],
) -> tuple[TaskSpec, ...]:
    items = as_list(node, "tasks", "a list of at least one task")
    if not items:
        raise SpecError(node.loc, "tasks", "the list is empty", "at least one task")
    out: list[TaskSpec] = []
    all_coords: dict[str, str] = {}
    object_names = ["world", *(o.name for o in objects)]
    o2_valid = f"'tool' or a robot link ({', '.join(robot.links)})"
    for i, item in enumerate(items):
        key = f"tasks[{i}]"
        m = Mapping(item, key, ("name", "o1", "o2", "vkc", "outputs", "warm_start", "description"))
        name_node = m.require("name", _IDENT_VALID)
        name = _identifier(name_node, f"{key}.name")
        if any(t.name == name for t in out):
            raise SpecError(
                name_node.loc, f"{key}.name", f"duplicate task name '{name}'", "a unique name"
            )
        o1_node = m.require("o1", ", ".join(object_names))
        o1 = as_str(o1_node, f"{key}.o1")
        if o1 not in object_names:
            raise SpecError(
                o1_node.loc, f"{key}.o1", f"object '{o1}' does not exist", ", ".join(object_names)
            )
        o2_node = m.require("o2", o2_valid)
        o2 = as_str(o2_node, f"{key}.o2")
        if o2 == "tool" and robot.tool is None:
            raise SpecError(
                o2_node.loc,
                f"{key}.o2",
                "'tool' needs robot.tool",
                "robot.tip's name, or define robot.tool",
            )
        if o2 != "tool" and o2 != robot.tip:
            raise SpecError(
                o2_node.loc,
                f"{key}.o2",
                f"'{o2}' is not the robot's tip or tool",
                f"tool, {robot.tip}",
            )
        vkc = _vkc(
            m.require("vkc", f"a list of six primitives ({_PRIMS})"), f"{key}.vkc", all_coords, name
        )
        coords = [p.coord for p in vkc]
        warm = [0.0] * 6
        wnode = m.get("warm_start")
        if wnode is not None:
            Mapping(wnode, f"{key}.warm_start", coords)  # rejects unknown coordinates
            for c, value_node in wnode.value.items():
                warm[coords.index(c)] = as_float(value_node, f"{key}.warm_start.{c}")
        outputs = _outputs(
            m.require("outputs", "a list of outputs"),
            f"{key}.outputs",
            name,
            coords,
            {**_declared_coords(items), **all_coords},
            robot,
            default_kp,
            overrides,
        )
        out.append(TaskSpec(name, o1, o2, vkc, outputs, tuple(warm), item.loc))
    return tuple(out)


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


def _vkc(node: Node, key: str, all_coords: dict[str, str], task: str) -> tuple[Primitive, ...]:
    valid = f"exactly six primitives {{type: {_PRIMS}, coord: NAME}}"
    items = as_list(node, key, valid)
    if len(items) != 6:
        raise SpecError(node.loc, key, f"a VKC has exactly six primitives, got {len(items)}", valid)
    prims: list[Primitive] = []
    for j, item in enumerate(items):
        sub = f"{key}[{j}]"
        m = Mapping(item, sub, ("type", "coord"))
        ptype, _ = _choice(m, "type", f"{sub}.type", PrimitiveType, "primitive", _PRIMS)
        coord_node = m.require("coord", _IDENT_VALID)
        coord = _identifier(coord_node, f"{sub}.coord")
        if coord in all_coords:
            raise SpecError(
                coord_node.loc,
                f"{sub}.coord",
                f"duplicate coordinate '{coord}' (also in task '{all_coords[coord]}')",
                "names unique across the spec",
            )
        all_coords[coord] = task
        prims.append(Primitive(ptype, coord, item.loc))
    return tuple(prims)


def _outputs(
    node: Node,
    key: str,
    task: str,
    coords: list[str],
    all_coords: dict[str, str],
    robot: RobotSpec,
    default_kp: float,
    overrides: AbcMapping[str, str],
) -> tuple[OutputSpec, ...]:
    items = as_list(node, key, "a list of outputs")
    if not items:
        raise SpecError(node.loc, key, "the list is empty", "at least one output")
    n_coord = sum(isinstance(i.value, dict) and "coord" in i.value for i in items)
    if n_coord > 6:
        raise SpecError(
            node.loc,
            key,
            f"{n_coord} coordinate outputs, but a task constrains at most its six VKC coordinates",
            "each coordinate of this task once (joint outputs come on top)",
        )
    joint_names = [j.name for j in robot.joints]
    seen: set[str] = set()
    out: list[OutputSpec] = []
    for j, item in enumerate(items):
        sub = f"{key}[{j}]"
        m = Mapping(item, sub, ("coord", "joint", "mode", "weight", "kp", "conflict_weight"))
        if m.has("coord") == m.has("joint"):
            raise SpecError(
                item.loc,
                sub,
                "give exactly one of 'coord' or 'joint'",
                f"coord: one of {', '.join(coords)}; or joint: a robot joint",
            )
        coord = joint = None
        if m.has("coord"):
            cnode = m.require("coord", ", ".join(coords))
            coord = as_str(cnode, f"{sub}.coord")
            if coord not in coords:
                other = all_coords.get(coord)
                why = (
                    f"coordinate '{coord}' belongs to task '{other}'"
                    if other
                    else f"coordinate '{coord}' is not in this task's VKC"
                )
                raise SpecError(cnode.loc, f"{sub}.coord", why, ", ".join(coords))
            label = coord
        else:
            jnode = m.require("joint", ", ".join(joint_names))
            joint = as_str(jnode, f"{sub}.joint")
            if joint not in joint_names:
                raise SpecError(
                    jnode.loc,
                    f"{sub}.joint",
                    f"joint '{joint}' is not a movable joint of the robot chain",
                    ", ".join(joint_names),
                )
            label = f"joint:{joint}"
        if label in seen:
            raise SpecError(
                item.loc,
                sub,
                f"'{label}' is already an output of this task",
                "each coordinate or joint once",
            )
        seen.add(label)
        mode, weight = _mode_and_weight(m, sub, _output_override(overrides, task, label))
        kp = default_kp
        if (knode := m.get("kp")) is not None:
            kp = as_broadcast(knode, f"{sub}.kp", 1, True, "[1/s]")[0]
        cw = 1.0
        if (cw_node := m.get("conflict_weight")) is not None:
            cw = as_broadcast(cw_node, f"{sub}.conflict_weight", 1, True, "")[0]
            check_range(cw_node, f"{sub}.conflict_weight", [cw], "conflict_weights")
        out.append(OutputSpec(task, coord, joint, mode, weight, kp, cw, item.loc))
    return tuple(out)


def _check_output_kp(tasks: tuple[TaskSpec, ...], period: float) -> None:
    """An output's own kp against the controller's range, kp · period <= 1 (control.kp is
    checked where it is read)."""
    rng = parameter_range("kp")
    for ti, task in enumerate(tasks):
        for j, out in enumerate(task.outputs):
            if not rng.accepts(out.kp, 0, period):
                raise SpecError(
                    out.loc,
                    f"tasks[{ti}].outputs[{j}].kp",
                    f"{out.kp:g} is out of the controller's range",
                    f"{rng.text('kp')} (here, with period = {period:g} s: kp <= "
                    f"{rng.hi / period:g})",
                )


def _choice(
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


def _mode_and_weight(m: Mapping, key: str, override: str | None) -> tuple[Mode, float]:
    mode, mode_node = _choice(m, "mode", f"{key}.mode", Mode, "mode", _MODES)
    weight: float | None = None
    wnode = m.get("weight")
    if wnode is not None:
        weight = as_float(wnode, f"{key}.weight", "a number in [0, 1]")
        if not 0.0 <= weight <= 1.0:
            raise SpecError(
                wnode.loc, f"{key}.weight", f"{weight} is outside [0, 1]", "a number in [0, 1]"
            )
    if override is not None:
        try:
            mode, override_weight = parse_mode(override)
        except ValueError as exc:
            raise SpecError(mode_node.loc, f"{key}.mode (override)", str(exc)) from None
        # the override's weight, else the spec's for impedance; position/force imply theirs
        keep = weight if override_weight is None else override_weight
        weight = keep if mode is Mode.IMPEDANCE else None
    where = wnode.loc if wnode is not None else mode_node.loc
    if mode is Mode.POSITION:
        if weight not in (None, 0.0):
            raise SpecError(
                where,
                f"{key}.weight",
                f"position means w = 0, got {weight}",
                "omit it, or use mode impedance",
            )
        return mode, 0.0
    if mode is Mode.FORCE:
        if weight not in (None, 1.0):
            raise SpecError(
                where,
                f"{key}.weight",
                f"force means w = 1, got {weight}",
                "omit it, or use mode impedance",
            )
        return mode, 1.0
    if weight is None or math.isnan(weight) or not 0.0 < weight < 1.0:
        got = "none" if weight is None else str(weight)
        raise SpecError(
            where,
            f"{key}.weight",
            f"impedance needs 0 < w < 1, got {got}",
            "a number strictly between 0 and 1",
        )
    return mode, weight
