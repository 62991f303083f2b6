"""The manifest that travels with every generated controller: :class:`Manifest`.

Built once per emit from the model (:func:`manifest`), written beside the generated files as
``manifest.json`` and read back by every consumer (:func:`read_manifest`): the C API and
loader, the FMU's variables and controller, the CasADi controller, the runtime, the CLI and
the benchmarks. It holds the spec's identity, the signal table
(:class:`~itasc_spec.model.signals.Signal`: role, shape, labels and units per element, state,
valid range), the output rows, the tasks, the joints' limits, the start values and the start-up
closure's settings, the status bits and tolerances; a backend adds its own section (``target``
and e.g. ``c``, ``fmu``).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from itasc_spec import __version__
from itasc_spec.errors import ControllerError
from itasc_spec.model import Model, startup
from itasc_spec.model.layout import Row
from itasc_spec.model.signals import Role, Signal
from itasc_spec.model.status import HOLDS, JointLimits, Status, Tolerances
from itasc_spec.provenance import SpecLike, require_built_from
from itasc_spec.spec.schema import Mode

MANIFEST = "manifest.json"


def _limit(value: float | None) -> float | None:
    """A limit for JSON: null when there is none (±inf is not JSON)."""
    return None if value is None or not math.isfinite(value) else float(value)


def _row_json(r: Row) -> dict[str, Any]:
    return {
        "index": r.index,
        "task": r.task,
        "coord": r.coord,
        "joint": r.joint,
        "mode": r.mode.value,
        "weight": r.weight,
        "kp": r.kp,
        "conflict_weight": r.conflict_weight,
        "y_unit": r.y_unit,
        "tau_unit": r.tau_unit,
        "travel": r.travel,
        "range": None if r.range is None else list(r.range),
    }


def _row(d: Mapping[str, Any]) -> Row:
    return Row(
        index=int(d["index"]),
        task=d["task"],
        coord=d["coord"],
        joint=d["joint"],
        mode=Mode(d["mode"]),
        weight=float(d["weight"]),
        kp=float(d["kp"]),
        conflict_weight=float(d["conflict_weight"]),
        linear=d["y_unit"] == "m",
        travel=None if d.get("travel") is None else float(d["travel"]),
        range=None if d.get("range") is None else (float(d["range"][0]), float(d["range"][1])),
    )


@dataclass(frozen=True)
class TaskInfo:
    name: str
    o1: str
    o2: str
    vkc: tuple[tuple[str, str], ...]  # (primitive type, coordinate) from o1 to o2

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "o1": self.o1,
            "o2": self.o2,
            "vkc": [{"type": t, "coord": c} for t, c in self.vkc],
        }


@dataclass(frozen=True)
class JointInfo:
    """A movable joint and its limits (±inf: none; null in JSON)."""

    name: str
    kind: str
    lower: float
    upper: float
    effort: float  # [N·m|N]
    velocity: float  # [rad/s|m/s]
    acceleration: float = math.inf  # [rad/s²|m/s²] robot.acceleration_limits
    margin: float = 0.0  # [rad|m] robot.position_margins, kept from each position limit

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "lower": _limit(self.lower),
            "upper": _limit(self.upper),
            "effort": _limit(self.effort),
            "velocity": _limit(self.velocity),
            "acceleration": _limit(self.acceleration),
            "margin": self.margin,
        }

    @staticmethod
    def from_json(d: Mapping[str, Any]) -> JointInfo:
        def value(key: str, none: float) -> float:
            return none if d[key] is None else float(d[key])

        return JointInfo(
            d["name"],
            d["kind"],
            value("lower", -math.inf),
            value("upper", math.inf),
            value("effort", math.inf),
            value("velocity", math.inf),
            math.inf if d.get("acceleration") is None else float(d["acceleration"]),
            float(d.get("margin", 0.0)),
        )


@dataclass(frozen=True)
class StartupInfo:
    """The start-up closure's branch search (:mod:`itasc_spec.model.startup`)."""

    seeds: int
    iterations: int
    tol: float  # [m|rad]
    max_step: float  # [m|rad]

    def to_json(self) -> dict[str, Any]:
        return vars(self).copy()


