"""The CasADi step Function as a controller, through its zero-copy buffer interface.

Its steps follow the status and hold rules of :mod:`itasc_spec.model.status`, as the C capsule
and the FMU do: the same status bits, the same held steps. For a closed loop that logs every
step, :meth:`CasadiController.batch` gives a :class:`CasadiBatch`: per step one copy of the row's
inputs into the Function's input buffer, the evaluation, one copy of all outputs into the row.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.backends.base import ControllerBase
from itasc_spec.errors import ControllerError
from itasc_spec.manifest import Manifest
from itasc_spec.model import Model
from itasc_spec.model.signals import STATES, STEP_INPUTS, Signal, state_input, state_output
from itasc_spec.model.startup import function_step, search
from itasc_spec.model.status import HOLDS, Status, StepRules


class CasadiController(ControllerBase):
    """The step Function ``function`` (as the manifest ``data`` describes it) with the state,
    the parameters (the spec's, updated by ``params``) and the status rules; the start-up
    closure runs the model's branch search on the Function ``startup``
    (``Model.startup_function()``)."""

    def __init__(
        self,
        function: ca.Function,
        data: Manifest,
        params: Mapping[str, Any] | None = None,
        *,
        startup: ca.Function,
    ) -> None:
        self.f = function
        self._startup = function_step(startup)
        self.manifest = data
        names_in, names_out = list(function.name_in()), list(function.name_out())
        if names_in != [s.name for s in data.inputs] or names_out != [s.name for s in data.outputs]:
            raise ControllerError(f"the Function {function.name()} is not the manifest's step")
        for i in range(function.n_in()):
            if not function.sparsity_in(i).is_dense():
                raise ControllerError(f"input {names_in[i]} is not dense")
        for i in range(function.n_out()):
            if not function.sparsity_out(i).is_dense():
                raise ControllerError(f"output {names_out[i]} is not dense")
        self.rules = self.step_rules
        # the step and its status bits in one evaluation: the rules' SX appended to the Function
        self.checked = _with_status_bits(function, self.rules, data.parameters)
        self._buf, self._eval = self.checked.buffer()
        # one contiguous input buffer, the step inputs first (one copy per step for a batch)
        order = [names_in.index(k) for k in STEP_INPUTS]
        order += [i for i in range(len(names_in)) if i not in order]
        self._in_all = np.zeros(sum(function.nnz_in(i) for i in order))
        self._in: dict[str, np.ndarray] = {}
        at = 0
        for i in order:
            arr = self._in_all[at : at + function.nnz_in(i)]
            at += arr.size
            self._in[names_in[i]] = arr
            self._buf.set_arg(i, memoryview(arr))  # type: ignore[call-arg, arg-type]
        self._n_step_in = sum(self._in[k].size for k in STEP_INPUTS)
        self._step_in = self._in_all[: self._n_step_in]
        self._out_all = np.zeros(self.rules.size)
        self._out: dict[str, np.ndarray] = {}
        for i, s in enumerate(data.outputs):
            self._out[s.name] = self._out_all[self.rules.slices[s.name]]
            self._buf.set_res(i, memoryview(self._out[s.name]))  # type: ignore[call-arg, arg-type]
        self._bits = np.zeros(4)
        self._buf.set_res(len(data.outputs), memoryview(self._bits))  # type: ignore[call-arg, arg-type]
        # state input ← the output it is carried from (q_cmd ← q_cmd_next, chi_f_guess ← chi_f,
        # qdot_d_prev ← qdot_d)
        self._carry = [(self._in[state_input(s)], self._out[state_output(s)]) for s in STATES]
        self._state = {state_input(s): self._in[state_input(s)] for s in STATES}
        self._params = {s.name: s for s in data.parameters}
        for name in self._params:  # the spec's values, checked by the loader against the ranges
            self._in[name][:] = data.signal(name).flatten(data.defaults[name])
        if params:
            for name, flat in self.check_parameters(params, period_fixed=False).items():
                self._in[name][:] = flat
        self.reset(np.asarray(data.nominal_q))

    # --- the contract ---------------------------------------------------------------------------

    def evaluate(self, **inputs: Any) -> dict[str, np.ndarray]:
        out = self.f(**inputs)
        return {
            s.name: s.shaped(np.asarray(out[s.name]).ravel(order="F"))
            for s in self.manifest.outputs
        }

    def close_loop(self, q: np.ndarray) -> tuple[np.ndarray, bool]:
        data = self.manifest
        ws = np.asarray(data.warm_start, dtype=float)
        result = search(self._startup, q, ws, data.n_tasks, data.startup.seeds)
        return result.chi, bool(result.closed.all())

    @staticmethod
    def of(model: Model, params: Mapping[str, Any] | None = None) -> CasadiController:
        """The controller of ``model`` in this process (no files): its step and start-up
        Functions and its manifest."""
        from itasc_spec.manifest import manifest

        step, startup = model.step_function(), model.startup_function()
        return CasadiController(step, manifest(model), params, startup=startup)

    def set_state(self, q_cmd: np.ndarray, chi_f: np.ndarray) -> None:
        """q_cmd and χ_f; the command starts from rest (qdot_d_prev = 0), as NAME_set_state."""
        self._in["q_cmd"][:] = q_cmd
        self._in["chi_f_guess"][:] = chi_f
        self._in["qdot_d_prev"][:] = 0.0

    @property
    def parameters(self) -> dict[str, np.ndarray]:
        return {name: s.shaped(self._in[name]) for name, s in self._params.items()}

    def set_parameters(self, params: Mapping[str, Any]) -> None:
        """All or nothing, with the ranges the C and FMU controllers demand; the period is
        fixed once the controller is made (as ``NAME_init`` fixes it)."""
        for name, flat in self.check_parameters(params).items():
            self._in[name][:] = flat

    def step_inputs(self, values: tuple[Any, ...]) -> dict[str, np.ndarray]:
        for name, value in zip(STEP_INPUTS, values, strict=True):
            self._in[name][:] = 0.0 if value is None else value
        status = self._run()
        out = {s.name: s.shaped(self._out[s.name]) for s in self.manifest.outputs}
        out["status"] = np.array(status)
        return out

    def _run(self) -> int:
        """One step on the inputs in the buffer, under the status rules; its status."""
        self._eval()
        check, held, warned, bad_inputs = self._bits.tolist()  # StepRules.status, inlined
        if bad_inputs:  # as the C step: nothing computed
            self.rules.not_computed(self._out_all, self._state)
            status = int(bad_inputs)
        else:
            status = int(check) | int(held)
            if status & HOLDS:
                self.rules.hold(self._out_all, self._state)
            else:
                status |= int(warned)
        # the state ← the (held) outputs: a held step keeps q_cmd and χ_f, its velocity is 0
        for state, value in self._carry:
            np.copyto(state, value)
        self._status = status
        return status

    @property  # type: ignore[override]
    def status(self) -> Status:
        return Status(self._status)

    @status.setter
    def status(self, value: Status) -> None:
        self._status = int(value)

    def batch(self, steps: int) -> CasadiBatch:
        return CasadiBatch(self, steps)

    # --- state ----------------------------------------------------------------------------------

    @property
    def q_cmd(self) -> np.ndarray:
        return self._in["q_cmd"].copy()

    @property
    def chi_f(self) -> np.ndarray:
        return self._in["chi_f_guess"].copy()


class CasadiBatch:
    """A :class:`~itasc_spec.backends.base.Batch` for :class:`CasadiController`: per step one
    copy of the row's inputs into the Function's input buffer, the step, one copy of all outputs
    into the row (and its status)."""

    def __init__(self, controller: CasadiController, steps: int) -> None:
        c = controller
        self.controller = c
        self.steps = int(steps)
        data = c.manifest
        self.inputs = np.zeros(
            self.steps, np.dtype([(s.name, np.float64, (s.size,)) for s in data.step_inputs])
        )
        n_out = c.rules.size
        # float64 rows of all outputs, then the status (int32) in one more 8-byte column
        self._raw = np.zeros((self.steps, n_out + 1))
        dtype = np.dtype(
            {
                "names": [*(s.name for s in data.outputs), "status"],
                "formats": [*((np.float64, (s.size,)) for s in data.outputs), np.int32],
                "offsets": [*(8 * c.rules.slices[s.name].start for s in data.outputs), 8 * n_out],
                "itemsize": 8 * (n_out + 1),
            }
        )
        self.outputs = self._raw.view(dtype).reshape(self.steps)
        self.shapes: dict[str, tuple[int, int]] = {
            s.name: s.shape for s in (*data.step_inputs, *data.outputs)
        }
        self._in_rows = self.inputs.view(np.float64).reshape(self.steps, -1)
        self._out_rows = self._raw[:, :n_out]
        self._status = self.outputs["status"]

    def step(self, k: int) -> int:
        if not 0 <= k < self.steps:
            raise IndexError(f"step {k} outside the batch of {self.steps}")
        c = self.controller
        np.copyto(c._step_in, self._in_rows[k])
        status = c._run()
        np.copyto(self._out_rows[k], c._out_all)
        self._status[k] = status
        return status


def _with_status_bits(
    f: ca.Function, rules: StepRules, parameters: tuple[Signal, ...]
) -> ca.Function:
    """``f`` with one more output, ``status_bits``: the rules' bits of its outputs and step
    inputs (:attr:`StepRules.function`, inlined). The outputs are computed by the same
    operations as ``f``'s, so they are the same numbers."""
    if not f.is_a("SXFunction"):
        raise ControllerError(f"the Function {f.name()} is not an SX Function")
    ins = f.sx_in()
    outs = f.call(ins)
    names_in = list(f.name_in())
    flat_out = ca.vertcat(*[ca.vec(o) for o in outs])
    flat_in = ca.vertcat(*[ca.vec(ins[names_in.index(k)]) for k in STEP_INPUTS])
    flat_params = ca.vertcat(*[ca.vec(ins[names_in.index(s.name)]) for s in parameters])
    bits = rules.function.call([flat_out, flat_in, flat_params])[0]
    return ca.Function(
        f.name(), ins, [*outs, bits], names_in, [*f.name_out(), "status_bits"], {"cse": True}
    )
