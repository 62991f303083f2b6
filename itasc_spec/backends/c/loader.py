"""ctypes loader of a generated C controller: the step Function by name, and a controller.

``load(DIR)`` returns a :class:`CLibrary`. Calling it with the step Function's named inputs
returns its named outputs as NumPy arrays of the Function's shapes (like
``{k: np.asarray(v) for k, v in f(**inputs).items()}``); missing inputs are zero, as in CasADi.
``CLibrary.controller()`` makes a stateful :class:`CController` (``NAME_init``, ``_set_params``,
``_step``), a :class:`~itasc_spec.backends.base.Controller` (``reset``, ``set_parameters``).

For closed loops that log every step, :meth:`CController.batch` returns a :class:`StepBatch`:
one ``NAME_inputs`` and one ``NAME_outputs`` struct per step, as NumPy structured arrays, and a
``step(k)`` that runs ``NAME_step`` on row ``k`` in place (no copies, no allocations).

A library built with ``--precision float`` has ``float`` members (the manifest's
``c.precision``): the loader rounds what it writes into them to float and returns what it reads
as float64 arrays of those float values; only a :class:`StepBatch`'s rows are float32.
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
import threading
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from itasc_spec.backends.base import ControllerBase
from itasc_spec.backends.c.config import Status
from itasc_spec.errors import ArtifactError, ClosureError, ParameterError
from itasc_spec.manifest import Manifest, read_manifest
from itasc_spec.provenance import SpecLike, require_built_from

# the manifest's c.precision → the C type of NAME_num and its NumPy dtype
REALS: dict[str, tuple[type[ctypes.c_double] | type[ctypes.c_float], type[np.floating[Any]]]] = {
    "double": (ctypes.c_double, np.float64),
    "float": (ctypes.c_float, np.float32),
}


def _struct(
    name: str, fields: list[dict[str, Any]], with_status: bool, real: Any = ctypes.c_double
) -> type[ctypes.Structure]:
    members: list[tuple[str, Any]] = [
        (f["name"], real if f["scalar"] else real * int(f["size"])) for f in fields
    ]
    if with_status:
        members.append(("status", ctypes.c_int))
    return type(name, (ctypes.Structure,), {"_fields_": members})


def _view(struct: ctypes.Structure, name: str, real: Any = ctypes.c_double) -> np.ndarray:
    """A NumPy view of one real array member (or a 1-element view of a scalar one)."""
    offset = getattr(type(struct), name).offset
    size = getattr(type(struct), name).size // ctypes.sizeof(real)
    base = ctypes.addressof(struct) + offset
    return np.ctypeslib.as_array((real * size).from_address(base))


def _dtype(
    struct: type[ctypes.Structure], fields: list[dict[str, Any]], real: Any = np.float64
) -> np.dtype[Any]:
    """A NumPy structured dtype with the layout of ``struct``: one ``real`` field per C member,
    named by its step-Function signal (``q_cmd_next``…; scalars as 1-element fields), plus
    ``status`` (int32) if the struct has it."""
    names, formats, offsets = [], [], []
    for f in fields:
        names.append(f.get("signal", f["name"]))
        formats.append((real, (int(f["size"]),)))
        offsets.append(getattr(struct, f["name"]).offset)
    if "status" in {name for name, *_ in struct._fields_}:  # type: ignore[misc]
        names.append("status")
        formats.append(np.int32)  # type: ignore[arg-type]
        offsets.append(struct.status.offset)  # type: ignore[attr-defined]
    return np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": ctypes.sizeof(struct)}
    )


def _dlopen_private(path: Path) -> ctypes.CDLL:
    """Load a private copy of ``path``: the dynamic loader hands out an already loaded library
    by name, which would be stale once the folder is rebuilt. The copy is deleted at once (the
    mapping stays valid)."""
    with tempfile.TemporaryDirectory(prefix="itasc_c_") as tmp:
        copy = Path(tmp) / path.name
        shutil.copyfile(path, copy)
        return ctypes.CDLL(str(copy))


class CLibrary:
    """A built controller folder: ``manifest.json`` + ``libNAME.so``."""

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder).resolve()
        self.manifest: Manifest = read_manifest(self.folder, "c")
        c = self.manifest.sections["c"]
        self.name: str = c["prefix"]
        self.lib = _dlopen_private(self.folder / c["library"])
        p = self.name
        self.precision: str = c.get("precision", "double")
        if self.precision not in REALS:
            raise ArtifactError(f"{self.folder}: unknown precision {self.precision!r} in manifest")
        self.real, self.dtype = REALS[self.precision]
        real_p = ctypes.POINTER(self.real)
        self.Inputs = _struct(f"{p}_inputs", c["inputs"], False, self.real)
        self.Params = _struct(f"{p}_params", c["params"], False, self.real)
        self.Outputs = _struct(f"{p}_outputs", c["outputs"], True, self.real)
        sizes = (ctypes.c_int * 4)()
        self._function("sizes")(sizes)
        self.controller_size = int(sizes[3])
        want = [ctypes.sizeof(s) for s in (self.Inputs, self.Params, self.Outputs)]
        if list(sizes)[:3] != want:
            raise ArtifactError(f"struct sizes {list(sizes)[:3]} of {p} differ from {want}")
        sha = self._function("spec_sha256")
        sha.restype = ctypes.c_char_p
        if sha().decode() != self.manifest.spec_sha256:
            raise ArtifactError(f"{self.folder}: the library was built from another spec")
        self.spec_sha256: str = self.manifest.spec_sha256

        ctrl_p, params_p = ctypes.c_void_p, ctypes.POINTER(self.Params)
        self._init = self._function("init")
        self._init.argtypes = [ctrl_p, params_p, real_p]
        self._set_params = self._function("set_params")
        self._set_params.argtypes = [ctrl_p, params_p]
        self._set_state = self._function("set_state")
        self._set_state.argtypes = [ctrl_p, real_p, real_p]
        self._get_state = self._function("get_state")
        self._get_state.argtypes = [ctrl_p, real_p, real_p]
        self._get_state.restype = None
        self._close_loop = self._function("close_loop")
        self._close_loop.argtypes = [ctrl_p, real_p, real_p]
        self._step = self._function("step")
        self._step.argtypes = [ctrl_p, ctypes.POINTER(self.Inputs), ctypes.POINTER(self.Outputs)]
        self._eval = self._function("eval")
        self._eval.argtypes = [ctrl_p, ctypes.POINTER(real_p), ctypes.POINTER(real_p)]
        self._params_refusal = self._function("params_refusal")
        self._params_refusal.argtypes = [params_p, ctypes.POINTER(ctypes.c_char_p)]
        self._params_refusal.restype = ctypes.c_int
        self._defaults = self._function("default_params")
        self._defaults.restype = self.Params
        fns = (self._init, self._set_params, self._set_state, self._close_loop, self._step)
        for fn in (*fns, self._eval):
            fn.restype = ctypes.c_int

        # the stateless call: one buffer per step-Function input/output, wired once per thread
        self.inputs: list[tuple[str, tuple[int, int]]] = [
            (s.name, s.shape) for s in self.manifest.inputs
        ]
        self.outputs: list[tuple[str, tuple[int, int]]] = [
            (s.name, s.shape) for s in self.manifest.outputs
        ]
        self._signals = {s.name: s for s in (*self.manifest.inputs, *self.manifest.outputs)}
        self._index = {name: i for i, (name, _) in enumerate(self.inputs)}
        self._local = threading.local()

    def _function(self, suffix: str) -> Any:
        """``NAME_<suffix>`` of the library; ValueError if it has none (another generator)."""
        try:
            return self.lib[f"{self.name}_{suffix}"]
        except AttributeError:
            raise ArtifactError(
                f"{self.folder}: the library has no {self.name}_{suffix}: it was built by "
                "another version of itasc_spec; compile it again"
            ) from None

    def _controller_memory(self) -> ctypes.Array[ctypes.c_double]:
        return (ctypes.c_double * (self.controller_size // 8 + 1))()

    def _buffers(self) -> _CallBuffers:
        """This thread's buffers of the stateless call (made on its first call)."""
        buffers: _CallBuffers | None = getattr(self._local, "buffers", None)
        if buffers is None:
            buffers = self._local.buffers = _CallBuffers(self)
        return buffers

    def __call__(self, **inputs: Any) -> dict[str, np.ndarray]:
        """The step Function: named inputs → named outputs (the Function's shapes).

        Thread-safe: each thread has its own buffers and work memory (threading.local; as
        cheap as one shared set, where a lock costs ~0.7 µs and buffers per call ~100 µs)."""
        for name in inputs:
            if name not in self._index:
                valid = ", ".join(self._index)
                raise KeyError(f"{self.name} has no input {name!r}; inputs: {valid}")
        b = self._buffers()
        for i, (name, _) in enumerate(self.inputs):
            buf = b.inputs[i]
            if name not in inputs:
                buf[:] = 0.0
                continue
            try:
                buf[:] = self._signals[name].flatten(inputs[name])
            except ValueError as exc:
                raise ParameterError(f"input {exc}") from None
        self._eval(b.work, b.arg, b.res)
        return {
            name: np.array(b.outputs[i].reshape(shape, order="F"), dtype=np.float64)
            for i, (name, shape) in enumerate(self.outputs)
        }

    def _refusal_index(self, params: ctypes.Structure) -> tuple[int, str]:
        """``NAME_params_refusal``: the index of the first real out of range (-1: none) and
        the range's text."""
        why = ctypes.c_char_p()
        index = int(self._params_refusal(ctypes.byref(params), ctypes.byref(why)))
        return index, (why.value or b"").decode("ascii")

    def default_params(self) -> dict[str, np.ndarray]:
        """``NAME_default_params()`` by step-Function input name (matrices in their shape)."""
        return _params_dict(self._defaults(), self)

    def controller(self, params: Mapping[str, Any] | None = None) -> CController:
        return CController(self, params)


