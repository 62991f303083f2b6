"""A generated FMU as a controller (:class:`~itasc_spec.backends.base.Controller`), through
fmpy's ``FMU2Slave``.

:class:`FmuController` instantiates the FMU once and keeps it; every ``step`` is one
``fmi2SetReal`` of all inputs, one ``fmi2DoStep`` of one controller period, one ``fmi2GetReal``
of all outputs and one ``fmi2GetInteger`` of the status, on arrays allocated once (fmpy's
convenience methods allocate per call, which would cost more than the controller itself).
``step`` returns the step Function's outputs by name (``q_cmd_next``, ``C_y`` …; vectors 1-D,
matrices 2-D) and ``status``, as the C backend's controller does.

Only the modelDescription is read: which variables exist, their value references and shapes
(from the structured names ``q[1]``, ``C_y[2,1]``); the inputs are its input variables in the
order of their value references, an output is named as the signal table publishes it
(``q_cmd`` is the step's ``q_cmd_next``).
"""

from __future__ import annotations

import contextlib
import ctypes
import re
import tempfile
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from itasc_spec.backends.fmu.config import INDEX_BASE
from itasc_spec.errors import ControllerError, ParameterError
from itasc_spec.model.signals import flatten, output_of_published, shaped
from itasc_spec.model.status import Status

_NAME = re.compile(r"^([A-Za-z_]\w*)(?:\[(\d+)(?:,(\d+))?\])?$")
_OK, _WARNING, _ERROR = 0, 1, 3


class FmuError(ControllerError):
    """An fmi2 call returned fmi2Error (or worse); the message holds the FMU's log."""


@dataclass(frozen=True)
class LogMessage:
    status: int
    category: str
    message: str


@dataclass(frozen=True)
class FmuBlock:
    """One array of FMU variables: its value references column-major, its shape."""

    name: str  # the FMU's name (q_cmd)
    signal: str  # the step Function's name (q_cmd_next)
    causality: str
    variability: str
    vrs: tuple[int, ...]
    shape: tuple[int, int]
    scalar: bool
    start: tuple[float, ...] | None


def read_blocks(model_description: Any) -> dict[str, FmuBlock]:
    """The arrays of a modelDescription's Real variables, by FMU name."""
    groups: dict[str, list[tuple[int, int, Any]]] = {}
    scalar: set[str] = set()
    for v in model_description.modelVariables:
        if v.type != "Real":
            continue
        m = _NAME.match(v.name)
        if m is None:
            raise ControllerError(
                f"variable name {v.name!r} is not structured (name[i] or name[i,j])"
            )
        base, i, j = m.group(1), m.group(2), m.group(3)
        if i is None:
            scalar.add(base)
            groups.setdefault(base, []).append((0, 0, v))
        else:
            r, c = int(i) - INDEX_BASE, (int(j) - INDEX_BASE if j is not None else 0)
            groups.setdefault(base, []).append((r, c, v))
    blocks = {}
    for base, items in groups.items():
        rows = 1 + max(r for r, _, _ in items)
        cols = 1 + max(c for _, c, _ in items)
        if len(items) != rows * cols:
            raise ControllerError(f"{base}: {len(items)} elements, expected {rows}x{cols}")
        items.sort(key=lambda e: (e[1], e[0]))  # column-major
        first = items[0][2]
        starts = [e[2].start for e in items]
        start = None if any(s is None for s in starts) else tuple(float(s) for s in starts)
        blocks[base] = FmuBlock(
            base,
            output_of_published(base) if first.causality == "output" else base,
            first.causality,
            first.variability,
            tuple(int(e[2].valueReference) for e in items),
            (rows, cols),
            base in scalar,
            start,
        )
    return blocks


_OTHER_CALLS: dict[str, list[Any]] = {
    "fmi2Reset": [],
    "fmi2EnterInitializationMode": [],
    "fmi2ExitInitializationMode": [],
    "fmi2Terminate": [],
    "fmi2SetupExperiment": [ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                            ctypes.c_double],
}  # fmt: skip


def _vr_array(vrs: list[int] | tuple[int, ...]) -> ctypes.Array[ctypes.c_uint]:
    return (ctypes.c_uint * len(vrs))(*vrs)