@dataclass(frozen=True)
class Manifest:
    """Everything a backend or the runtime needs besides the step Function itself."""

    generator: str
    name: str
    spec: str  # the spec's file
    spec_sha256: str
    mode_overrides: tuple[str, ...]
    n_joints: int
    n_outputs: int
    n_tasks: int
    closure_iterations: int
    inputs: tuple[Signal, ...]
    outputs: tuple[Signal, ...]
    rows: tuple[Row, ...]  # the output rows (y_unit, tau_unit in JSON)
    tasks: tuple[TaskInfo, ...]
    joints: tuple[JointInfo, ...]
    robot: dict[str, str]  # urdf, tip
    nominal_q: tuple[float, ...]
    warm_start: tuple[float, ...]
    startup: StartupInfo
    defaults: dict[str, np.ndarray]  # the spec's parameter values, in their signals' shapes
    tolerances: Tolerances = field(default_factory=Tolerances)
    limits: bool = True  # solver.limits: qdot_d kept within the joint limits (model/sns.py)
    # what the backend that wrote it adds: "target", "function_file", "c", "fmu", ...
    sections: dict[str, Any] = field(default_factory=dict)

    # --- the signal table ------------------------------------------------------------------------

    def signal(self, name: str) -> Signal:
        for s in (*self.inputs, *self.outputs):
            if s.name == name:
                return s
        raise KeyError(f"{self.name} has no signal {name!r}")

    def of_role(self, *roles: Role) -> tuple[Signal, ...]:
        return tuple(s for s in (*self.inputs, *self.outputs) if s.role in roles)

    @property
    def step_inputs(self) -> tuple[Signal, ...]:
        """The inputs given at every step (measured signals and set-points), in order."""
        return tuple(s for s in self.inputs if s.role.per_step)

    @property
    def parameters(self) -> tuple[Signal, ...]:
        return self.of_role(Role.PARAMETER)

    @property
    def target(self) -> str | None:
        return self.sections.get("target")

    def joint_limits(self) -> JointLimits:
        tau = self.signal("tau_ext").plausible
        return JointLimits.of(
            np.array([j.lower for j in self.joints]),
            np.array([j.upper for j in self.joints]),
            np.array([j.velocity for j in self.joints]),
            self.tolerances,
            None if tau is None else np.array([hi for _, hi in tau]),
        )

    def __getitem__(self, key: str) -> Any:
        """The manifest as ``manifest.json`` has it (``data["joints"][0]["velocity"]``), for
        scripts that read the file's form; the attributes are the typed view."""
        return self._json[key]

    @functools.cached_property
    def _json(self) -> dict[str, Any]:
        return self.to_json()

    def with_sections(self, sections: Mapping[str, Any]) -> Manifest:
        return replace(self, sections={**self.sections, **sections})

    # --- JSON ------------------------------------------------------------------------------------

    def to_json(self) -> dict[str, Any]:
        return {
            "generator": self.generator,
            "name": self.name,
            "spec": self.spec,
            "spec_sha256": self.spec_sha256,
            "mode_overrides": list(self.mode_overrides),
            "n_joints": self.n_joints,
            "n_outputs": self.n_outputs,
            "n_tasks": self.n_tasks,
            "closure_iterations": self.closure_iterations,
            "limits": self.limits,
            "inputs": [s.to_json() for s in self.inputs],
            "outputs": [s.to_json() for s in self.outputs],
            "rows": [_row_json(r) for r in self.rows],
            "tasks": [t.to_json() for t in self.tasks],
            "joints": [j.to_json() for j in self.joints],
            "robot": dict(self.robot),
            "nominal_q": list(self.nominal_q),
            "warm_start": list(self.warm_start),
            "startup": self.startup.to_json(),
            "defaults": {k: v.tolist() for k, v in self.defaults.items()},
            "status": {
                "bits": {s.name: int(s.value) for s in Status.__members__.values()},
                "holds": int(HOLDS),
                "tolerances": self.tolerances.to_json(),
            },
            **self.sections,
        }

    @staticmethod
    def from_json(data: Mapping[str, Any]) -> Manifest:
        known = set(Manifest.__dataclass_fields__) - {"tolerances", "sections"} | {"status"}
        known.add("limits")
        return Manifest(
            generator=data["generator"],
            name=data["name"],
            spec=data["spec"],
            spec_sha256=data["spec_sha256"],
            mode_overrides=tuple(data["mode_overrides"]),
            n_joints=int(data["n_joints"]),
            n_outputs=int(data["n_outputs"]),
            n_tasks=int(data["n_tasks"]),
            closure_iterations=int(data["closure_iterations"]),
            inputs=tuple(Signal.from_json(s) for s in data["inputs"]),
            outputs=tuple(Signal.from_json(s) for s in data["outputs"]),
            rows=tuple(_row(r) for r in data["rows"]),
            tasks=tuple(
                TaskInfo(
                    t["name"], t["o1"], t["o2"], tuple((p["type"], p["coord"]) for p in t["vkc"])
                )
                for t in data["tasks"]
            ),
            joints=tuple(JointInfo.from_json(j) for j in data["joints"]),
            robot=dict(data["robot"]),
            nominal_q=tuple(float(v) for v in data["nominal_q"]),
            warm_start=tuple(float(v) for v in data["warm_start"]),
            startup=StartupInfo(
                int(data["startup"]["seeds"]),
                int(data["startup"]["iterations"]),
                float(data["startup"]["tol"]),
                float(data["startup"]["max_step"]),
            ),
            defaults={k: np.asarray(v, dtype=float) for k, v in data["defaults"].items()},
            tolerances=Tolerances.from_json(data["status"]["tolerances"]),
            limits=bool(data.get("limits", True)),
            sections={k: v for k, v in data.items() if k not in known},
        )

    def write(self, folder: Path) -> Path:
        """``folder/manifest.json``."""
        path = Path(folder) / MANIFEST
        text = json.dumps(self.to_json(), indent=2, ensure_ascii=False) + "\n"
        path.write_text(text, encoding="utf-8")
        return path


