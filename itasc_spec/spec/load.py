"""Load and validate a YAML task spec into :class:`~itasc_spec.spec.schema.Spec`.

Every independent error is found in one run (:mod:`itasc_spec.spec.collect`) and raised
together, in file order; the parts are read by :mod:`~itasc_spec.spec.robot`,
:mod:`~itasc_spec.spec.objects`, :mod:`~itasc_spec.spec.tasks` and :mod:`~itasc_spec.spec.modes`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping as AbcMapping
from dataclasses import replace
from pathlib import Path

from itasc_spec.errors import Location, SpecError
from itasc_spec.ranges import parameter_range
from itasc_spec.spec.collect import Errors
from itasc_spec.spec.modes import check_overrides_used
from itasc_spec.spec.names import NAME_VALID, function_name
from itasc_spec.spec.objects import objects as read_objects
from itasc_spec.spec.reader import (
    Mapping,
    as_broadcast,
    as_float,
    as_int,
    as_str,
    check_range,
    type_name,
)
from itasc_spec.spec.robot import robot as read_robot
from itasc_spec.spec.schema import (
    DEFAULT_MOTION_RATIO,
    ControlSpec,
    RuntimeSpec,
    SolverSpec,
    Spec,
    TaskSpec,
)
from itasc_spec.spec.tasks import tasks as read_tasks
from itasc_spec.spec.yaml_source import Node, key_locations, read_yaml

DEFAULT_KP = 2.0  # [1/s]
DEFAULT_DAMPING = 0.01
DEFAULT_CLOSURE_ITERATIONS = 4
DEFAULT_PERIOD = 0.001  # [s], the LWR's FRI at 1 kHz
HERTZ_LIKE = (10.0, 1e5)  # [s] a "period" in here is a rate in Hz (10 Hz to 100 kHz)
TOP_KEYS = ("name", "description", "robot", "objects", "tasks", "solver", "control", "runtime")


def load_spec(
    path: str | Path, overrides: AbcMapping[str, str] | None = None, limits: bool | None = None
) -> Spec:
    """Read, validate and freeze a spec. ``overrides`` maps an output to a mode, e.g.
    ``{"h": "force", "cyl.theta": "impedance:0.5"}``; see :func:`~itasc_spec.spec.modes.parse_mode`.
    ``limits`` overrides ``solver.limits`` (a spec loaded so has its own sha256, as with modes).

    Raises a :class:`SpecError` (a :class:`~itasc_spec.errors.SpecErrors` if there are several)."""
    path = Path(path)
    overrides = overrides or {}
    root, text = read_yaml(path)
    if not isinstance(root.value, dict):
        raise SpecError(
            root.loc,
            "spec",
            f"expected a mapping, got {type_name(root.value)}",
            "a YAML mapping with name, robot and tasks",
        )
    errors = Errors()
    top = Mapping(root, "", TOP_KEYS, errors)
    name = errors.attempt(lambda: function_name(top.require("name", NAME_VALID)))
    robot_node = errors.attempt(top.require, "robot", "a mapping with urdf, tip, ...")
    robot = (
        None if robot_node is None else errors.attempt(read_robot, robot_node, path.parent, errors)
    )
    found = errors.attempt(read_objects, top.get("objects"), errors)
    objects, object_names, all_named = found if found is not None else ((), [], False)
    control = errors.attempt(_control, top.get("control"), errors)
    tasks = errors.attempt(
        lambda: read_tasks(
            top.require("tasks", "a list of tasks"),
            robot,
            object_names if all_named else None,
            DEFAULT_KP if control is None else control[1],
            overrides,
            errors,
        )
    )
    if tasks is not None and control is not None and control[2]:
        _check_output_kp(tasks, control[0].period, key_locations(root), errors)
    n = None if robot is None else len(robot.joints)
    solver = errors.attempt(_solver, top.get("solver"), n, errors)
    runtime = errors.attempt(_runtime, top.get("runtime"), path.parent, errors)
    if not errors.found and tasks is not None:  # the outputs are all known
        pairs = [(t.name, o.name) for t in tasks for o in t.outputs]
        errors.attempt(check_overrides_used, overrides, pairs, path)
    errors.raise_any()
    assert name and robot and tasks is not None and control and solver
    digest = hashlib.sha256(text.encode("utf-8"))
    # the robot's URDF too: joint limits and link offsets edited after a build are a stale build
    digest.update(b"\0urdf\0" + Path(robot.urdf).read_bytes())
    for key in sorted(overrides.items()):
        digest.update(repr(key).encode())
    applied = [f"{k}={v}" for k, v in sorted(overrides.items())]
    if limits is not None:
        digest.update(repr(("solver.limits", limits)).encode())
        applied.append(f"solver.limits={'on' if limits else 'off'}")
        solver = replace(solver, limits=limits)
    return Spec(
        name=name,
        source=str(path),
        sha256=digest.hexdigest(),
        robot=robot,
        objects=objects,
        tasks=tasks,
        solver=solver,
        control=control[0],
        overrides=tuple(applied),
        runtime=runtime or RuntimeSpec(),
        locations=key_locations(root),
    )


def _positive(
    node: Node | None,
    key: str,
    default: float,
    unit: str,
    errors: Errors,
    name: str,
    period: float = 1.0,
) -> float:
    """One positive number, within the controller's range of parameter ``name``."""
    if node is None:
        return default
    value = errors.attempt(as_broadcast, node, key, 1, True, unit)
    if value is None:
        return default
    if name == "period" and HERTZ_LIKE[0] <= value[0] <= HERTZ_LIKE[1]:
        errors.add(
            SpecError(
                node.loc,
                key,
                f"a period of {value[0]:g} s looks like a rate in Hz: {value[0]:g} Hz is a "
                f"period of {1 / value[0]:.4g} s",
                f"the period in seconds; the controller's range: {parameter_range(name).text()}",
            )
        )
        return value[0]
    errors.attempt(check_range, node, key, [value[0]], name, period)
    return value[0]


