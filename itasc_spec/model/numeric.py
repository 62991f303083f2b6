"""The step Function called with NumPy and returning NumPy (``Model.step``).

A ``casadi.Function`` returns CasADi ``DM`` values; a NumPy function applied to one (``np.ravel``,
``np.linalg.norm``, ``np.concatenate``) warns (CasADi's FutureWarning of issue #2959) and its
result type follows CasADi's. ``Model.step`` converts once: every output is a float64 array,
a vector 1-D (its length), a matrix 2-D (its shape).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.model.signals import Role, Signal

# the signal inputs (measured, set-points, the state), never defaulted: a forgotten tau_ext or
# y_d must not silently read zero; the parameters default to the spec's values


def _value(signal: Signal, value: Any) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    rows, cols = signal.shape
    if arr.size != rows * cols or (arr.ndim == 2 and arr.shape != signal.shape) or arr.ndim > 2:
        want = (rows,) if cols == 1 else (rows, cols)
        raise ValueError(f"input {signal.name}: shape {arr.shape}, expected {want}")
    return arr.reshape(rows, cols)


def call(
    function: ca.Function,
    inputs: Sequence[Signal],
    outputs: Sequence[Signal],
    given: Mapping[str, Any],
    defaults: Mapping[str, np.ndarray],
) -> dict[str, np.ndarray]:
    """``function`` on ``given`` (by input name; parameters missing from it taken from
    ``defaults``), its outputs as NumPy arrays: vectors 1-D, matrices 2-D."""
    names = [s.name for s in inputs]
    unknown = [k for k in given if k not in names]
    if unknown:
        raise KeyError(f"no input {unknown[0]!r}; the inputs are {', '.join(names)}")
    missing = [s.name for s in inputs if s.role is not Role.PARAMETER and s.name not in given]
    if missing:
        raise KeyError(
            f"missing inputs {', '.join(missing)}: every signal is given (zeros where nothing "
            "is measured or desired); only the parameters default to the spec's values"
        )
    args = {
        s.name: _value(s, given[s.name] if s.name in given else defaults[s.name]) for s in inputs
    }
    out = function(**args)
    result: dict[str, np.ndarray] = {}
    for s in outputs:
        value = np.array(out[s.name].full(), dtype=float)
        result[s.name] = value.reshape(-1) if s.shape[1] == 1 else value
    return result
