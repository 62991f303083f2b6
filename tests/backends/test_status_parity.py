"""One hostile sequence through the three backends: the same status bits and outputs at every step.

The CasADi controller (the step Function driven from Python), the C library and the FMU are each
emitted and opened through the backend contract (``backend(name).emit`` / ``.open``) and given
the same sequence: a closed loop in which a perfect robot follows the C controller's command,
with regular steps, set-point jumps beyond the joints' velocity limits (slowed down by the limit
handling: SATURATED, TASK_SCALED; with ``solver.limits: off`` VELOCITY_LIMIT, or held as
implausible), NaN/Inf in every per-step input, finite inputs so large that the step overflows,
joint jumps the closure cannot follow, weight changes to 0 and 1, parameters each backend must
refuse, a start beyond a joint limit, and (for the cylinder variant with r = 0 at nominal_q) a
singular J_f. At every step the three report the same status and, within rounding, the same
outputs (NaN where one is NaN); every status kind occurs, so the test cannot pass vacuously; and
a CasADi controller that does not hold its held steps is caught.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.base import Controller
from itasc_spec.backends.registry import backend
from itasc_spec.errors import ParameterError
from itasc_spec.model import Model
from itasc_spec.model.status import HOLDS, Status
from tests.c_support import axis_model
from tests.conftest import CYLINDER_SPEC, SPECS

SEARCH_SPEC = SPECS / "cylinder_lwr_search.yaml"  # a travel bound of 50 mm on h

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the C library and the FMU", allow_module_level=True)

BACKENDS = ("casadi", "c", "fmu")
REFERENCE = "c"  # drives the simulated robot; the others are compared with it
TOL = {"fmu": 1e-12, "casadi": 1e-9}  # the FMU runs the same C; CasADi's VM the same algorithm
STEP_INPUTS = ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")


@dataclass
class Rig:
    model: Model
    controllers: dict[str, Controller]
    counts: dict[Status, int] = field(default_factory=dict)
    worst: dict[str, float] = field(default_factory=dict)
    held: int = 0
    steps: int = 0
    too_fast: int = 0  # steps with a finite result beyond the implausible bound


def open_all(model: Model, root: Path) -> dict[str, Controller]:
    out = {}
    for name in BACKENDS:
        b = backend(name)
        b.emit(model, root / name)
        out[name] = b.open(root / name)
    return out


@pytest.fixture(scope="module")
def rigs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Rig]]:
    root = tmp_path_factory.mktemp("parity")
    models = {
        "cylinder": itasc_spec.load(CYLINDER_SPEC),
        "cylinder_off": itasc_spec.load(CYLINDER_SPEC, limits=False),  # solver.limits: off
        "axis": axis_model(root),
    }
    built = {key: Rig(m, open_all(m, root / key)) for key, m in models.items()}
    yield built
    for rig in built.values():
        rig.controllers["fmu"].close()  # type: ignore[attr-defined]


def rel_diff(a: Any, b: Any) -> float:
    """The largest difference, relative to max(1, |b|); NaN equals NaN, NaN against a number
    is infinitely far."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0
    return float(np.max(np.abs(a - b)[~same] / np.maximum(1.0, np.abs(b)[~same])))


def compare(rig: Rig, outs: dict[str, dict[str, np.ndarray]], what: str) -> None:
    want = outs[REFERENCE]
    status = {k: int(o["status"]) for k, o in outs.items()}
    assert len(set(status.values())) == 1, (what, status)
    for name, got in outs.items():
        if name == REFERENCE:
            continue
        assert set(got) == set(want), (what, name)
        for signal, value in want.items():
            d = rel_diff(got[signal], value)
            key = f"{name}:{signal}"
            rig.worst[key] = max(rig.worst.get(key, 0.0), d)
            assert d <= TOL[name], (what, name, signal, d)