def _control(node: Node | None, errors: Errors) -> tuple[ControlSpec, float, bool]:
    """(control, its kp, whether the period is valid: kp · period is checked only then)."""
    if node is None:
        return ControlSpec(DEFAULT_PERIOD), DEFAULT_KP, True
    m = Mapping(node, "control", ("period", "kp"), errors)
    before = len(errors)
    period = _positive(m.get("period"), "control.period", DEFAULT_PERIOD, "[s]", errors, "period")
    if len(errors) > before:  # kp · period against a wrong period would be a second error
        return ControlSpec(period), DEFAULT_KP, False
    kp = _positive(m.get("kp"), "control.kp", DEFAULT_KP, "[1/s]", errors, "kp", period)
    return ControlSpec(period), kp, True


def _check_output_kp(
    tasks: tuple[TaskSpec, ...], period: float, written: AbcMapping[str, Location], errors: Errors
) -> None:
    """The kp an output writes against the controller's range, kp · period <= 1 (control.kp,
    which the others take, is checked where it is read); each one out of range is an error."""
    rng = parameter_range("kp")
    for ti, task in enumerate(tasks):
        for j, out in enumerate(task.outputs):
            key = f"tasks[{ti}].outputs[{j}].kp"
            if key in written and not rng.accepts(out.kp, 0, period):
                errors.add(
                    SpecError(
                        written[key],
                        key,
                        f"{out.kp:g} is out of the controller's range",
                        f"{rng.text('kp')} (here, with period = {period:g} s: kp <= "
                        f"{rng.hi / period:g})",
                    )
                )


def _damping(node: Node) -> float:
    damping = as_float(node, "solver.damping", "a number >= 0")
    if damping < 0:
        raise SpecError(node.loc, "solver.damping", f"must be >= 0, got {damping}", "a number >= 0")
    check_range(node, "solver.damping", [damping], "damping")
    return damping


def _solver(node: Node | None, n: int | None, errors: Errors) -> SolverSpec:
    """``n`` None: the robot's chain is unknown, joint_weights cannot be checked."""
    weights: tuple[float, ...] = (1.0,) * (n or 0)
    damping, iters = DEFAULT_DAMPING, DEFAULT_CLOSURE_ITERATIONS
    if node is None:
        return SolverSpec(weights, damping, iters)
    keys = ("joint_weights", "damping", "closure_iterations", "limits", "motion_ratio")
    m = Mapping(node, "solver", keys, errors)
    if (wnode := m.get("joint_weights")) is not None and n is not None:
        read = errors.attempt(as_broadcast, wnode, "solver.joint_weights", n, True, "")
        if read is not None:
            errors.attempt(check_range, wnode, "solver.joint_weights", read, "joint_weights")
            weights = read
    if (dnode := m.get("damping")) is not None:
        value = errors.attempt(_damping, dnode)
        damping = damping if value is None else value
    if (inode := m.get("closure_iterations")) is not None:
        iters = errors.attempt(as_int, inode, "solver.closure_iterations", 1, 50) or iters
    limits = True
    if (lnode := m.get("limits")) is not None:
        read_limits = errors.attempt(_on_off, lnode, "solver.limits")
        limits = limits if read_limits is None else read_limits
    ratio = DEFAULT_MOTION_RATIO
    if (rnode := m.get("motion_ratio")) is not None:
        ratio = errors.attempt(_motion_ratio, rnode) or ratio
    return SolverSpec(weights, damping, iters, limits, ratio)


def _motion_ratio(node: Node) -> float:
    valid = "a number from 1 to 1e6 (default 10)"
    value = as_float(node, "solver.motion_ratio", valid)
    if not 1.0 <= value <= 1e6:
        raise SpecError(node.loc, "solver.motion_ratio", f"{value} is outside 1 .. 1e6", valid)
    return value


def _on_off(node: Node, key: str) -> bool:
    """``on``/``off`` (YAML reads them, and true/false, yes/no, as booleans)."""
    value = node.value
    if isinstance(value, str) and value.lower() in ("on", "off"):
        return value.lower() == "on"
    if not isinstance(value, bool):
        raise SpecError(node.loc, key, f"expected on or off, got {value!r}", "on, off")
    return value


def _runtime(node: Node | None, spec_dir: Path, errors: Errors) -> RuntimeSpec:
    """``runtime: {mjcf: PATH}``: an MJCF of the robot for the simulator, relative to the
    spec's folder (the compiler does not read it; its joints are checked when it is loaded)."""
    if node is None:
        return RuntimeSpec()
    m = Mapping(node, "runtime", ("mjcf",), errors)
    mjcf = None
    if (mnode := m.get("mjcf")) is not None:
        valid = "a path to an MJCF file of the robot, relative to the spec's folder"
        name = as_str(mnode, "runtime.mjcf", valid)
        path = Path(name) if Path(name).is_absolute() else (spec_dir / name)
        try:
            is_file = path.is_file()
        except (OSError, ValueError):
            is_file = False
        if not is_file:
            raise SpecError(mnode.loc, "runtime.mjcf", f"no such file '{name}'", valid)
        mjcf = str(path.resolve())
    return RuntimeSpec(mjcf)
