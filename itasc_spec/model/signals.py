"""The signal table: every input and output of the step Function, described once.

A :class:`Kind` says what a signal is, whatever the spec: its :class:`Role` (measured input,
set-point, carried state, run-time parameter, output, diagnostic), its axes (``joint``,
``output``, ``feature``, ``task`` — the loop tasks, those with a VKC — or a fixed size), its
unit and description, the controller state it carries (``q_cmd_next`` → ``q_cmd``, ``chi_f`` →
the warm start ``chi_f_guess``, ``qdot_d`` → ``qdot_d_prev``), the range of values it may take,
and how each element is labelled and measured. :data:`KINDS` lists them in the step Function's
order. For one spec, :func:`signals` gives each a :class:`Signal`: its shape, the label and
:class:`~itasc_spec.model.units.Unit` of every element (column-major), and for a parameter its
valid range, for a measured input or set-point its plausible range per element
(:mod:`itasc_spec.model.plausibility`). The manifest carries these to every backend.

To add an output: compute it in :mod:`itasc_spec.model.step` and add its :class:`Kind` here;
the C structs, the FMU variables and the runtime's logs follow from the table.
"""

from __future__ import annotations

import enum
import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from itasc_spec.model.layout import Layout, compliant_objects
from itasc_spec.model.plausibility import Bounds, input_bounds
from itasc_spec.model.units import Unit
from itasc_spec.ranges import Range, parameter_range
from itasc_spec.spec.schema import Spec


class Role(enum.Enum):
    """What a signal is to a controller."""

    MEASURED = "measured"  # read from the robot every period (q, tau_ext)
    SETPOINT = "setpoint"  # given every period (y_d, y_d_dot, tau_y_d, tau_y_d_dot)
    STATE = "state"  # carried by the controller from one step's outputs to the next's inputs
    PARAMETER = "parameter"  # set between steps, range-checked (w, kp, ..., compliances)
    OUTPUT = "output"  # a step's result (q_cmd_next, qdot_d, y, C_y, ...)
    DIAGNOSTIC = "diagnostic"  # for checks and logs (J_vkc, A, the singularity measures)

    @property
    def is_input(self) -> bool:
        return self in (Role.MEASURED, Role.SETPOINT, Role.STATE, Role.PARAMETER)

    @property
    def per_step(self) -> bool:
        """Given anew at every step (the fields of a C ``NAME_inputs``, the FMU's inputs)."""
        return self in (Role.MEASURED, Role.SETPOINT)


# ---- the table ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Kind:
    """What one signal is, for any spec."""

    name: str  # for a per-object parameter, a pattern: "compliance_{}"
    role: Role
    axes: tuple[str | int, ...]  # per dimension; () is a scalar
    unit: str  # the unit in brief, e.g. "rad|m": rad for revolute joints, m for prismatic ones
    description: str
    # each element's unit: along the signal's axis (Layout.vector: "q", "q/s", "tau/q", "1", …;
    # None: none), or a matrix's own rule (Layout.MATRICES: "c_y", "a", "j_vkc", "compliance")
    element: str | None
    state: str | None = None  # the controller state this signal is, or is carried into

    def matches(self, name: str) -> bool:
        if "{}" not in self.name:
            return name == self.name
        head, tail = self.name.split("{}")
        return name.startswith(head) and name.endswith(tail) and len(name) > len(head + tail)


M, S, ST, P = Role.MEASURED, Role.SETPOINT, Role.STATE, Role.PARAMETER
OUT, D = Role.OUTPUT, Role.DIAGNOSTIC
J, Y, F, T = ("joint",), ("output",), ("feature",), ("task",)