class Sequence:
    """The hostile sequence on one rig: a simulated robot that follows the reference's command."""

    def __init__(self, rig: Rig, seed: int) -> None:
        self.rig = rig
        self.model = rig.model
        self.rng = np.random.default_rng(seed)
        self.q = np.array(self.model.spec.robot.nominal_q)
        self.y0 = np.zeros(self.model.m)
        self.last_cmd: np.ndarray | None = None
        self.out: dict[str, np.ndarray] = {}  # the reference's outputs of the last step

    def reset(self, q0: np.ndarray) -> None:
        outs = {k: c.reset(q0) for k, c in self.rig.controllers.items()}
        for name, out in outs.items():
            for signal, value in outs[REFERENCE].items():
                assert rel_diff(out[signal], value) <= TOL.get(name, 0.0), (name, signal)
        self.q, self.y0 = np.array(q0, dtype=float), outs[REFERENCE]["y"].copy()
        self.last_cmd = self.q.copy()

    def inputs(self, **given: np.ndarray) -> dict[str, np.ndarray]:
        n, m = self.model.n, self.model.m
        base = {
            "q": self.q,
            "tau_ext": self.rng.uniform(-1.0, 1.0, n),
            "y_d": self.y0 + self.rng.uniform(-0.005, 0.005, m),
            "y_d_dot": np.zeros(m),
            "tau_y_d": np.full(m, -1.0),
            "tau_y_d_dot": np.zeros(m),
        }
        return {**base, **given}

    def step(self, what: str, **given: np.ndarray) -> Status:
        x = self.inputs(**given)
        args = [x[k] for k in STEP_INPUTS]
        outs = {k: c.step(*args) for k, c in self.rig.controllers.items()}
        compare(self.rig, outs, what)
        ref = self.out = outs[REFERENCE]
        status = Status(int(ref["status"]))
        rig = self.rig
        rig.steps += 1
        for bit in Status:
            if bit and bit in status:
                rig.counts[bit] = rig.counts.get(bit, 0) + 1
        if Status.IMPLAUSIBLE_RESULT in status and Status.NONFINITE_RESULT not in status:
            rig.too_fast += 1
        if status & HOLDS:  # held: the previous command again, zero velocities
            rig.held += 1
            assert self.last_cmd is not None
            np.testing.assert_array_equal(ref["q_cmd_next"], self.last_cmd, err_msg=what)
            assert not ref["qdot_d"].any() and not ref["ydot_d"].any(), what
        else:
            self.last_cmd = ref["q_cmd_next"].copy()
            if np.all(np.abs(self.last_cmd) < 10.0):  # the robot follows a sane command
                self.q = self.last_cmd.copy()
        return status

    def set_parameters(self, params: dict[str, Any], refused: bool) -> None:
        for name, c in self.rig.controllers.items():
            if refused:
                with pytest.raises(ParameterError):
                    c.set_parameters(params)
            else:
                c.set_parameters(params)
            assert name  # every backend took the same decision


