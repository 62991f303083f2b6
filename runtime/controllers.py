"""The generated controller behind one interface, whatever the backend (casadi, c, fmu).

A controller keeps its state between steps as the real thing does: the joint command q_cmd
(integrated from q̇_d) and the feature coordinates χ_f (the warm start of the next closure).

The closed loop steps a controller through a *batch* (:func:`make_batch`): one row of inputs and
one of outputs per step, preallocated NumPy structured arrays that are filled ahead
(set-points) and read afterwards (the log). The C backend steps the rows in place
(:class:`itasc_spec.backends.c.loader.StepBatch`); the CasADi Function through its buffers with
one copy in and one out; any other controller through its ``step`` (:class:`GenericBatch`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import casadi as ca
import numpy as np

from itasc_spec.ranges import first_refusal

STEP_INPUTS = ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")
_STATE = ("q_cmd", "chi_f_guess")


class Controller(Protocol):
    """One controller instance; ``step`` returns the step Function's outputs by name."""

    def reset(self, q0: np.ndarray, chi_guess: np.ndarray) -> None: ...

    def set_parameters(self, params: Mapping[str, np.ndarray]) -> None: ...

    def step(
        self,
        q: np.ndarray,
        tau_ext: np.ndarray,
        y_d: np.ndarray,
        y_d_dot: np.ndarray,
        tau_y_d: np.ndarray,
        tau_y_d_dot: np.ndarray,
    ) -> dict[str, np.ndarray]: ...


class Batch(Protocol):
    """``steps`` rows of step inputs and outputs and the step on a row (see the module doc).

    ``inputs`` has the fields :data:`STEP_INPUTS`; ``outputs`` one field per step-Function
    output (flat, column-major) and, if the backend reports one, ``status``; ``shapes`` gives
    every field's (rows, cols). ``outputs`` may be allocated by the first step."""

    inputs: np.ndarray
    outputs: np.ndarray
    shapes: dict[str, tuple[int, int]]

    def step(self, k: int) -> int: ...


def make_batch(controller: Controller, steps: int, n: int, m: int) -> Batch:
    """The fastest :class:`Batch` ``controller`` offers (its ``batch(steps)``), else a
    :class:`GenericBatch` over its ``step``; ``n`` joints, ``m`` outputs."""
    batch = getattr(controller, "batch", None)
    if batch is not None:
        try:
            return batch(steps)  # type: ignore[no-any-return]
        except NotImplementedError:
            pass
    return GenericBatch(controller, steps, n, m)


def _input_dtype(n: int, m: int) -> np.dtype[Any]:
    sizes = (n, n, m, m, m, m)
    return np.dtype([(name, np.float64, (k,)) for name, k in zip(STEP_INPUTS, sizes, strict=True)])


class GenericBatch:
    """A :class:`Batch` over any controller's ``step``: row views in, its outputs copied into
    the row (the output fields are made from the first step's outputs)."""

    def __init__(self, controller: Controller, steps: int, n: int, m: int) -> None:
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