class _CallBuffers:
    """One thread's buffers of the stateless call: inputs, outputs, the pointer arrays to them
    and the controller memory NAME_eval works in."""

    def __init__(self, lib: CLibrary) -> None:
        real_p = ctypes.POINTER(lib.real)
        self.inputs = [np.zeros(r * k, lib.dtype) for _, (r, k) in lib.inputs]
        self.outputs = [np.zeros(r * k, lib.dtype) for _, (r, k) in lib.outputs]
        self.arg = (real_p * len(self.inputs))(*[b.ctypes.data_as(real_p) for b in self.inputs])
        self.res = (real_p * len(self.outputs))(*[b.ctypes.data_as(real_p) for b in self.outputs])
        self.work = lib._controller_memory()


def _params_dict(struct: ctypes.Structure, lib: CLibrary) -> dict[str, np.ndarray]:
    return {
        f["signal"]: lib._signals[f["signal"]].shaped(
            np.array(_view(struct, f["name"], lib.real), dtype=np.float64)
        )
        for f in lib.manifest.sections["c"]["params"]
    }


class CController(ControllerBase):
    """One ``NAME_controller``: parameters, state (q_cmd, chi_f) and work memory.

    Created initialised at the spec's ``nominal_q`` (``NAME_init``) unless ``q0`` is given to
    :meth:`init` again later; parameters not given keep the spec's values.
    """

    def __init__(self, lib: CLibrary, params: Mapping[str, Any] | None = None) -> None:
        self.lib = lib
        self.manifest = lib.manifest
        self._mem = lib._controller_memory()
        self._params = lib._defaults()
        self._in = lib.Inputs()
        self._out = lib.Outputs()
        c = lib.manifest.sections["c"]
        real = lib.real
        self._in_views = {f["name"]: _view(self._in, f["name"], real) for f in c["inputs"]}
        self._out_views = {f["signal"]: _view(self._out, f["name"], real) for f in c["outputs"]}
        self._param_fields = {f["signal"]: f for f in c["params"]}
        self._shapes = dict(lib.inputs) | dict(lib.outputs)
        self.status = Status.OK
        self.init(np.asarray(lib.manifest.nominal_q, dtype=float), params)

    # --- the C API -----------------------------------------------------------------------------

    def init(self, q0: Any, params: Mapping[str, Any] | None = None) -> Status:
        """``NAME_init``: parameters (the current ones updated by ``params``), q_cmd = q0, the
        loop closed from the spec's warm start; also the one way to change the period.

        Returns the status (``CLOSURE_NOT_CONVERGED``: steps are held until an init at another
        q0 succeeds). A refusal (a parameter out of range, q0 not finite) raises ValueError
        naming the value and its range, and changes nothing, in C nor here."""
        candidate = self._updated(params or {})
        q = np.ascontiguousarray(q0, dtype=self.lib.dtype).ravel()
        self._check_size("q0", q, len(self._in_views["q"]))
        q_p = q.ctypes.data_as(ctypes.POINTER(self.lib.real))
        status = Status(self.lib._init(self._mem, ctypes.byref(candidate), q_p))
        if status & Status.INVALID_PARAMS:
            raise ParameterError(f"{self.lib.name}_init refused {self._refusal(candidate)}")
        if status & Status.NONFINITE_INPUT:
            bad = [f"q0[{i}] = {float(v)!r}" for i, v in enumerate(q) if not np.isfinite(v)]
            raise ParameterError(
                f"{self.lib.name}_init refused {', '.join(bad)}: q0 must be finite; "
                "nothing was changed"
            )
        self._params = candidate
        self.status = status
        return self.status

    def set_params(self, params: Mapping[str, Any]) -> Status:
        """``NAME_set_params`` with the current parameters updated by ``params`` (by name): all
        or nothing. An unknown name, a wrong size, a value out of its range or another period
        (fixed by :meth:`init`) raises (KeyError, ValueError) and changes nothing."""
        candidate = self._updated(params)
        status = Status(self.lib._set_params(self._mem, ctypes.byref(candidate)))
        if status != Status.OK:
            if (
                self.lib._refusal_index(candidate)[0] < 0
                and candidate.period != self._params.period
            ):
                raise ParameterError(
                    f"{self.lib.name}_set_params refused period = {candidate.period!r}: the "
                    f"period is fixed by init ({self._params.period!r} s); change it with "
                    "init(q0, params); nothing was changed"
                )
            raise ParameterError(f"{self.lib.name}_set_params refused {self._refusal(candidate)}")
        self._params = candidate
        return status

    def set_state(self, q_cmd: Any, chi_f: Any) -> Status:  # type: ignore[override]
        """``NAME_set_state``; ParameterError (nothing changed) on a non-finite value."""
        q = np.ascontiguousarray(q_cmd, dtype=self.lib.dtype).ravel()
        chi = np.ascontiguousarray(chi_f, dtype=self.lib.dtype).ravel()
        self._check_size("q_cmd", q, len(self._in_views["q"]))
        self._check_size("chi_f", chi, len(self._out_views["chi_f"]))
        real_p = ctypes.POINTER(self.lib.real)
        args = (q.ctypes.data_as(real_p), chi.ctypes.data_as(real_p))
        status = Status(self.lib._set_state(self._mem, *args))
        if status != Status.OK:
            raise ParameterError(f"{self.lib.name}_set_state refused the state: {status!r}")
        return status

    def step_inputs(self, values: tuple[Any, ...]) -> dict[str, np.ndarray]:
        """``NAME_step`` (see :meth:`step`): the step Function's outputs by name and
        ``status``; ``q_cmd_next`` is the new joint command."""
        for view, value in zip(self._in_views.values(), values, strict=True):
            view[:] = 0.0 if value is None else value
        status = self.lib._step(self._mem, ctypes.byref(self._in), ctypes.byref(self._out))
        self.status = Status(status)
        signals = self.lib._signals
        out = {
            name: signals[name].shaped(view.astype(np.float64, copy=False))
            for name, view in self._out_views.items()
        }
        out["status"] = np.array(status)
        return out

    def closed_loop(self, q: Any) -> tuple[np.ndarray, np.ndarray]:
        """(χ_f, y) with the loop closed at ``q`` by ``NAME_close_loop`` (the start-up branch
        search from the spec's warm start, as ``Model.closed_chi(q)``), and y of the stateless
        step (``NAME_eval``, this controller's parameters) there, as
        ``Model.default_inputs(q)["y_d"]`` (so a C run needs no CasADi Function at all).
        ClosureError (a ValueError) if some task's loop does not close."""
        lib = self.lib
        q = np.ascontiguousarray(np.asarray(q, dtype=float).ravel())
        chi, closed = self.close_loop(q)
        if not closed:
            raise ClosureError(f"{lib.name}: the loop does not close at q (start-up search)")
        y = lib(q=q, q_cmd=q, **self.params, chi_f_guess=chi)["y"].ravel()
        return chi, y

    def batch(self, steps: int) -> StepBatch:
        """Preallocated inputs and outputs for ``steps`` calls of ``NAME_step`` (see
        :class:`StepBatch`); the steps run on this controller's state and parameters."""
        return StepBatch(self, steps)

    # --- the controller contract ---------------------------------------------------------------

    def evaluate(self, **inputs: Any) -> dict[str, np.ndarray]:
        """``NAME_eval`` (this library's stateless step, see :meth:`CLibrary.__call__`)."""
        return self.lib(**inputs)

    def close_loop(self, q: np.ndarray) -> tuple[np.ndarray, bool]:
        """``NAME_close_loop``: the start-up branch search at ``q``, in this thread's work
        memory (the controller's state is not touched)."""
        lib = self.lib
        q = np.ascontiguousarray(q, dtype=lib.dtype).ravel()
        self._check_size("q", q, len(self._in_views["q"]))
        chi = np.zeros(len(self._out_views["chi_f"]), lib.dtype)
        real_p = ctypes.POINTER(lib.real)
        work = lib._buffers().work  # this thread's: thread-safe, as lib(...) is
        closed = lib._close_loop(work, q.ctypes.data_as(real_p), chi.ctypes.data_as(real_p))
        return chi.astype(np.float64), closed == Status.OK

    def set_parameters(self, params: Mapping[str, Any]) -> None:
        self.set_params(params)

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        return self.params

    # --- state and parameters ------------------------------------------------------------------

    @property
    def params(self) -> dict[str, np.ndarray]:
        return _params_dict(self._params, self.lib)

    @property
    def q_cmd(self) -> np.ndarray:
        return self._state("q_cmd")

    @property
    def chi_f(self) -> np.ndarray:
        return self._state("chi_f")

    def _state(self, name: str) -> np.ndarray:
        q_cmd = np.zeros(len(self._in_views["q"]), self.lib.dtype)
        chi_f = np.zeros(len(self._out_views["chi_f"]), self.lib.dtype)
        real_p = ctypes.POINTER(self.lib.real)
        args = (q_cmd.ctypes.data_as(real_p), chi_f.ctypes.data_as(real_p))
        self.lib._get_state(self._mem, *args)
        return np.array(q_cmd if name == "q_cmd" else chi_f, dtype=np.float64)

    def _updated(self, params: Mapping[str, Any]) -> ctypes.Structure:
        """A copy of the current parameters updated by ``params``; KeyError or ValueError for
        an unknown name or a wrong size (before anything is changed)."""
        candidate = type(self._params).from_buffer_copy(self._params)
        for name, value in params.items():
            f = self._param_fields.get(name)
            if f is None:
                valid = ", ".join(self._param_fields)
                raise KeyError(f"{self.lib.name} has no parameter {name!r}; parameters: {valid}")
            try:
                flat = self.lib._signals[name].flatten(value)
            except ValueError as exc:
                raise ParameterError(str(exc)) from None
            if f["scalar"]:
                setattr(candidate, f["name"], float(flat[0]))
            else:
                _view(candidate, f["name"], self.lib.real)[:] = flat
        return candidate

    def _refusal(self, params: ctypes.Structure) -> str:
        """Which value of ``params`` is out of range and why, from ``NAME_params_refusal``."""
        index, why = self.lib._refusal_index(params)
        for f in self.lib.manifest.sections["c"]["params"]:
            size = int(f["size"])
            if 0 <= index < size:
                shape = self._shapes[f["signal"]]
                value = float(np.array(_view(params, f["name"], self.lib.real))[index])
                at = f"[{index % shape[0]}, {index // shape[0]}]" if shape[1] > 1 else ""
                at = at or ("" if f["scalar"] else f"[{index}]")
                return f"{f['signal']}{at} = {value!r}: {why}; nothing was changed"
            index -= size
        return "the parameters; nothing was changed"

    @staticmethod
    def _check_size(name: str, value: np.ndarray, size: int) -> None:
        if value.size != size:
            raise ParameterError(f"{name}: {value.size} values, expected {size}")