def hostile(seq: Sequence) -> None:
    model = seq.model
    n, m = model.n, model.m
    q0 = np.array(model.spec.robot.nominal_q)
    rng = seq.rng
    seq.reset(q0)
    for k in range(30):
        seq.step(f"regular {k}")
    # NaN/Inf in every per-step input
    for name in STEP_INPUTS:
        size = n if name in ("q", "tau_ext") else m
        for bad in (np.nan, np.inf, -np.inf):
            value = seq.inputs()[name].copy()
            value[rng.integers(size)] = bad
            seq.step(f"{name} = {bad}", **{name: value})
    # a set-point jump: joint velocities beyond their limits (a warning, the step is taken)
    seq.step("set-point jump", y_d=seq.y0 + 1.0)
    seq.reset(q0)
    # finite but absurd: held before anything is computed (the plausible ranges of the spec)
    implausible(seq)
    seq.reset(q0)
    # a jump the closure cannot follow in its iterations: held until the robot is back
    for k in range(3):
        seq.step(f"joint jump {k}", q=seq.q + 1.0 * np.eye(n)[0])
    seq.step("back")
    # the weights at 0 and at 1, then values every backend must refuse
    for w in (0.0, 1.0):
        seq.set_parameters({"w": np.full(m, w)}, refused=False)
        for k in range(10):
            seq.step(f"w = {w}, step {k}")
    seq.set_parameters({"w": model.default_parameters()["w"]}, refused=False)
    refusals: list[dict[str, Any]] = [
        {"w": np.full(m, 2.0)},
        {"kp": np.full(m, -1.0)},
        {"joint_weights": np.zeros(n)},
        {"damping": np.array([np.nan])},
    ]
    for obj in model.spec.objects:
        refusals.append({f"compliance_{obj.name}": np.diag([1e-4, 1e-4, -1e-9, 0, 0, 0])})
    for params in refusals:
        seq.set_parameters(params, refused=True)
        seq.step(f"after refusing {sorted(params)}")  # nothing changed: still the same steps
    # random hostile steps: values at the edges of the double range, anywhere
    specials = (np.nan, np.inf, -np.inf, 1e300, -1e300, 5e-324, 0.0)
    for k in range(150):
        given = {}
        if rng.random() < 0.3:
            name = STEP_INPUTS[rng.integers(len(STEP_INPUTS))]
            value = seq.inputs()[name].copy()
            value[rng.integers(value.size)] = specials[rng.integers(len(specials))]
            given[name] = value
        seq.step(f"random {k}", **given)
    # a start beyond a joint's position limit (a warning on the steps taken there)
    lower = model.spec.robot.joints[3].lower
    q = q0.copy()
    q[3] = lower - 0.05
    seq.reset(q)
    for k in range(5):
        seq.step(f"beyond the limit {k}")


