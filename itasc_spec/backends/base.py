"""The contract between the compiler, its backends and whoever runs a generated controller.

A :class:`Backend` emits a model into a folder (its files and ``manifest.json``, moved into
place only when complete) and opens a built folder as a :class:`Controller`. A controller
keeps its state between steps as the real thing does (the joint command q_cmd and the feature
coordinates χ_f, the warm start of the next closure) and offers

- ``reset(q0)``: q_cmd = q0 and the loop closed at q0 by the start-up closure (the model's
  branch search, :mod:`itasc_spec.model.startup`), the parameters kept, as ``NAME_init`` does
  it; returns the outputs at that state;
- ``step(q, tau_ext, y_d, y_d_dot, tau_y_d, tau_y_d_dot)``: one period under the status and
  hold rules of :mod:`itasc_spec.model.status`, the outputs by name and ``status``;
- ``set_parameters(params)``: run-time parameters by name, refused (:class:`ParameterError`,
  nothing changed) outside their valid range;
- ``status``: the last step's :class:`~itasc_spec.model.status.Status`;
- ``batch(steps)``: preallocated rows of inputs and outputs stepped in place (:class:`Batch`).

See ``backends/README.md`` for the steps to add a backend.
"""

from __future__ import annotations

import argparse
import functools
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from itasc_spec.backends.staging import staged_dir
from itasc_spec.errors import Location, ParameterError, SpecError
from itasc_spec.manifest import MANIFEST, Manifest, manifest
from itasc_spec.model import Model
from itasc_spec.model.signals import STEP_INPUTS, kind
from itasc_spec.model.status import HOLDS, Status, StepRules
from itasc_spec.provenance import SpecLike
from itasc_spec.ranges import first_refusal

# ---- the controller ----------------------------------------------------------------------------


class Batch(Protocol):
    """``steps`` rows of step inputs and outputs and the step on a row.

    ``inputs`` has the fields :data:`~itasc_spec.model.signals.STEP_INPUTS`; ``outputs`` one
    field per step-Function output (flat, column-major) and, if the backend reports one,
    ``status``; ``shapes`` gives every field's (rows, cols). ``outputs`` may be allocated by the
    first step."""

    inputs: np.ndarray
    outputs: np.ndarray
    shapes: dict[str, tuple[int, int]]

    def step(self, k: int) -> int: ...


class Controller(Protocol):
    """One instance of a generated controller (see the module doc)."""

    status: Status

    def reset(self, q0: Any, chi_f: Any = None) -> dict[str, np.ndarray]: ...

    def set_parameters(self, params: Mapping[str, Any]) -> None: ...

    def step(self, q: Any, *inputs: Any) -> dict[str, np.ndarray]:
        """q, tau_ext, y_d, y_d_dot, tau_y_d, tau_y_d_dot (STEP_INPUTS; by name too, missing
        ones zero) → the outputs by name (vectors 1-D, matrices 2-D) and ``status``."""
        ...

    def batch(self, steps: int) -> Batch: ...


