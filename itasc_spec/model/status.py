"""Status bits and hold rules of a controller step, the same for every backend.

One step of any generated controller (the CasADi Function driven from Python, the C capsule,
the FMU) follows these rules:

1. a non-finite per-step input (q, tau_ext, a set-point) holds the step at once: status
   ``NONFINITE_INPUT``, the kernel is not run, the outputs other than :data:`GUARDED` are NaN;
   so does a finite input outside its plausible range (:data:`INPUT_BOUNDS`, the signal
   table's :mod:`~itasc_spec.model.plausibility` ranges) or a parameter outside its range
   (``INVALID_PARAMS``), with those bits alone;
2. otherwise the step Function runs; each :data:`THRESHOLDS` entry compares an output with a
   :class:`Tolerances` value (NaN fails every comparison), a :data:`GUARDED` output that is
   not finite sets ``NONFINITE_RESULT``, each :data:`RESULT_BOUNDS` entry sets its bit
   when a joint's value is beyond its bound (``IMPLAUSIBLE_RESULT``; NaN is not beyond), and
   each :data:`DEMANDS` entry when a set-point asks more than the joints can give through A;
3. a step with a :data:`HOLDS` bit is *held*: the :data:`GUARDED` outputs are replaced, those
   of :data:`HELD_AT_STATE` (``q_cmd_next``, ``chi_f``) by the controller's state and the
   velocities by 0, and the state becomes these held outputs: q_cmd and χ_f as they were, the
   command's velocity (``qdot_d_prev`` of the next step) 0, since the held command stands still;
   any other step is *taken*: the state becomes the outputs, each :data:`JOINT_BOUNDS` entry
   adds its warning bit if a joint leaves its limit and each :data:`FLAGS` entry its bit when
   the limit handling acted (``SATURATED``, ``TASK_SCALED``) or a travel bound cut a force
   output (``CONTACT_LOST``).

A controller ``NAME_init`` has not accepted refuses its steps (``NOT_INITIALISED``, q_cmd = q):
the C capsule's guard; the Python controllers are initialised when they are made.

The C template renders :data:`THRESHOLDS`, :data:`GUARDED`, :data:`RESULT_BOUNDS`,
:data:`JOINT_BOUNDS`, :data:`INPUT_BOUNDS`, :data:`DEMANDS` and :data:`FLAGS` into
``NAME_check``, ``NAME_hold``, ``NAME_implausible_inputs``, ``NAME_demands`` and
``NAME_step``; :class:`StepRules` builds them as one SX Function (a CasADi controller appends
it to its step) and holds a step's flat outputs in NumPy. To add a status bit:
a member of :class:`Status`, its meaning in :data:`MEANINGS`, and the rule that sets it.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.model import input_rules as rules
from itasc_spec.model.signals import Signal, state_input


class Status(enum.IntFlag):
    """Bits of the status a controller step returns (``NAME_OK`` … in the C header).

    A step with any of the :data:`HOLDS` bits is held: it outputs the held q_cmd and zero
    velocity and leaves the controller's state as it was. ``SINGULAR_JF``, ``SINGULAR_A``,
    ``VELOCITY_LIMIT`` and ``JOINT_LIMIT`` alone are warnings about a step that was taken.
    A step refused with ``NOT_INITIALISED`` has no state to hold: it outputs q_cmd = q.
    """

    OK = 0
    NONFINITE_INPUT = 1  # a NaN/Inf in the step inputs (q, tau_ext, setpoints)
    CLOSURE_NOT_CONVERGED = 2  # ‖loop-closure error‖ of some task above Tolerances.closure
    SINGULAR_JF = 4  # some task's J_f (= −J_vkc) near-singular: Hadamard ratio < jf_ratio
    SINGULAR_A = 8  # rows of A W_q^-1/2 near-dependent: Hadamard ratio < a_ratio
    NONFINITE_RESULT = 16  # the step produced a NaN/Inf (e.g. exactly at a singularity)
    INVALID_PARAMS = 32  # set_params/init refused: non-finite or out of range parameters
    VELOCITY_LIMIT = 64  # a taken step's |qdot_d| exceeds a joint's velocity limit (a warning)
    JOINT_LIMIT = 128  # a taken step's q_cmd is outside a joint's position limits (a warning)
    SATURATED = 256  # a taken step holds some joint at a bound of its velocity (the limits)
    TASK_SCALED = 512  # a taken step's task velocity is scaled down (task_scale < 1)
    IMPLAUSIBLE_RESULT = 1024  # a |qdot_d| beyond what any limit allows (held)
    NOT_INITIALISED = 2048  # step or set_params on a controller NAME_init did not accept
    IMPLAUSIBLE_MEASUREMENT = 4096  # q or tau_ext beyond its plausible range (held)
    IMPLAUSIBLE_SETPOINT = 8192  # y_d beyond its range, or tau_y_d beyond the joints' (held)
    IMPLAUSIBLE_RATE = 16384  # y_d_dot or tau_y_d_dot beyond what the limits allow (held)
    CONTACT_LOST = 32768  # a force output stopped by its travel bound (a warning)


# A step with one of these bits is held (NAME_HOLDS in the header).
HOLDS = (
    Status.NONFINITE_INPUT
    | Status.CLOSURE_NOT_CONVERGED
    | Status.NONFINITE_RESULT
    | Status.IMPLAUSIBLE_RESULT
    | Status.NOT_INITIALISED
    | Status.INVALID_PARAMS
    | Status.IMPLAUSIBLE_MEASUREMENT
    | Status.IMPLAUSIBLE_SETPOINT
    | Status.IMPLAUSIBLE_RATE
)

# What each bit means (NAME: the controller's macro prefix).
MEANINGS: dict[Status, str] = {
    Status.OK: "the step was taken",
    Status.NONFINITE_INPUT: "NaN/Inf in the inputs (held)",
    Status.CLOSURE_NOT_CONVERGED: "a loop-closure residual is above NAME_CLOSURE_TOL (held)",
    Status.SINGULAR_JF: "a task's J_f is near-singular (Hadamard ratio < NAME_JF_RATIO_TOL)",
    Status.SINGULAR_A: "A is near rank-deficient (Hadamard ratio < NAME_A_RATIO_TOL)",
    Status.NONFINITE_RESULT: "the step gave NaN/Inf (held)",
    Status.INVALID_PARAMS: "parameters refused: non-finite or out of range (a step: held)",
    Status.VELOCITY_LIMIT: "a |qdot_d| above its joint's NAME_QDOT_MAX (the step is taken)",
    Status.JOINT_LIMIT: "a q_cmd outside NAME_Q_MIN .. NAME_Q_MAX (the step is taken)",
    Status.SATURATED: "a joint held at a bound of the joint limit handling (the step is taken)",
    Status.TASK_SCALED: "the task slowed down to stay within the joint limits (task_scale < 1)",
    Status.IMPLAUSIBLE_RESULT: "a |qdot_d| above NAME_QDOT_IMPLAUSIBLE (held)",
    Status.NOT_INITIALISED: "NAME_init has not accepted this controller (refused)",
    Status.IMPLAUSIBLE_MEASUREMENT: "q or tau_ext outside NAME_Q_PLAUSIBLE_MIN .. _MAX or "
    "NAME_TAU_EXT_PLAUSIBLE_MIN .. _MAX (held)",
    Status.IMPLAUSIBLE_SETPOINT: "y_d outside NAME_Y_D_PLAUSIBLE_MIN .. _MAX, or joint torques "
    "A^T tau_y_d beyond NAME_TAU_EXT_PLAUSIBLE_MAX (held)",
    Status.IMPLAUSIBLE_RATE: "y_d_dot or C_y tau_y_d_dot beyond what NAME_QDOT_IMPLAUSIBLE "
    "allows through A (held)",
    Status.CONTACT_LOST: "a force output reached its travel bound: contact not found or lost "
    "(the step is taken, the output holds its position)",
}


@dataclass(frozen=True)
class Tolerances:
    """The thresholds of the status checks (the start-up closure's: manifest.StartupInfo)."""

    closure: float = 1e-6  # [m|rad] residual above which CLOSURE_NOT_CONVERGED is set
    jf_ratio: float = 1e-3  # Hadamard ratio |det J| / Π‖J_:,i‖ below which J_f is singular
    a_ratio: float = 1e-3  # the same for the rows of A W_q^-1/2 (sqrt(det G / Π G_ii))
    # A step whose |qdot_d,i| exceeds this many times joint i's velocity limit (or, for a joint
    # without one, implausible_qdot [rad/s|m/s]) is beyond what any limit allows: it is held
    # (IMPLAUSIBLE_RESULT), so one absurd sample cannot move q_cmd, and the state, for good.
    implausible_factor: float = 10.0
    implausible_qdot: float = 100.0

    def to_json(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @staticmethod
    def from_json(data: Mapping[str, float]) -> Tolerances:
        return Tolerances(
            closure=float(data["closure"]),
            jf_ratio=float(data["jf_ratio"]),
            a_ratio=float(data["a_ratio"]),
            implausible_factor=float(data["implausible_factor"]),
            implausible_qdot=float(data["implausible_qdot"]),
        )


@dataclass(frozen=True)
class Threshold:
    """``bit`` is set when an element of the output ``signal`` is not at most (``at_most``) or
    at least the tolerance named ``tolerance`` (a :class:`Tolerances` field); NaN sets it."""

    bit: Status
    signal: str
    at_most: bool
    tolerance: str

    @property
    def op(self) -> str:
        return "<=" if self.at_most else ">="


@dataclass(frozen=True)
class JointBound:
    """``bit`` of a step whose output ``signal`` (one value per joint) leaves the joint's
    ``velocity`` limit or its ``implausible`` bound (|x| above it), or its ``position`` limits
    (x outside them); NaN leaves none."""

    bit: Status
    signal: str
    limit: str  # "velocity", "implausible" or "position"


THRESHOLDS: tuple[Threshold, ...] = (
    Threshold(Status.CLOSURE_NOT_CONVERGED, "closure_residual", True, "closure"),
    Threshold(Status.SINGULAR_JF, "jf_ratio", False, "jf_ratio"),
    Threshold(Status.SINGULAR_A, "a_ratio", False, "a_ratio"),
)
# The outputs a step must give finite (else NONFINITE_RESULT), in this order; a held step gives
# for each its state if it is one of HELD_AT_STATE, else zero.
GUARDED: tuple[str, ...] = ("q_cmd_next", "qdot_d", "ydot_d", "chi_f")
HELD_AT_STATE: tuple[str, ...] = ("q_cmd_next", "chi_f")
# checked on every computed step, with the thresholds: their bits hold the step
RESULT_BOUNDS: tuple[JointBound, ...] = (
    JointBound(Status.IMPLAUSIBLE_RESULT, "qdot_d", "implausible"),
)
# checked on a taken step: warnings
JOINT_BOUNDS: tuple[JointBound, ...] = (
    JointBound(Status.VELOCITY_LIMIT, "qdot_d", "velocity"),
    JointBound(Status.JOINT_LIMIT, "q_cmd_next", "position"),
)


@dataclass(frozen=True)
class InputBound:
    """``bit`` of a step whose per-step input ``signal`` has an element outside its plausible
    range (:attr:`Signal.plausible <itasc_spec.model.signals.Signal.plausible>`; NaN is not
    outside). Checked before the step is computed: it holds the step as a non-finite input
    does (the kernel is not run)."""

    bit: Status
    signal: str


@dataclass(frozen=True)
class Demand:
    """``bit`` of a computed step whose input ``signal`` demands more of the joints than is
    plausible, seen through the outputs A (and ``through``, e.g. C_y):

    - ``torque``: the joint torques Aᵀ x (virtual work: ẏ = A q̇) beyond the plausible
      |tau_ext| of :class:`JointLimits` (``torque``);
    - ``rate``: an output velocity |(M x)_i| (M: the identity, or the output ``through``) beyond
      Σ_j |A_ij| q̇_implausible,j, the most the joints could give at ``implausible`` speeds.

    Checked only when A is finite: at a singularity, where A is not, the
    step is held with NONFINITE_RESULT and the input is not the cause; NaN is not beyond."""

    bit: Status
    signal: str
    kind: str  # "torque" or "rate"
    through: str | None = None


# checked before the step is computed, with the parameters' ranges (INVALID_PARAMS, itasc_spec.
# ranges) and after the finiteness of the inputs: their bits hold the step, nothing computed
INPUT_BOUNDS: tuple[InputBound, ...] = (
    InputBound(Status.IMPLAUSIBLE_MEASUREMENT, "q"),
    InputBound(Status.IMPLAUSIBLE_MEASUREMENT, "tau_ext"),
    InputBound(Status.IMPLAUSIBLE_SETPOINT, "y_d"),
)
# checked on every computed step, with RESULT_BOUNDS: their bits hold the step
DEMANDS: tuple[Demand, ...] = (
    Demand(Status.IMPLAUSIBLE_SETPOINT, "tau_y_d", "torque"),
    Demand(Status.IMPLAUSIBLE_RATE, "y_d_dot", "rate"),
    Demand(Status.IMPLAUSIBLE_RATE, "tau_y_d_dot", "rate", "C_y"),
)


@dataclass(frozen=True)
class Flag:
    """``bit`` of a taken step where an element of the output ``signal`` is not ``idle`` (the
    limit handling's outputs: the saturation mask not 0, the task scaling not 1; the travel
    bound's velocity cut not 0)."""

    bit: Status
    signal: str
    idle: float


# checked on a taken step, with JOINT_BOUNDS: warnings; what the joint limit handling did
# (model/sns.py), a force output stopped by its travel bound (model/control.py)
FLAGS: tuple[Flag, ...] = (
    Flag(Status.SATURATED, "saturation", 0.0),
    Flag(Status.TASK_SCALED, "task_scale", 1.0),
    Flag(Status.CONTACT_LOST, "ydot_cut", 0.0),
)


@dataclass(frozen=True)
class JointLimits:
    """Per joint: position limits and velocity limit (±inf: none), the |qdot_d| beyond
    which a step is implausible (Tolerances.implausible_factor × the velocity limit, or
    implausible_qdot for a joint without one), and the |torque| beyond which one is (the
    plausible range of tau_ext: :mod:`itasc_spec.model.plausibility`; inf: none)."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    implausible: np.ndarray
    torque: np.ndarray | None = None

    @staticmethod
    def of(
        lower: np.ndarray,
        upper: np.ndarray,
        velocity: np.ndarray,
        tolerances: Tolerances,
        torque: np.ndarray | None = None,
    ) -> JointLimits:
        v = np.asarray(velocity, dtype=float)
        implausible = np.where(
            np.isfinite(v), tolerances.implausible_factor * v, tolerances.implausible_qdot
        )
        tau = np.full(v.shape, np.inf) if torque is None else np.asarray(torque, dtype=float)
        return JointLimits(np.asarray(lower), np.asarray(upper), v, implausible, tau)


def _fails(v: ca.SX, lo: np.ndarray, hi: np.ndarray, strict: bool) -> ca.SX:
    """1 if an element of ``v`` is outside [lo, hi], else 0; NaN is outside if ``strict`` (a
    threshold, finiteness) and inside otherwise (a joint bound: C's ``fabs(x) > b`` is false
    for NaN). Infinite ends are not compared; a symmetric range is one comparison of |x|."""
    terms = []
    for i in range(v.shape[0]):
        x, a, b = v[i], float(lo[i]), float(hi[i])
        if a == -b and math.isfinite(b):
            terms.append(ca.fabs(x) <= b if strict else ca.fabs(x) > b)
            continue
        ends = []
        if math.isfinite(a):
            ends.append(x >= a if strict else x < a)
        if math.isfinite(b):
            ends.append(x <= b if strict else x > b)
        if not ends and strict:
            ends.append(x == x)  # NaN only
        terms += ends
    if not terms:
        return ca.SX(0)
    combine = ca.logic_and if strict else ca.logic_or
    result = terms[0]
    for term in terms[1:]:
        result = combine(result, term)
    return ca.logic_not(result) if strict else result


class StepRules:
    """The rules above over one flat output vector: the step Function's outputs concatenated in
    their order, each column-major (as a CasADi buffer or a batch row holds them).

    The checks are one SX expression (:attr:`function`: the flat outputs, step inputs and
    parameters → the bits of ``NAME_check``, of :data:`RESULT_BOUNDS` and :data:`DEMANDS`, of
    :data:`JOINT_BOUNDS` and :data:`FLAGS`, and of the inputs: ``NONFINITE_INPUT`` alone, else
    :data:`INPUT_BOUNDS` and the parameters' ranges), so that a controller evaluating the step
    in CasADi can append them to its Function and get the status from the same evaluation
    (:meth:`status`)."""

    def __init__(
        self,
        outputs: Sequence[Signal],
        tolerances: Tolerances,
        limits: JointLimits,
        step_inputs: Sequence[Signal] = (),
        parameters: Sequence[Signal] = (),
    ) -> None:
        self.slices: dict[str, slice] = {}
        at = 0
        for s in outputs:
            self.slices[s.name] = slice(at, at + s.size)
            at += s.size
        self.size = at
        big = float(np.finfo(float).max)  # ±inf fail the finiteness test, as NaN does
        out = ca.SX.sym("outputs", at)
        n_in = sum(s.size for s in step_inputs)
        step_in = ca.SX.sym("step_inputs", n_in)
        params = ca.SX.sym("parameters", sum(s.size for s in parameters))
        inputs, at = {}, 0
        for s in step_inputs:
            inputs[s.name] = (s, step_in[at : at + s.size])
            at += s.size

        def part(name: str, bit: Status, lo: Any, hi: Any, strict: bool) -> ca.SX:
            sl = self.slices[name]
            n = sl.stop - sl.start
            lo, hi = np.broadcast_to(lo, n), np.broadcast_to(hi, n)
            return int(bit) * _fails(out[sl.start : sl.stop], lo, hi, strict)

        def bound(b: JointBound) -> ca.SX:
            if b.limit == "position":
                return part(b.signal, b.bit, limits.lower, limits.upper, False)
            v = limits.velocity if b.limit == "velocity" else limits.implausible
            return part(b.signal, b.bit, -v, v, False)

        check = ca.SX(0)
        for t in THRESHOLDS:
            tol = float(getattr(tolerances, t.tolerance))
            lo, hi = (-np.inf, tol) if t.at_most else (tol, np.inf)
            check = check + part(t.signal, t.bit, lo, hi, True)
        finite = ca.SX(0)
        for g in GUARDED:
            finite = ca.logic_or(finite, part(g, Status.NONFINITE_RESULT, -big, big, True))
        check = check + int(Status.NONFINITE_RESULT) * finite

        def flag(f: Flag) -> ca.SX:
            sl = self.slices[f.signal]
            v = out[sl.start : sl.stop]
            acted = v[0] != f.idle
            for i in range(1, v.shape[0]):
                acted = ca.logic_or(acted, v[i] != f.idle)
            return int(f.bit) * acted

        held = sum((bound(b) for b in RESULT_BOUNDS), ca.SX(0))
        held = held + rules.or_bits(
            rules.demand_conditions(DEMANDS, out, self.slices, inputs, limits)
        )
        warned = sum((bound(b) for b in JOINT_BOUNDS), ca.SX(0))
        warned = warned + sum((flag(f) for f in FLAGS), ca.SX(0))
        bad_in = _fails(step_in, np.full(n_in, -big), np.full(n_in, big), True) if n_in else 0
        implausible: dict[int, list[ca.SX]] = {}
        for ib in INPUT_BOUNDS:
            if ib.signal in inputs and (sig := inputs[ib.signal][0]).plausible is not None:
                ends = sig.plausible
                implausible.setdefault(int(ib.bit), []).append(
                    rules.outside(inputs[ib.signal][1], [a for a, _ in ends], [b for _, b in ends])
                )
        at, period = 0, None
        for p in parameters:
            if p.name == "period":
                period = params[at]
            at += p.size
        at = 0
        for p in parameters:
            if p.range is not None and period is not None:
                implausible.setdefault(int(Status.INVALID_PARAMS), []).append(
                    rules.refused(params[at : at + p.size], p.range, period)
                )
            at += p.size
        bad = ca.if_else(bad_in, int(Status.NONFINITE_INPUT), rules.or_bits(implausible))
        bits = ca.vertcat(check, held, warned, bad)
        #: (flat outputs, flat step inputs, flat parameters) → (check, held, warned, input) bits
        self.function = ca.Function("status_bits", [out, step_in, params], [bits], {"cse": True})
        self._warning_bits = 0
        for b in JOINT_BOUNDS:
            self._warning_bits |= int(b.bit)
        for f in FLAGS:
            self._warning_bits |= int(f.bit)
        states = {s.name: s.state for s in outputs}
        self._from_state = [
            (self.slices[g], state_input(state))
            for g in GUARDED
            if g in HELD_AT_STATE and (state := states[g])
        ]
        self._zeroed = [self.slices[g] for g in GUARDED if g not in HELD_AT_STATE]
        self.limits = limits

    def check(self, out: np.ndarray) -> int:
        """The thresholds and the finiteness of the outputs (``NAME_check``): the status of the
        step ``NAME_init`` evaluates at the closed loop."""
        f = self.function
        zeros = (np.zeros(f.nnz_in(1)), np.zeros(f.nnz_in(2)))
        return int(np.asarray(f(out, *zeros))[0, 0])

    def status(self, bits: np.ndarray) -> tuple[int, bool, bool]:
        """(status, held, inputs bad) of a step from its :attr:`function` bits (rules 1-3):
        non-finite inputs alone; a held step without the warnings of taken steps."""
        check, held, warned, bad_in = (int(b) for b in bits.tolist())
        if bad_in:
            return bad_in, True, True
        status = check | held
        if status & HOLDS:
            return status, True, False
        return status | warned, False, False

    def hold(self, out: np.ndarray, state: Mapping[str, np.ndarray]) -> None:
        """Replace the guarded outputs of a held step: the state (by its step input name,
        q_cmd and chi_f_guess) and zeros. The controller's state is then carried from these
        outputs, as from a taken step's (the command's velocity becomes 0)."""
        for where, name in self._from_state:
            out[where] = state[name]
        for where in self._zeroed:
            out[where] = 0.0

    def not_computed(self, out: np.ndarray, state: Mapping[str, np.ndarray]) -> None:
        """The outputs of a step held on a non-finite input: NaN, and the held values."""
        out[:] = np.nan
        self.hold(out, state)