def plausible(model: Model, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the plausible range of step input ``name`` (the signal table's)."""
    sig = next(s for s in model.inputs if s.name == name)
    assert sig.plausible is not None
    lo, hi = (np.array(v) for v in zip(*sig.plausible, strict=True))
    return lo, hi


def implausible(seq: Sequence) -> None:
    """Each input beyond its plausible range, just and far, and inside it just: the same
    status everywhere, the named bit, and the step held."""
    model, rng = seq.model, seq.rng
    n, m = model.n, model.m
    measured = Status.IMPLAUSIBLE_MEASUREMENT
    for name, bit in (("q", measured), ("tau_ext", measured), ("y_d", Status.IMPLAUSIBLE_SETPOINT)):
        lo, hi = plausible(model, name)
        for k in range(lo.size):
            base = seq.inputs()[name]
            for end, sign in ((hi[k], 1.0), (lo[k], -1.0)):
                if not np.isfinite(end):
                    continue
                for what, x in (
                    ("just beyond", end + sign * 1e-9 * max(1.0, abs(end))),
                    ("far beyond", sign * 1e300),
                ):
                    value = base.copy()
                    value[k] = x
                    status = seq.step(f"{name}[{k}] {what} {end:g}", **{name: value})
                    assert status == bit, (name, k, what, status)
        if name != "q":  # inside, at 99 % of a bound: nothing held for that reason
            value = seq.inputs()[name]
            k = int(rng.integers(lo.size))
            if np.isfinite(hi[k]):
                value[k] = 0.99 * hi[k] if name == "tau_ext" else value[k]
                # no force set-point: near a singular J_f (the axis rig) its joint torques
                # A^T tau_y_d are unbounded, an IMPLAUSIBLE_SETPOINT of its own
                status = seq.step(f"{name}[{k}] inside", tau_y_d=np.zeros(m), **{name: value})
                assert not status & bit, (name, status)
    # several at once: every cause named
    status = seq.step("tau_ext and y_d", tau_ext=np.full(n, 1e300), y_d=np.full(m, -1e300))
    assert status == measured | Status.IMPLAUSIBLE_SETPOINT, status
    # through A: a force set-point the joints cannot exert, rates no joint speed gives
    status = seq.step("huge tau_y_d", tau_y_d=np.full(m, 1e6))
    assert status & Status.IMPLAUSIBLE_SETPOINT, status
    status = seq.step("huge y_d_dot", y_d_dot=np.full(m, 1e308))  # overflows too
    assert status & Status.IMPLAUSIBLE_RATE, status
    status = seq.step("huge tau_y_d_dot", tau_y_d_dot=np.full(m, 1e9))
    assert status & Status.IMPLAUSIBLE_RATE, status
    for k in range(m):
        rate = np.zeros(m)
        rate[k] = 1e4
        status = seq.step(f"y_d_dot[{k}] = 1e4", y_d_dot=rate)
        # near a singular J_f (the axis rig at r = 0) A is huge: 1e4 is a rate it allows
        assert status & (Status.IMPLAUSIBLE_RATE | Status.SINGULAR_JF), (k, status)
    # in range, but a step no limit would allow: held after it is computed
    far = seq.y0.copy()
    lo, hi = plausible(model, "y_d")
    k = int(np.argmax(hi))  # a rotation: its range is the widest
    far[k] = 0.5 * hi[k]
    status = seq.step("y_d far inside its range", y_d=far, tau_y_d=np.zeros(m))
    assert not status & Status.IMPLAUSIBLE_SETPOINT, status
    if model.spec.solver.limits:  # slowed down to the joints' limits: taken, scaled
        assert not status & Status.IMPLAUSIBLE_RESULT, status
        # the axis rig (r = 0): the closure may not converge there, or the result overflow
        stopped = Status.CLOSURE_NOT_CONVERGED | Status.NONFINITE_RESULT
        assert status & (Status.TASK_SCALED | stopped), status
    else:
        computed = Status.IMPLAUSIBLE_RESULT | Status.NONFINITE_RESULT  # the axis rig: r = 0
        assert status & computed, status


@pytest.mark.parametrize("key", ["cylinder", "cylinder_off", "axis"])
def test_one_hostile_sequence_gives_the_same_status_and_outputs(
    rigs: dict[str, Rig], key: str
) -> None:
    rig = rigs[key]
    hostile(Sequence(rig, seed={"cylinder": 11, "cylinder_off": 11, "axis": 12}[key]))
    refusals = (Status.INVALID_PARAMS, Status.NOT_INITIALISED)  # of calls, not of steps
    bits = {b.name: rig.counts.get(b, 0) for b in Status if b and b not in refusals}
    wanted = [
        "NONFINITE_INPUT",
        "CLOSURE_NOT_CONVERGED",
        "NONFINITE_RESULT",
        "JOINT_LIMIT",
        "IMPLAUSIBLE_MEASUREMENT",
        "IMPLAUSIBLE_SETPOINT",
        "IMPLAUSIBLE_RATE",
    ]
    if rig.model.spec.solver.limits:  # the set-point jumps are slowed down: never too fast
        wanted += ["SATURATED", "TASK_SCALED"]
        # (an infinite velocity, a non-finite result at r = 0 on 1e300 set-points, is beyond
        # the implausible bound too: held as NONFINITE_RESULT and IMPLAUSIBLE_RESULT)
        assert bits["VELOCITY_LIMIT"] == rig.too_fast == 0, (bits, rig.too_fast)
    else:  # today's controller: the jumps are too fast (a warning) or implausible (held)
        wanted += ["IMPLAUSIBLE_RESULT"]
        assert bits["SATURATED"] == bits["TASK_SCALED"] == 0, bits
    if key == "axis":  # r = 0 at nominal_q: J_f singular there
        wanted += ["SINGULAR_JF", "SINGULAR_A"]
    elif not rig.model.spec.solver.limits:  # the set-point jump; at r = 0 whether a step
        # lands between the velocity limit and the implausible bound depends on the rounding
        # at the singularity
        wanted += ["VELOCITY_LIMIT"]
    assert all(bits[b] > 0 for b in wanted), bits
    assert 0 < rig.held < rig.steps, (rig.held, rig.steps)
    assert max(rig.worst.values()) <= max(TOL.values()), rig.worst


def test_a_casadi_controller_that_does_not_hold_is_caught(
    rigs: dict[str, Rig], monkeypatch: pytest.MonkeyPatch
) -> None:
    rig = rigs["cylinder"]
    casadi = rig.controllers["casadi"]
    seq = Sequence(Rig(rig.model, rig.controllers), seed=5)
    seq.reset(np.array(rig.model.spec.robot.nominal_q))
    monkeypatch.setattr(casadi.rules, "hold", lambda out, state: None)  # type: ignore[attr-defined]
    seq.step("regular")  # taken: nothing to hold
    with pytest.raises(AssertionError):
        seq.step("huge tau_ext", tau_ext=np.full(rig.model.n, 1e308))


def bad_samples(model: Model, good: dict[str, np.ndarray]) -> dict[str, tuple[Status, dict]]:
    """One bad sample per way of being bad, from the good sample ``good``, and the bit it sets."""
    m = model.m
    _, q_hi = plausible(model, "q")
    _, tau_hi = plausible(model, "tau_ext")
    _, y_hi = plausible(model, "y_d")
    far = good["y_d"].copy()
    k = int(np.argmax(y_hi))
    far[k] = 0.5 * y_hi[k]

    def one(name: str, index: int, value: float) -> dict[str, np.ndarray]:
        x = good[name].copy()
        x[index] = value
        return {name: x}

    s = Status
    cases = {
        "NaN in q": (s.NONFINITE_INPUT, one("q", 2, np.nan)),
        "tau_ext[6] = 1e300 (the issue's sample)": (
            s.IMPLAUSIBLE_MEASUREMENT,
            one("tau_ext", 6, 1e300),
        ),
        "tau_ext just beyond 10 x effort": (
            s.IMPLAUSIBLE_MEASUREMENT,
            one("tau_ext", 3, 1.001 * tau_hi[3]),
        ),
        "q beyond the joint's travel": (s.IMPLAUSIBLE_MEASUREMENT, one("q", 1, q_hi[1] + 0.01)),
        "y_d beyond the reach": (s.IMPLAUSIBLE_SETPOINT, one("y_d", 0, 1.01 * y_hi[0])),
        "tau_y_d beyond the joints": (s.IMPLAUSIBLE_SETPOINT, {"tau_y_d": np.full(m, 1e5)}),
        "y_d_dot beyond the limits": (s.IMPLAUSIBLE_RATE, one("y_d_dot", 2, 1e4)),
        "tau_y_d_dot beyond the limits": (s.IMPLAUSIBLE_RATE, {"tau_y_d_dot": np.full(m, 1e9)}),
    }
    if not model.spec.solver.limits:  # with the limits on it is slowed down, not held
        cases["y_d in range, q_dot beyond 10 x the limits"] = (s.IMPLAUSIBLE_RESULT, {"y_d": far})
    return cases


@pytest.mark.parametrize("key", ["cylinder", "cylinder_off"])
def test_a_bad_sample_leaves_every_controller_as_if_it_never_came(
    rigs: dict[str, Rig], key: str
) -> None:
    """Good samples, one bad one, good samples again: every step after the bad one is bit for
    bit the step of the same controller fed the good samples only, in every backend (with the
    joint limits and without: IMPLAUSIBLE_RESULT is a bad sample of the latter only)."""
    rig = rigs[key]
    model = rig.model
    q0 = np.array(model.spec.robot.nominal_q)
    rng = np.random.default_rng(7)
    ref = rig.controllers[REFERENCE]
    y0 = ref.reset(q0)["y"]
    good, q = [], q0.copy()
    rate = np.r_[0.2, 0.1, 0.2, 0.0, 0.0, 0.0]  # [m/s, rad/s]: a move of h, theta, r
    for k in range(40):  # a recorded closed loop: the robot follows the command
        x = {
            "q": q.copy(),
            "tau_ext": rng.uniform(-2.0, 2.0, model.n),
            "y_d": y0 + 0.001 * k * rate,
            "y_d_dot": rate,
            "tau_y_d": np.full(model.m, -1.0),
            "tau_y_d_dot": np.zeros(model.m),
        }
        good.append(x)
        q = ref.step(*(x[k] for k in STEP_INPUTS))["q_cmd_next"]
    at = 20
    cases = bad_samples(model, good[at])
    for name, c in rig.controllers.items():
        c.reset(q0)
        clean = [c.step(*(x[k] for k in STEP_INPUTS)) for x in good]
        for what, (bit, change) in cases.items():
            c.reset(q0)
            run = [c.step(*(x[k] for k in STEP_INPUTS)) for x in good[:at]]
            bad = c.step(*({**good[at], **change}[k] for k in STEP_INPUTS))
            status = Status(int(bad["status"]))
            assert status & bit and status & HOLDS, (name, what, status)
            np.testing.assert_array_equal(bad["q_cmd_next"], run[-1]["q_cmd_next"])
            run += [c.step(*(x[k] for k in STEP_INPUTS)) for x in good[at:]]
            for k, (got, want) in enumerate(zip(run, clean, strict=True)):
                for signal, value in want.items():
                    assert np.array_equal(got[signal], value, equal_nan=True), (
                        name,
                        what,
                        k,
                        signal,
                    )


def test_parameters_written_behind_set_params_hold_the_step(rigs: dict[str, Rig]) -> None:
    """kp written out of range straight into the controller (the C struct's member, the CasADi
    buffer), not through set_parameters: the next step is held with INVALID_PARAMS, nothing
    computed, in both; written back, both step on as before."""
    import ctypes

    rig = rigs["cylinder"]
    model = rig.model
    q0 = np.array(model.spec.robot.nominal_q)
    casadi, c = rig.controllers["casadi"], rig.controllers["c"]
    outs = {}
    for name, ctrl in (("casadi", casadi), ("c", c)):
        y = ctrl.reset(q0)["y"]
        if name == "casadi":
            kp = ctrl._in["kp"]  # type: ignore[attr-defined]
            saved = kp.copy()
            kp[2] = 1e300
        else:
            fields = ctrl.manifest.sections["c"]["params"]
            at = 8 + 8 * sum(f["size"] for f in fields[: [f["signal"] for f in fields].index("kp")])
            mem = ctrl._mem  # type: ignore[attr-defined]
            slot = ctypes.c_double.from_buffer(mem, at + 8 * 2)  # kp[2], after `unsigned ready`
            saved = np.array([slot.value])
            slot.value = 1e300
        held = ctrl.step(q0, None, y)
        assert int(held["status"]) == Status.INVALID_PARAMS, (name, held["status"])
        np.testing.assert_array_equal(held["q_cmd_next"], q0)
        assert np.isnan(held["y"]).all()
        if name == "casadi":
            kp[:] = saved
        else:
            slot.value = float(saved[0])
        outs[name] = ctrl.step(q0, None, y)
        assert int(outs[name]["status"]) == 0, name
    for signal, value in outs["c"].items():
        assert rel_diff(outs["casadi"][signal], value) <= TOL["casadi"], signal


def test_a_force_output_at_its_travel_bound_says_so_alike_in_every_backend(
    tmp_path: Path,
) -> None:
    """The search spec (a 50 mm travel on h), h set to force with τ_h,d = −40 N and nothing to
    push on, a perfect robot: h runs to the edge of its band and stops; the three backends give
    the same CONTACT_LOST steps and outputs."""
    model = itasc_spec.load(SEARCH_SPEC)
    rig = Rig(model, open_all(model, tmp_path))
    try:
        seq = Sequence(rig, seed=4)
        q0 = np.array(model.spec.robot.nominal_q)
        seq.reset(q0)
        w = model.default_parameters()["w"].copy()
        w[0] = 1.0
        seq.set_parameters({"w": w}, refused=False)
        y_d = seq.y0.copy()
        tau = np.zeros(model.m)
        tau[0] = -40.0
        lost, h = 0, []
        for k in range(2500):
            status = seq.step(f"search {k}", y_d=y_d, tau_y_d=tau, tau_ext=np.zeros(model.n))
            lost += bool(status & Status.CONTACT_LOST)
            h.append(float(seq.out["y"][0]))
        assert lost > 100, lost
        assert min(h) - y_d[0] >= -0.05 - 1e-9 and h[-1] - y_d[0] < -0.049, (min(h), h[-1])
    finally:
        rig.controllers["fmu"].close()  # type: ignore[attr-defined]
