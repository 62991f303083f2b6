"""The plausibility rules of :mod:`itasc_spec.model.status` as SX, for :class:`StepRules`.

Each function takes the flat symbols of a step (its outputs, per-step inputs or parameters, as
slices by signal name) and returns per status bit the condition (1/0) that sets it, so that a
bit several rules share is set once (or-ed, not summed). The C template renders the same rules
into ``NAME_step`` in the same order of operations, so the CasADi controller and the C capsule
decide alike even at a bound.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from itasc_spec.ranges import Range

if TYPE_CHECKING:
    from itasc_spec.model.signals import Signal
    from itasc_spec.model.status import Demand, JointLimits


def outside(v: ca.SX, lo: Sequence[float], hi: Sequence[float]) -> ca.SX:
    """1 if some element of ``v`` is below ``lo`` or above ``hi`` (infinite ends are not
    compared; NaN is not outside, as C's ``x < lo || x > hi`` is false for NaN), else 0."""
    terms = []
    for i in range(v.shape[0]):
        if math.isfinite(lo[i]):
            terms.append(v[i] < float(lo[i]))
        if math.isfinite(hi[i]):
            terms.append(v[i] > float(hi[i]))
    return any_of(terms)


def any_of(terms: Iterable[ca.SX]) -> ca.SX:
    result: ca.SX | None = None
    for t in terms:
        result = t if result is None else ca.logic_or(result, t)
    return ca.SX(0) if result is None else result


def refused(x: ca.SX, rng: Range, period: ca.SX) -> ca.SX:
    """1 if an element of the parameter ``x`` (flat, column-major) is outside ``rng`` (as
    ``NAME_params_refusal`` checks it: NaN and ±Inf are outside every range), else 0."""
    terms = []
    for k in range(x.shape[0]):
        e = x[k]
        lo = -rng.hi if rng.symmetric_off_diagonal and k % 6 != k // 6 else rng.lo
        low = e > lo if rng.lo_open and lo == rng.lo else e >= lo
        high = e * period <= rng.hi if rng.per_period else e <= rng.hi
        terms.append(ca.logic_not(ca.logic_and(low, high)))
    return any_of(terms)


def joint_torques(a: ca.SX, x: ca.SX, m: int, n: int) -> list[ca.SX]:
    """(Aᵀ x)_j for A flat column-major (m×n): Σ_i A_ij x_i, i ascending."""
    out = []
    for j in range(n):
        acc = a[m * j] * x[0]
        for i in range(1, m):
            acc = acc + a[i + m * j] * x[i]
        out.append(acc)
    return out


def reachable_rates(a: ca.SX, bound: np.ndarray, m: int, n: int) -> list[ca.SX]:
    """Σ_j |A_ij| bound_j for every output i, j ascending: the largest |ẏ_i| joints within
    ``bound`` can give."""
    out = []
    for i in range(m):
        acc = ca.fabs(a[i]) * float(bound[0])
        for j in range(1, n):
            acc = acc + ca.fabs(a[i + m * j]) * float(bound[j])
        out.append(acc)
    return out


def times(c: ca.SX, x: ca.SX, m: int) -> list[ca.SX]:
    """(C x)_i for C flat column-major (m×m): Σ_k C_ik x_k, k ascending."""
    out = []
    for i in range(m):
        acc = c[i] * x[0]
        for k in range(1, m):
            acc = acc + c[i + m * k] * x[k]
        out.append(acc)
    return out


def beyond(values: Sequence[ca.SX], bounds: Sequence[ca.SX | float]) -> ca.SX:
    """1 if some |values[i]| > bounds[i] (NaN is not), else 0; infinite bounds are skipped."""
    terms = []
    for v, b in zip(values, bounds, strict=True):
        if isinstance(b, float) and not math.isfinite(b):
            continue
        terms.append(ca.fabs(v) > b)
    return any_of(terms)


def or_bits(conditions: Mapping[int, list[ca.SX]]) -> ca.SX:
    """Σ bit · any(conditions of bit): each bit once."""
    total = ca.SX(0)
    for bit, conds in conditions.items():
        if conds:
            total = total + bit * any_of(conds)
    return total


def finite(x: ca.SX) -> ca.SX:
    """1 if every element of ``x`` is finite (x − x == 0 is false for NaN and ±Inf), else 0."""
    return ca.logic_not(any_of(ca.logic_not(x[i] - x[i] == 0) for i in range(x.shape[0])))


def demand_conditions(
    demands: Sequence[Demand],
    out: ca.SX,
    slices: Mapping[str, slice],
    inputs: Mapping[str, tuple[Signal, ca.SX]],
    limits: JointLimits,
) -> dict[int, list[ca.SX]]:
    """Per bit the condition of ``demands`` (status.DEMANDS) on the flat outputs ``out`` and the
    step inputs (by name: signal and symbols); none without A or the inputs. Only through a
    finite A: at a singularity (an A of Inf) the cause is not the input, and the step is
    held with NONFINITE_RESULT anyway."""
    conds: dict[int, list[ca.SX]] = {}
    if "A" not in slices or not inputs:
        return conds
    a = out[slices["A"]]
    n = limits.lower.size
    m = a.shape[0] // max(n, 1)
    if not (m and n):
        return conds
    reach = reachable_rates(a, limits.implausible, m, n)
    torque = limits.torque if limits.torque is not None else np.full(n, np.inf)
    for d in demands:
        if d.signal not in inputs:
            continue
        x = inputs[d.signal][1]
        if d.kind == "torque":
            cond = beyond(joint_torques(a, x, m, n), [float(t) for t in torque])
        else:
            v = (
                [x[i] for i in range(m)]
                if d.through is None
                else times(out[slices[d.through]], x, m)
            )
            cond = beyond(v, reach)
        conds.setdefault(int(d.bit), []).append(cond)
    ok = finite(a)  # C_y = A C_q Aᵀ + 𝔆_f: finite with A, for parameters in their ranges
    return {bit: [ca.logic_and(ok, any_of(c))] for bit, c in conds.items()}