class ControllerBase(ABC):
    """What the controllers whose step can also be evaluated stateless share (CasADi, C): the
    start-up closure in :meth:`reset`, parameter checks, a generic batch. A backend implements
    :meth:`evaluate` and :meth:`set_state`; one whose controller closes the loop itself (the
    FMU, in ``NAME_init``) implements :class:`Controller` directly."""

    manifest: Manifest
    status: Status = Status.OK

    def reset(self, q0: Any, chi_f: Any = None) -> dict[str, np.ndarray]:
        """q_cmd = q0 and χ_f with the loop closed at q0 by the start-up closure
        (:meth:`close_loop`), or ``chi_f`` as given (a state saved before); the parameters are
        kept. As ``NAME_init``: one step is evaluated at the closed loop for the status, and if
        a loop did not close or that step is held (CLOSURE_NOT_CONVERGED, NONFINITE_RESULT),
        χ_f is the spec's warm start (the steps will say so). Returns the outputs at the initial
        state as a held step gives them (q_cmd_next = q0, zero velocities, the geometry at q0:
        its ``y`` is the set-point that holds still) and ``status``. ParameterError (nothing
        changed) for a non-finite q0."""
        data = self.manifest
        q = data.signal("q").flatten(q0)
        if not np.isfinite(q).all():
            raise ParameterError(f"{data.name}: q0 must be finite, got {q.tolist()}")
        status = Status.OK
        if chi_f is not None:
            chi = data.signal("chi_f_guess").flatten(chi_f)
        else:
            chi, closed = self.close_loop(q)
            if not closed:
                status = Status.CLOSURE_NOT_CONVERGED
        out = self.evaluate(q=q, q_cmd=q, chi_f_guess=chi, **self.parameters)
        rules = self.step_rules
        flat = np.concatenate([np.ravel(out[s.name], order="F") for s in data.outputs])
        status |= rules.check(flat)
        if chi_f is None and status & HOLDS:
            chi = np.asarray(data.warm_start, dtype=float)
        self.set_state(q, chi)
        rules.hold(flat, {"q_cmd": q, "chi_f_guess": chi})
        self.status = Status(status)
        start = {s.name: s.shaped(flat[rules.slices[s.name]]) for s in data.outputs}
        start["status"] = np.array(int(status))
        return start

    @abstractmethod
    def close_loop(self, q: np.ndarray) -> tuple[np.ndarray, bool]:
        """(χ_f, closed): the start-up closure at ``q`` from the spec's warm start, the model's
        branch search (:func:`itasc_spec.model.startup.search`, or ``NAME_close_loop``, its C
        form); closed: every task's loop closed (else those tasks keep the warm start)."""

    @functools.cached_property
    def step_rules(self) -> StepRules:
        """The status and hold rules over this controller's outputs."""
        data = self.manifest
        return StepRules(
            data.outputs, data.tolerances, data.joint_limits(), data.step_inputs, data.parameters
        )

    @abstractmethod
    def evaluate(self, **inputs: Any) -> Mapping[str, np.ndarray]:
        """The step Function itself, stateless: named inputs (missing ones zero) → outputs."""

    @abstractmethod
    def set_state(self, q_cmd: np.ndarray, chi_f: np.ndarray) -> Any:
        """Overwrite the carried state; ParameterError (nothing changed) if refused."""

    @property
    @abstractmethod
    def parameters(self) -> dict[str, np.ndarray]:
        """The run-time parameters in use, by name, in their signals' shapes."""

    @abstractmethod
    def set_parameters(self, params: Mapping[str, Any]) -> None:
        """Parameters by name; ParameterError (nothing changed) if one is refused."""

    def step(
        self,
        q: Any,
        tau_ext: Any = None,
        y_d: Any = None,
        y_d_dot: Any = None,
        tau_y_d: Any = None,
        tau_y_d_dot: Any = None,
    ) -> dict[str, np.ndarray]:
        """One period: the outputs by name (vectors 1-D, matrices 2-D) and ``status``; inputs
        not given are zero."""
        return self.step_inputs((q, tau_ext, y_d, y_d_dot, tau_y_d, tau_y_d_dot))

    @abstractmethod
    def step_inputs(self, values: tuple[Any, ...]) -> dict[str, np.ndarray]:
        """:meth:`step` on the values of STEP_INPUTS, in their order (None: zero)."""

    def batch(self, steps: int) -> Batch:
        """Preallocated rows for ``steps`` calls of :meth:`step` (a backend may do better)."""
        return GenericBatch(self, steps, self.manifest.n_joints, self.manifest.n_outputs)

    def check_parameters(
        self, params: Mapping[str, Any], period_fixed: bool = True
    ) -> dict[str, np.ndarray]:
        """``params`` flattened column-major and checked, all together with the parameters in
        use, against the ranges of :mod:`itasc_spec.ranges` (as the C capsule and the FMU check
        them): KeyError for an unknown name, ParameterError for a wrong size, a value out of
        its range, or (``period_fixed``) another period; both before anything is changed."""
        table = {s.name: s for s in self.manifest.parameters}
        new: dict[str, np.ndarray] = {}
        for name, value in params.items():
            signal = table.get(name)
            if signal is None:
                valid = ", ".join(table)
                raise KeyError(
                    f"{self.manifest.name} has no parameter {name!r}; parameters: {valid}"
                )
            try:
                new[name] = signal.flatten(value)
            except ValueError as exc:
                raise ParameterError(str(exc)) from None
        current = {k: np.ravel(v, order="F") for k, v in self.parameters.items()}
        if period_fixed and "period" in new and new["period"][0] != current["period"][0]:
            raise ParameterError(
                f"{self.manifest.name}: period = {new['period'][0]!r} refused: the period is "
                f"fixed ({current['period'][0]!r} s); nothing was changed"
            )
        refused = first_refusal(current | new)
        if refused is not None:
            bad, index, x, why = refused
            raise ParameterError(f"{bad}[{index}] = {x!r} refused: {why}; nothing was changed")
        return new


def _input_dtype(n: int, m: int) -> np.dtype[Any]:
    sizes = {"joint": n, "output": m}
    return np.dtype([(name, np.float64, (sizes[str(kind(name).axes[0])],)) for name in STEP_INPUTS])


class GenericBatch:
    """A :class:`Batch` over any controller's ``step``: row views in, its outputs copied into
    the row (the output fields are made from the first step's outputs)."""

    def __init__(self, controller: Any, steps: int, n: int, m: int) -> None:
        self.controller = controller
        self.steps = int(steps)
        self.inputs = np.zeros(self.steps, _input_dtype(n, m))
        self.outputs = np.zeros(0)
        self.shapes: dict[str, tuple[int, int]] = {
            name: (self.inputs.dtype[name].shape[0], 1) for name in STEP_INPUTS
        }
        self._columns = [self.inputs[name] for name in STEP_INPUTS]

    def step(self, k: int) -> int:
        if not 0 <= k < self.steps:
            raise IndexError(f"step {k} outside the batch of {self.steps}")
        out = self.controller.step(*(c[k] for c in self._columns))
        if self.outputs.size == 0:
            self._allocate(out)
        row = self.outputs[k]
        for name, value in out.items():
            if name == "status":
                row["status"] = int(np.asarray(value).ravel()[0])
            else:
                row[name] = np.ravel(value, order="F")
        return int(row["status"]) if "status" in out else 0

    def _allocate(self, out: Mapping[str, np.ndarray]) -> None:
        fields: list[tuple[str, Any, tuple[int, ...]]] = []
        for name, value in out.items():
            if name == "status":
                fields.append(("status", np.int32, ()))
                continue
            arr = np.asarray(value, dtype=float)
            shape = (*arr.shape, 1, 1)[:2]
            self.shapes[name] = (int(shape[0]), int(shape[1]))
            fields.append((name, np.float64, (arr.size,)))
        self.outputs = np.zeros(self.steps, np.dtype(fields))