class FmuController:
    """One instance of a generated FMU; a :class:`~itasc_spec.backends.base.Controller`
    (``reset``, ``set_parameters``, ``step``, ``status``, ``batch``).

    Created initialised at the FMU's start values (the spec's ``nominal_q``) with the spec's
    parameters updated by ``params``.
    """

    def __init__(
        self,
        fmu: str | Path,
        params: Mapping[str, Any] | None = None,
        instance_name: str = "itasc",
        logging: bool = False,
    ) -> None:
        import fmpy
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.path = Path(fmu).resolve()
        self.model_description = fmpy.read_model_description(str(self.path))
        cs = self.model_description.coSimulation
        if self.model_description.fmiVersion != "2.0" or cs is None:
            raise ControllerError(f"{self.path} is not an FMI 2.0 Co-Simulation FMU")
        self.messages: deque[LogMessage] = deque(maxlen=200)
        self._tmp = tempfile.TemporaryDirectory(prefix="itasc_fmu_")
        unzipdir = fmpy.extract(str(self.path), self._tmp.name)
        self.slave = FMU2Slave(
            guid=self.model_description.guid,
            unzipDirectory=unzipdir,
            modelIdentifier=cs.modelIdentifier,
            instanceName=instance_name,
        )

        def log(env: Any, name: bytes, status: int, category: bytes, message: bytes) -> None:
            text = (message or b"").decode("utf-8", "replace")
            self.messages.append(LogMessage(int(status), (category or b"").decode(), text))

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        # not fmpy's addLoggerProxy: it keeps one logger per process, and the messages of the
        # generated FMUs are formatted already (no '%', no varargs)
        self._callbacks = callbacks  # kept alive as long as the instance
        self.slave.instantiate(callbacks=callbacks, loggingOn=logging)
        self._alive = True

        self.blocks = read_blocks(self.model_description)
        self.status_vr = next(
            int(v.valueReference)
            for v in self.model_description.modelVariables
            if v.name == "status"
        )
        self.inputs = sorted(
            (b for b in self.blocks.values() if b.causality == "input"), key=lambda b: b.vrs[0]
        )
        self.outputs = [b for b in self.blocks.values() if b.causality == "output"]
        self.parameters_blocks = {
            b.name: b for b in self.blocks.values() if b.causality == "parameter"
        }
        self.period = float(self.parameters_blocks["period"].start[0])  # type: ignore[index]
        self._params: dict[str, np.ndarray] = {}  # set by the user: applied again after reset
        self.status = Status.OK

        dll = self.slave.dll
        c_p, vr_p = ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint)
        self._set_real = dll["fmi2SetReal"]
        self._set_real.argtypes = [c_p, vr_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_double)]
        self._get_real = dll["fmi2GetReal"]
        self._get_real.argtypes = self._set_real.argtypes
        self._get_integer = dll["fmi2GetInteger"]
        self._get_integer.argtypes = [c_p, vr_p, ctypes.c_size_t, ctypes.POINTER(ctypes.c_int)]
        self._do_step = dll["fmi2DoStep"]
        self._do_step.argtypes = [c_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        for fn in (self._set_real, self._get_real, self._get_integer, self._do_step):
            fn.restype = ctypes.c_int
        self._other: dict[str, Any] = {}
        for name, args in _OTHER_CALLS.items():
            fn = dll[name]
            fn.argtypes = [c_p, *args]
            fn.restype = ctypes.c_int
            self._other[name] = fn

        in_vrs = [vr for b in self.inputs for vr in b.vrs]
        self._in_vr, self._n_in = _vr_array(in_vrs), len(in_vrs)
        self._in_val = (ctypes.c_double * len(in_vrs))()
        self._in = np.ctypeslib.as_array(self._in_val)
        self._in_slices = []
        k = 0
        for b in self.inputs:
            self._in_slices.append(slice(k, k + len(b.vrs)))
            k += len(b.vrs)
        out_vrs = [vr for b in self.outputs for vr in b.vrs]
        self._out_vr, self._n_out = _vr_array(out_vrs), len(out_vrs)
        self._out_val = (ctypes.c_double * len(out_vrs))()
        self._out = np.ctypeslib.as_array(self._out_val)
        self._out_slices: list[tuple[str, slice, tuple[int, int]]] = []
        k = 0
        for b in self.outputs:
            self._out_slices.append((b.signal, slice(k, k + len(b.vrs)), b.shape))
            k += len(b.vrs)
        self._status_vr = _vr_array([self.status_vr])
        self._status_val = (ctypes.c_int * 1)()
        self._k = 0  # controller periods since the start
        self._start = 0.0
        self._initialized = False
        if params:
            self.set_parameters(params)
        q0 = self.blocks["q"].start
        self.reset(np.asarray(q0, dtype=float), None)

    # --- the controller contract ---------------------------------------------------------------

    def reset(self, q0: Any, chi_f: Any = None) -> dict[str, np.ndarray]:
        """``fmi2Reset`` (if initialised), the parameters set so far, and a new initialisation
        at ``q0``: the FMU sets q_cmd = q0 and closes the loop itself from the spec's warm start
        (``NAME_init``, as the C library's ``init``); its state is not settable through FMI 2,
        so ``chi_f`` is not used. The outputs at the initial state."""
        del chi_f
        if self._initialized:
            self._call("fmi2Reset")
            self._initialized = False
        if self._params:  # one call: kp is checked against the period set with it
            vrs = [vr for name in self._params for vr in self.parameters_blocks[name].vrs]
            self._set_vrs(vrs, np.concatenate(list(self._params.values())), "fmi2SetReal")
        self._call("fmi2SetupExperiment", 0, 0.0, self._start, 0, 0.0)
        self._call("fmi2EnterInitializationMode")
        self._initialized = True
        self._set(self.blocks["q"], np.asarray(q0, dtype=float).ravel())
        self._call("fmi2ExitInitializationMode")
        self._k = 0
        return self.outputs_now()

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        """The parameters in use (their start values, updated by those set), by name."""
        out = {}
        for name, b in self.parameters_blocks.items():
            out[name] = shaped(self._params.get(name, np.asarray(b.start, dtype=float)), b.shape)
        return out

    def set_parameters(self, params: Mapping[str, Any]) -> None:
        """Tunable parameters by step-Function name; refused values raise ParameterError with
        the FMU's reason and change nothing (``period`` is fixed once initialised). All or
        nothing: the values go to the FMU in one ``fmi2SetReal``, which checks them all first."""
        flats: dict[str, np.ndarray] = {}
        for name, value in params.items():
            block = self.parameters_blocks.get(name)
            if block is None:
                valid = ", ".join(self.parameters_blocks)
                raise KeyError(f"the FMU has no parameter {name!r}; parameters: {valid}")
            try:
                flats[name] = flatten(value, block.shape, name).copy()
            except ValueError as exc:
                raise ParameterError(str(exc)) from None
        if not flats:
            return
        vrs = [vr for name in flats for vr in self.parameters_blocks[name].vrs]
        values = np.concatenate(list(flats.values()))
        try:
            self._set_vrs(vrs, values, f"fmi2SetReal({', '.join(flats)})")
        except FmuError as exc:
            raise ParameterError(str(exc)) from exc
        self._params.update(flats)
        if "period" in flats:
            self.period = float(flats["period"][0])

    def step(
        self,
        q: np.ndarray,
        tau_ext: np.ndarray | None = None,
        y_d: np.ndarray | None = None,
        y_d_dot: np.ndarray | None = None,
        tau_y_d: np.ndarray | None = None,
        tau_y_d_dot: np.ndarray | None = None,
        periods: int = 1,
    ) -> dict[str, np.ndarray]:
        """One ``fmi2DoStep`` of ``periods`` controller periods (inputs held); inputs not given
        are zero. The step Function's outputs by name, and ``status``."""
        buf = self._in
        for sl, value in zip(
            self._in_slices, (q, tau_ext, y_d, y_d_dot, tau_y_d, tau_y_d_dot), strict=True
        ):
            buf[sl] = 0.0 if value is None else value
        comp = self.slave.component
        if self._set_real(comp, self._in_vr, self._n_in, self._in_val) > _WARNING:
            raise FmuError(self._reason("fmi2SetReal"))
        t = self._start + self._k * self.period
        if self._do_step(comp, t, periods * self.period, 1) > _WARNING:
            raise FmuError(self._reason("fmi2DoStep"))
        self._k += periods
        return self.outputs_now()

    def do_step(self, step_size: float) -> None:
        """``fmi2DoStep`` of ``step_size`` seconds with the inputs last set (FmuError if the
        FMU refuses it: not a whole multiple of the period); read the outputs with
        :meth:`outputs_now`."""
        t = self._start + self._k * self.period
        if self._do_step(self.slave.component, t, step_size, 1) > _WARNING:
            raise FmuError(self._reason("fmi2DoStep"))
        self._k += round(step_size / self.period)

    def outputs_now(self) -> dict[str, np.ndarray]:
        """The FMU's current outputs (after init: the initial state) without stepping."""
        comp = self.slave.component
        if self._get_real(comp, self._out_vr, self._n_out, self._out_val) > _WARNING:
            raise FmuError(self._reason("fmi2GetReal"))
        if self._get_integer(comp, self._status_vr, 1, self._status_val) > _WARNING:
            raise FmuError(self._reason("fmi2GetInteger"))
        raw = self._out
        out = {name: shaped(raw[sl], shape) for name, sl, shape in self._out_slices}
        out["status"] = np.array(self._status_val[0])
        self.status = Status(int(self._status_val[0]))
        return out

    def batch(self, steps: int) -> FmuBatch:
        """``steps`` preallocated rows of inputs and outputs, stepped in place (the runtime's
        fast path: see :class:`FmuBatch`)."""
        return FmuBatch(self, steps)

    # --- FMU state ------------------------------------------------------------------------------

    def snapshot(self) -> bytes:
        """The serialised FMU state (``fmi2GetFMUstate`` + ``fmi2SerializeFMUstate``)."""
        state = self.slave.getFMUstate()
        try:
            return bytes(self.slave.serializeFMUstate(state))
        finally:
            self.slave.freeFMUstate(state)

    def restore(self, data: bytes) -> None:
        """Back to a :meth:`snapshot` (``fmi2DeSerializeFMUstate`` + ``fmi2SetFMUstate``)."""
        state = self.slave.deSerializeFMUstate(data)
        try:
            self.slave.setFMUstate(state)
        finally:
            self.slave.freeFMUstate(state)
        self.period = float(self.slave.getReal([self.parameters_blocks["period"].vrs[0]])[0])
        t = self.slave.getRealStatus(2)  # fmi2LastSuccessfulTime
        self._k = round((t - self._start) / self.period)

    # --- life cycle -----------------------------------------------------------------------------

    def close(self) -> None:
        """``fmi2Terminate`` and ``fmi2FreeInstance``; the extracted FMU is deleted."""
        if not self._alive:
            return
        self._alive = False
        with contextlib.suppress(FmuError):
            if self._initialized:
                self._call("fmi2Terminate")
        self.slave.freeInstance()
        self._tmp.cleanup()

    def __enter__(self) -> FmuController:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------------

    def _set(self, block: FmuBlock, flat: np.ndarray) -> None:
        self._set_vrs(list(block.vrs), flat, f"fmi2SetReal({block.name})")

    def _set_vrs(self, vrs: list[int], flat: np.ndarray, call: str) -> None:
        values = (ctypes.c_double * len(vrs))(*np.asarray(flat, dtype=float).tolist())
        status = self._set_real(self.slave.component, _vr_array(vrs), len(vrs), values)
        if status > _WARNING:
            raise FmuError(self._reason(call))

    def _call(self, name: str, *args: Any) -> int:
        status = int(self._other[name](self.slave.component, *args))
        if status > _WARNING:
            raise FmuError(self._reason(name))
        return status

    def _reason(self, call: str) -> str:
        errors = [m.message for m in self.messages if m.status >= _ERROR]
        detail = errors[-1] if errors else "no message logged"
        return f"{call} failed: {detail}"


class FmuBatch:
    """The runtime's batch for an FMU: ``inputs`` (fields q, tau_ext, y_d, y_d_dot, tau_y_d,
    tau_y_d_dot) and ``outputs`` (one field per step-Function output, flat column-major, and
    ``status``) are NumPy structured arrays, one row per step, laid out as the FMU's value
    references: :meth:`step` passes the row's addresses to ``fmi2SetReal`` and ``fmi2GetReal``
    (no copies in Python). ``shapes`` gives every field's (rows, cols).
    """

    def __init__(self, controller: FmuController, steps: int) -> None:
        c = controller
        self.controller = c
        self.steps = int(steps)
        in_dtype = np.dtype([(b.name, np.float64, (len(b.vrs),)) for b in c.inputs])
        fields: list[tuple[str, Any, tuple[int, ...]]] = [
            (b.signal, np.float64, (len(b.vrs),)) for b in c.outputs
        ]
        out_dtype = np.dtype([*fields, ("status", np.int32, ())])
        self.inputs = np.zeros(self.steps, in_dtype)
        self.outputs = np.zeros(self.steps, out_dtype)
        self.shapes = {b.name: b.shape for b in c.inputs} | {b.signal: b.shape for b in c.outputs}
        dll, vp = c.slave.dll, ctypes.c_void_p
        set_real, get_real, get_int, do_step = (
            dll[name] for name in ("fmi2SetReal", "fmi2GetReal", "fmi2GetInteger", "fmi2DoStep")
        )
        for fn in (set_real, get_real, get_int):
            fn.argtypes = [vp, vp, ctypes.c_size_t, vp]
            fn.restype = ctypes.c_int
        do_step.argtypes = [vp, ctypes.c_double, ctypes.c_double, ctypes.c_int]
        do_step.restype = ctypes.c_int
        comp = c.slave.component
        in_vr, n_in = ctypes.addressof(c._in_vr), c._n_in
        out_vr, n_out = ctypes.addressof(c._out_vr), c._n_out
        status_vr = ctypes.addressof(c._status_vr)
        in0, in_size = self.inputs.ctypes.data, in_dtype.itemsize
        out0, out_size = self.outputs.ctypes.data, out_dtype.itemsize
        status_at = out_dtype.fields["status"][1]  # type: ignore[index]
        status = self.outputs["status"]
        n = self.steps

        def step(k: int) -> int:
            """One controller period on row ``k`` (0 <= k < steps); returns its status."""
            if not 0 <= k < n:
                raise IndexError(f"step {k} outside the batch of {n}")
            row = out0 + k * out_size
            t = c._start + c._k * c.period
            if (
                set_real(comp, in_vr, n_in, in0 + k * in_size) > _WARNING
                or do_step(comp, t, c.period, 1) > _WARNING
                or get_real(comp, out_vr, n_out, row) > _WARNING
                or get_int(comp, status_vr, 1, row + status_at) > _WARNING
            ):
                raise FmuError(c._reason(f"step {k}"))
            c._k += 1
            return int(status[k])

        self.step = step


def step_rate(fmu: str | Path, steps: int = 20_000, repeat: int = 3) -> dict[str, float]:
    """Co-simulation speed of the FMU alone through fmpy, for benchmarks: the best of
    ``repeat`` runs of ``steps`` controller periods (inputs set, fmi2DoStep, outputs read,
    as :meth:`FmuController.step` does), holding the start values.

    Returns ``steps_per_s``, ``us_per_step``, ``period`` [s] and ``real_time_factor``
    (simulated time / wall time at the FMU's own period).
    """
    with FmuController(fmu) as c:
        q, tau, y_d, y_d_dot, f_d, f_d_dot = (np.asarray(b.start, dtype=float) for b in c.inputs)
        best = float("inf")
        for _ in range(repeat):
            start = time.perf_counter()
            for _ in range(steps):
                c.step(q, tau, y_d, y_d_dot, f_d, f_d_dot)
            best = min(best, time.perf_counter() - start)
        period = c.period
    rate = steps / best
    return {
        "steps_per_s": rate,
        "us_per_step": 1e6 / rate,
        "period": period,
        "real_time_factor": rate * period,
    }