# fmt: off
KINDS: tuple[Kind, ...] = (
    # inputs, in the step Function's order
    Kind("q", M, J, "rad|m", "measured joint positions", "q"),
    Kind("q_cmd", ST, J, "rad|m", "joint command of the previous step (state)", "q", "q_cmd"),
    Kind("tau_ext", M, J, "N·m|N", "external joint torques acting on the robot", "tau"),
    Kind("chi_f_guess", ST, F, "m|rad", "warm start of the feature coordinates", "chi", "chi_f"),
    Kind("qdot_d_prev", ST, J, "rad/s|m/s",
         "joint velocity of the previous step's command (state; 0 at start and after a hold)",
         "q/s", "qdot_d"),
    Kind("y_d", S, Y, "m|rad", "desired outputs", "y"),
    Kind("y_d_dot", S, Y, "m/s|rad/s", "desired output velocities", "y/s"),
    Kind("tau_y_d", S, Y, "N|N·m", "desired generalised forces on the environment", "tau"),
    Kind("tau_y_d_dot", S, Y, "N/s|N·m/s", "their time derivatives", "tau/s"),
    Kind("w", P, Y, "1", "mode weights of eq. 24: 0 position, (0,1) impedance, 1 force", "1"),
    Kind("kp", P, Y, "1/s", "feedback gains K_p", "1/s"),
    Kind("conflict_weights", P, Y, "1", "W_y of the solver", "1"),
    Kind("joint_stiffness", P, J, "N·m/rad|N/m", "K_q of the joint impedance (eq. 12)",
         "tau/q"),
    Kind("joint_weights", P, J, "1", "W_q of the solver", "1"),
    Kind("damping", P, (), "1", "solver damping λ", "1"),
    Kind("period", P, (), "s", "controller period", "s"),
    Kind("compliance_{}", P, (6, 6), "m/N|rad/(N·m)",
         "compliance of object '{}', expressed/applied in its frame", "compliance"),
    # outputs, in the step Function's order
    Kind("qdot_d", OUT, J, "rad/s|m/s",
         "desired joint velocities (eq. 8, within the joint limits: SNS)", "q/s", "qdot_d"),
    Kind("q_cmd_next", OUT, J, "rad|m", "joint command q_cmd + period·qdot_d", "q", "q_cmd"),
    Kind("chi_f", OUT, F, "m|rad", "feature coordinates after loop closure", "chi", "chi_f"),
    Kind("closure_residual", OUT, T, "m|rad", "‖loop-closure error‖ per task", None),  # no unit
    Kind("y", OUT, Y, "m|rad", "outputs", "y"),
    Kind("ydot_d", OUT, Y, "m/s|rad/s", "desired output velocities of eq. 25", "y/s"),
    Kind("tau_y", OUT, Y, "N|N·m", "generalised forces exerted on the environment", "tau"),
    Kind("C_y", OUT, ("output", "output"), "m/N|rad/(N·m)", "output compliance", "c_y"),
    Kind("J_vkc", D, ("feature", 6), "m|rad",
         "VKC body Jacobians, stacked per task (J_f = −J_vkc)", "j_vkc"),
    Kind("A", D, ("output", "joint"), "1", "A = C_q − C_f J_f⁻¹ J_q of eq. 8", "a"),
    Kind("jf_ratio", D, T, "1",
         "Hadamard ratio |det J_f| / prod of its column norms, per task: 1 orthogonal, 0 singular",
         "1"),
    Kind("a_ratio", D, (), "1",
         "Hadamard ratio sqrt(det G / prod G_ii) of the rows of A, G = A W_q^-1 A^T: 0 singular",
         "1"),
    Kind("task_scale", OUT, (), "1",
         "task scaling s of the joint limit handling: 1 the whole of ydot_d, < 1 slowed along "
         "its direction so that every joint stays within its bounds", "1"),
    Kind("saturation", OUT, J, "1",
         "per joint: +1 held at its upper velocity bound, -1 at its lower, 0 free", "1"),
    Kind("ydot_cut", OUT, Y, "m/s|rad/s",
         "output velocity the travel bounds took from the force branch (CONTACT_LOST)", "y/s"),
)
# fmt: on
del M, S, ST, P, OUT, D, J, Y, F, T

STEP_INPUTS: tuple[str, ...] = tuple(k.name for k in KINDS if k.role.per_step)
STATES: tuple[str, ...] = tuple(k.state for k in KINDS if k.role is Role.STATE and k.state)


def kind(name: str) -> Kind:
    """The :class:`Kind` of the signal ``name`` (``compliance_table`` → ``compliance_{}``)."""
    for k in KINDS:
        if k.matches(name):
            return k
    raise KeyError(f"no signal {name!r} in the signal table")


def state_input(state: str) -> str:
    """The step input that feeds the controller state ``state`` (q_cmd, chi_f_guess)."""
    return next(k.name for k in KINDS if k.role is Role.STATE and k.state == state)


def state_output(state: str) -> str:
    """The step output that becomes the controller state ``state`` (q_cmd_next, chi_f)."""
    return next(k.name for k in KINDS if k.role is Role.OUTPUT and k.state == state)


def published_name(name: str) -> str:
    """The name a controller publishes an output under: the state it becomes (``q_cmd_next`` is
    the next ``q_cmd``), else its own."""
    k = kind(name)
    return k.state if k.role is Role.OUTPUT and k.state else name


def output_of_published(name: str) -> str:
    """The step output published as ``name`` (:func:`published_name` inverted)."""
    for k in KINDS:
        if k.role is Role.OUTPUT and published_name(k.name) == name:
            return k.name
    return name


# ---- one spec's signals ------------------------------------------------------------------------