def make_batch(controller: Any, steps: int, n: int, m: int) -> Batch:
    """The fastest :class:`Batch` ``controller`` offers (its ``batch(steps)``), else a
    :class:`GenericBatch` over its ``step``; ``n`` joints, ``m`` outputs."""
    batch = getattr(controller, "batch", None)
    if batch is not None:
        try:
            return batch(steps)  # type: ignore[no-any-return]
        except NotImplementedError:
            pass
    return GenericBatch(controller, steps, n, m)


# ---- the backend -------------------------------------------------------------------------------


def double_only(args: argparse.Namespace | None, target: str, why: str) -> None:
    """--precision float is for --target c only: a one-line error naming the flag."""
    precision = getattr(args, "precision", None)
    if precision not in (None, "double"):
        raise SpecError(
            Location("<command line>"),
            f"--precision {precision}",
            f"{why}; a {precision} controller is a --target c build",
            f"--precision double (or leave it out) for --target {target}",
        )


def whole_number(text: str) -> int:
    """An argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got '{text}'")
    return value


@dataclass(frozen=True)
class Option:
    """A command-line option of ``compile`` that a backend reads into its config."""

    flags: tuple[str, ...]
    help: str
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass
class Written:
    """What :meth:`Backend.write` put into the folder: file names (``products``: what the build
    made), the manifest sections it adds, and the build's result (paths inside the folder)."""

    files: list[str]
    sections: dict[str, Any]
    build: Any = None
    products: list[str] = field(default_factory=list)


class Backend(ABC):
    """One code generator: ``--target NAME`` of ``compile``, ``--backend NAME`` of ``simulate``."""

    name: str
    summary: str  # one line, for the docs
    builds: bool = False  # emit compiles something (``--no-build`` skips that)
    target: bool = True  # a ``compile --target``; False: a variant the runtime names (c-float)
    options: tuple[Option, ...] = ()  # extra options of ``compile`` (see :meth:`config`)

    @property
    def manifest_target(self) -> str:
        """The manifest's ``target``: which loader reads the folder (c-float's is c's)."""
        return self.name

    @abstractmethod
    def config(self, args: argparse.Namespace | None = None) -> Any:
        """The backend's configuration, from ``compile``'s parsed options (default: None)."""

    @abstractmethod
    def write(
        self, model: Model, data: Manifest, folder: Path, config: Any, build: bool
    ) -> Written:
        """Write (and if ``build``, build) the controller of ``model`` into the empty ``folder``."""

    @abstractmethod
    def open(
        self, folder: Path, params: Mapping[str, Any] | None = None, spec: SpecLike | None = None
    ) -> Controller:
        """The controller built in ``folder``, with the spec's parameters updated by ``params``;
        with ``spec``, a :class:`~itasc_spec.provenance.StaleBuild` if the folder was built from
        another version of it (:func:`~itasc_spec.manifest.read_manifest` checks it)."""

    def manifest(self, model: Model, config: Any) -> Manifest:
        """The manifest of ``model`` as this backend builds it with ``config`` (its tolerances
        may depend on the build: a float C library's do)."""
        return manifest(model)

    def relocated(self, build: Any, folder: Path) -> Any:
        """The build's result with its paths in ``folder`` (where the staged files moved)."""
        return build

    def emit_and_build(
        self, model: Model, out: Path, config: Any = None, build_library: bool = True
    ) -> tuple[list[Path], Any]:
        """Emit into ``out`` (replaced atomically, built unless ``build_library`` is false):
        the files written and the build's result (None if nothing was built)."""
        config = self.config() if config is None else config
        data = self.manifest(model, config)
        out = Path(out)
        with staged_dir(out) as tmp:
            written = self.write(model, data, tmp, config, build_library and self.builds)
            data.with_sections({"target": self.manifest_target, **written.sections}).write(tmp)
        files = [out / name for name in (*written.files, MANIFEST, *written.products)]
        build = None if written.build is None else self.relocated(written.build, out)
        return files, build

    def emit(
        self, model: Model, out: Path, config: Any = None, build_library: bool = True
    ) -> list[Path]:
        """As :meth:`emit_and_build`, the files only."""
        return self.emit_and_build(model, out, config, build_library)[0]