class CasadiController:
    """The CasADi step Function evaluated through its zero-copy buffer interface."""

    def __init__(self, function: ca.Function, params: Mapping[str, np.ndarray]) -> None:
        self.f = function
        self._buf, self._eval = function.buffer()
        names_in = function.name_in()
        for i, name in enumerate(names_in):
            if not function.sparsity_in(i).is_dense():
                raise ValueError(f"input {name} is not dense")
        # one contiguous input buffer, the step inputs first (one copy per step for a batch)
        order = [names_in.index(k) for k in STEP_INPUTS if k in names_in]
        order += [i for i in range(len(names_in)) if i not in order]
        self._in_all = np.zeros(sum(function.nnz_in(i) for i in order))
        self._in: dict[str, np.ndarray] = {}
        at = 0
        for i in order:
            arr = self._in_all[at : at + function.nnz_in(i)]
            at += arr.size
            self._in[names_in[i]] = arr
            self._buf.set_arg(i, memoryview(arr))  # type: ignore[call-arg, arg-type]
        self._n_step_in = sum(self._in[k].size for k in STEP_INPUTS if k in self._in)
        self._out_all = np.zeros(sum(function.nnz_out(i) for i in range(function.n_out())))
        self._out_raw: list[np.ndarray] = []
        at = 0
        for i in range(function.n_out()):
            arr = self._out_all[at : at + function.nnz_out(i)]
            at += arr.size
            self._out_raw.append(arr)
            self._buf.set_res(i, memoryview(arr))  # type: ignore[call-arg, arg-type]
        self._sparsity = [function.sparsity_out(i) for i in range(function.n_out())]
        self.set_parameters(params)

    def set_parameters(self, params: Mapping[str, np.ndarray]) -> None:
        """All or nothing, with the ranges the C and FMU controllers demand
        (:mod:`itasc_spec.ranges`): KeyError or ValueError, and nothing changed."""
        names = [n for n in self._in if n not in STEP_INPUTS and n not in _STATE]
        new: dict[str, np.ndarray] = {}
        for name, value in params.items():
            if name not in names:
                raise KeyError(f"no parameter {name!r}; parameters: {', '.join(names)}")
            flat = np.asarray(value, dtype=float).reshape(-1, order="F")
            if flat.size != self._in[name].size:
                raise ValueError(f"{name}: {flat.size} values, expected {self._in[name].size}")
            new[name] = flat
        refused = first_refusal({n: self._in[n] for n in names} | new)
        if refused is not None:
            bad, index, x, why = refused
            raise ValueError(f"{bad}[{index}] = {x!r} refused: {why}; nothing was changed")
        for name, flat in new.items():
            self._in[name][:] = flat

    def reset(self, q0: np.ndarray, chi_guess: np.ndarray) -> None:
        self._in["q_cmd"][:] = q0
        self._in["chi_f_guess"][:] = chi_guess

    def _output(self, i: int) -> np.ndarray:
        sp = self._sparsity[i]
        raw = self._out_raw[i]
        if sp.is_dense():
            return raw.reshape(sp.shape, order="F").copy() if sp.size2() > 1 else raw.copy()
        dense = np.zeros(sp.shape)
        rows, cols = sp.get_triplet()
        dense[rows, cols] = raw
        return dense

    def step(
        self,
        q: np.ndarray,
        tau_ext: np.ndarray,
        y_d: np.ndarray,
        y_d_dot: np.ndarray,
        tau_y_d: np.ndarray,
        tau_y_d_dot: np.ndarray,
    ) -> dict[str, np.ndarray]:
        for name, value in zip(
            STEP_INPUTS, (q, tau_ext, y_d, y_d_dot, tau_y_d, tau_y_d_dot), strict=True
        ):
            self._in[name][:] = value
        self._eval()
        out = {name: self._output(i) for i, name in enumerate(self.f.name_out())}
        if np.all(np.isfinite(out["q_cmd_next"])):
            self._in["q_cmd"][:] = out["q_cmd_next"]
            self._in["chi_f_guess"][:] = out["chi_f"]
        return out

    def batch(self, steps: int) -> CasadiBatch:
        """A :class:`Batch` over this Function's buffers (dense outputs only)."""
        if not all(sp.is_dense() for sp in self._sparsity) or set(STEP_INPUTS) - set(self._in):
            raise NotImplementedError("batch: sparse outputs or missing step inputs")
        return CasadiBatch(self, steps)


class CasadiBatch:
    """A :class:`Batch` for :class:`CasadiController`: per step one copy of the row's inputs
    into the Function's input buffer, the evaluation, one copy of all outputs into the row."""

    def __init__(self, controller: CasadiController, steps: int) -> None:
        c, f = controller, controller.f
        self.controller = c
        self.steps = int(steps)
        self.inputs = np.zeros(self.steps, _input_dtype(c._in["q"].size, c._in["y_d"].size))
        names_out = f.name_out()
        self.outputs = np.zeros(
            self.steps,
            np.dtype([(k, np.float64, (f.nnz_out(i),)) for i, k in enumerate(names_out)]),
        )
        self.shapes: dict[str, tuple[int, int]] = {
            name: (self.inputs.dtype[name].shape[0], 1) for name in STEP_INPUTS
        }
        for i, name in enumerate(names_out):
            self.shapes[name] = (int(f.size1_out(i)), int(f.size2_out(i)))
        self._in_rows = self.inputs.view(np.float64).reshape(self.steps, -1)
        self._out_rows = self.outputs.view(np.float64).reshape(self.steps, -1)
        self._in_step = c._in_all[: c._n_step_in]
        self._q_next = c._out_raw[names_out.index("q_cmd_next")]
        self._chi = c._out_raw[names_out.index("chi_f")]
        self._q_cmd, self._chi_guess = c._in["q_cmd"], c._in["chi_f_guess"]
        self._eval = c._eval

    def step(self, k: int) -> int:
        if not 0 <= k < self.steps:
            raise IndexError(f"step {k} outside the batch of {self.steps}")
        np.copyto(self._in_step, self._in_rows[k])
        self._eval()
        np.copyto(self._out_rows[k], self.controller._out_all)
        if np.isfinite(self._q_next).all():
            np.copyto(self._q_cmd, self._q_next)
            np.copyto(self._chi_guess, self._chi)
        return 0