class StepBatch:
    """``steps`` rows of ``NAME_inputs`` and ``NAME_outputs`` for one controller, and the step.

    ``inputs`` and ``outputs`` are NumPy structured arrays laid out exactly as the C structs
    (fields by step-Function signal name: ``inputs["y_d"]`` is (steps, m); matrices are flat in
    column-major order, as in C; ``outputs["status"]`` the step's status). Fill a row's inputs,
    call :meth:`step` with its index, read the row's outputs: ``NAME_step`` reads and writes the
    rows in place. Rows are never cleared, so a batch can be filled ahead (set-points) and read
    afterwards (a log).
    """

    def __init__(self, controller: CController, steps: int) -> None:
        lib = controller.lib
        c = lib.manifest.sections["c"]
        self.controller = controller
        self.steps = int(steps)
        self.input_dtype = _dtype(lib.Inputs, c["inputs"], lib.dtype)
        self.output_dtype = _dtype(lib.Outputs, c["outputs"], lib.dtype)
        self.inputs = np.zeros(self.steps, self.input_dtype)
        self.outputs = np.zeros(self.steps, self.output_dtype)
        #: (rows, cols) of every field, as in the step Function
        self.shapes: dict[str, tuple[int, int]] = {
            name: controller._shapes[name]
            for name in (*self.input_dtype.names, *self.output_dtype.names)  # type: ignore[misc]
            if name != "status"
        }
        fn = lib.lib[f"{lib.name}_step"]  # a fresh function object: its own argtypes
        fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p]
        fn.restype = ctypes.c_int
        mem = ctypes.addressof(controller._mem)
        in0, in_size = self.inputs.ctypes.data, self.input_dtype.itemsize
        out0, out_size = self.outputs.ctypes.data, self.output_dtype.itemsize
        n = self.steps

        def step(k: int) -> int:
            """``NAME_step`` on row ``k`` (0 <= k < steps); returns its status."""
            if not 0 <= k < n:
                raise IndexError(f"step {k} outside the batch of {n}")
            status: int = fn(mem, in0 + k * in_size, out0 + k * out_size)
            return status

        #: ``NAME_step`` on row ``k`` (0 <= k < steps); returns its status
        self.step: Callable[[int], int] = step  # a closure: the cheapest call from Python


def load(folder: str | Path, spec: SpecLike | None = None) -> CLibrary:
    """The C controller built in ``folder`` (by ``compile --target c``). With ``spec`` (the
    Spec, Model or spec file it is to run), a :class:`~itasc_spec.provenance.StaleBuild` if the
    library was built from another version of it (its manifest's spec_sha256)."""
    lib = CLibrary(folder)
    if spec is not None:
        require_built_from(lib.folder / "manifest.json", lib.spec_sha256, spec)
    return lib