def read_manifest(
    folder: str | Path, target: str | None = None, spec: SpecLike | None = None
) -> Manifest:
    """The manifest of a generated folder; ControllerError if there is none, it cannot be read,
    or (``target`` given) another backend wrote the folder; with ``spec`` (the Spec, Model or
    spec file it is to run), a :class:`~itasc_spec.provenance.StaleBuild` if it was built from
    another version of it."""
    path = Path(folder) / MANIFEST
    try:
        data = Manifest.from_json(json.loads(path.read_text(encoding="utf-8")))
    except FileNotFoundError:
        raise ControllerError(f"{folder}: no {MANIFEST} (not a generated controller)") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ControllerError(f"{path}: not a manifest this version reads ({exc})") from None
    if target is not None and data.target != target:
        raise ControllerError(
            f"{folder} does not hold a {target} controller (manifest target {data.target})"
        )
    if spec is not None:
        require_built_from(path, data.spec_sha256, spec)
    return data


def manifest(model: Model, tolerances: Tolerances | None = None) -> Manifest:
    """The manifest of ``model`` (no backend section yet)."""
    spec = model.spec
    defaults = {k: np.atleast_1d(v).astype(float) for k, v in model.default_parameters().items()}
    return Manifest(
        generator=f"itasc_spec {__version__}",
        name=spec.name,
        spec=spec.source,
        spec_sha256=spec.sha256,
        mode_overrides=tuple(spec.overrides),
        n_joints=model.n,
        n_outputs=model.m,
        n_tasks=model.n_tasks,
        closure_iterations=spec.solver.closure_iterations,
        inputs=model.inputs,
        outputs=model.outputs,
        rows=model.rows,
        tasks=tuple(
            TaskInfo(t.name, t.o1, t.o2, tuple((p.type.value, p.coord) for p in t.vkc))
            for t in spec.loop_tasks  # the loops: χ_f, J_vkc, closure_residual are over these
        ),
        joints=tuple(
            JointInfo(
                j.name, j.kind, j.lower, j.upper, j.effort, j.velocity, j.acceleration, j.margin
            )
            for j in spec.robot.joints
        ),
        robot={"urdf": spec.robot.urdf_name, "tip": spec.robot.tip},
        nominal_q=tuple(float(v) for v in spec.robot.nominal_q),
        warm_start=tuple(float(v) for v in model.warm_start()),
        startup=StartupInfo(model.startup_seeds, startup.ITERATIONS, startup.TOL, startup.MAX_STEP),
        defaults=defaults,
        tolerances=tolerances or Tolerances(),
        limits=spec.solver.limits,
    )