@dataclass(frozen=True)
class Signal:
    """One input or output of one spec's step Function."""

    name: str
    role: Role
    shape: tuple[int, int]
    axes: tuple[str | int, ...]
    unit: str
    description: str
    state: str | None
    range: Range | None  # a parameter's valid range (itasc_spec.ranges); None: any finite value
    labels: tuple[str, ...]  # per element, column-major
    units: tuple[Unit | None, ...]  # per element, column-major
    # a per-step input's plausible range, per element (lo, hi; ±inf: none), from the spec
    # (itasc_spec.model.plausibility); None: checked through A by the status rules, or not at all
    plausible: Bounds | None = None

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]

    @property
    def scalar(self) -> bool:
        """Declared as one number (no axis): ``damping``, ``period``, ``a_ratio``."""
        return not self.axes and self.shape == (1, 1)

    @property
    def published(self) -> str:
        """The name a controller gives it (:func:`published_name`)."""
        return self.state if self.role is Role.OUTPUT and self.state else self.name

    def flatten(self, value: Any) -> np.ndarray:
        """:func:`flatten` to this signal's shape."""
        return flatten(value, self.shape, self.name)

    def shaped(self, flat: np.ndarray) -> np.ndarray:
        """:func:`shaped` to this signal's shape."""
        return shaped(flat, self.shape)

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "shape": list(self.shape),
            "unit": self.unit,
            "description": self.description,
            "role": self.role.value,
            "axes": list(self.axes),
            "state": self.state,
            "range": None if self.range is None else vars(self.range).copy(),
            "labels": list(self.labels),
            "units": [None if u is None else u.name for u in self.units],
            "plausible": None
            if self.plausible is None
            else [[_end(lo), _end(hi)] for lo, hi in self.plausible],
        }

    @staticmethod
    def from_json(data: Mapping[str, Any]) -> Signal:
        return Signal(
            name=data["name"],
            role=Role(data["role"]),
            shape=(int(data["shape"][0]), int(data["shape"][1])),
            axes=tuple(data["axes"]),
            unit=data["unit"],
            description=data["description"],
            state=data["state"],
            range=None if data["range"] is None else Range(**data["range"]),
            labels=tuple(data["labels"]),
            units=tuple(None if u is None else _parse_unit(u) for u in data["units"]),
            plausible=None
            if data.get("plausible") is None
            else tuple(
                (-math.inf if lo is None else float(lo), math.inf if hi is None else float(hi))
                for lo, hi in data["plausible"]
            ),
        )


def _end(x: float) -> float | None:
    """An end of a range for JSON: null when there is none (±inf is not JSON)."""
    return float(x) if math.isfinite(x) else None


def flatten(value: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    """``value`` (of ``shape``, or flat) as a flat column-major float array, the layout of every
    backend's buffers; ValueError naming ``name`` if it does not fit."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 2:
        if arr.shape != tuple(shape):
            raise ValueError(f"{name}: shape {arr.shape}, expected {tuple(shape)}")
        return arr.ravel(order="F")
    flat = arr.ravel()
    if flat.size != shape[0] * shape[1]:
        raise ValueError(f"{name}: {flat.size} values, expected shape {tuple(shape)}")
    return flat


def shaped(flat: Any, shape: tuple[int, int]) -> np.ndarray:
    """A flat column-major array as a value of ``shape``: a copy, 1-D for a column."""
    flat = np.asarray(flat)
    return flat.reshape(shape, order="F").copy() if shape[1] > 1 else flat.copy()


@functools.lru_cache(maxsize=256)
def _parse_unit(name: str) -> Unit:
    return Unit.parse(name)


def _signal(k: Kind, layout: Layout, fill: str = "", plausible: Bounds | None = None) -> Signal:
    name = k.name.format(fill) if fill else k.name
    dims = [layout.size(a) for a in k.axes]
    shape = (dims[0], dims[1]) if len(dims) == 2 else (dims[0], 1) if dims else (1, 1)
    labels, units = [], []
    for e in range(shape[0] * shape[1]):
        label, unit = layout.element(k.axes, k.element, e % shape[0], e // shape[0])
        labels.append(label)
        units.append(unit)
    return Signal(
        name=name,
        role=k.role,
        shape=shape,
        axes=k.axes,
        unit=k.unit,
        description=k.description.format(fill) if fill else k.description,
        state=k.state,
        range=parameter_range(name) if k.role is Role.PARAMETER else None,
        labels=tuple(labels),
        units=tuple(units),
        plausible=plausible,
    )


def signals(spec: Spec) -> tuple[tuple[Signal, ...], tuple[Signal, ...]]:
    """(inputs, outputs) of the step Function of ``spec``, in its order."""
    layout = Layout.of(spec)
    bounds = input_bounds(spec)
    inputs: list[Signal] = []
    outputs: list[Signal] = []
    for k in KINDS:
        if not k.role.is_input:
            outputs.append(_signal(k, layout))
        elif "{}" in k.name:
            inputs += [_signal(k, layout, obj) for obj in compliant_objects(spec)]
        else:
            inputs.append(_signal(k, layout, plausible=bounds.get(k.name)))
    return tuple(inputs), tuple(outputs)


def by_name(table: Sequence[Signal]) -> dict[str, Signal]:
    return {s.name: s for s in table}
