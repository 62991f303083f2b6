"""The C controller against absurd samples, bad parameters and threads (issue 12, items 1-4).

The C side of the init guard (NOT_INITIALISED on a controller NAME_init never accepted) runs
in tests/c/hostile_driver.c under ASan + UBSan and valgrind (test_hostile_inputs.py).
"""

from __future__ import annotations

import shutil
import threading

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CLibrary, Status, emit_and_build, load
from itasc_spec.backends.c.config import HOLDS
from itasc_spec.backends.casadi import CasadiController
from itasc_spec.model import Model
from itasc_spec.model.status import Tolerances
from itasc_spec.ranges import PARAMETERS, parameter_range
from tests.conftest import (
    CYLINDER_SPEC,
    implausible_or_far_state,
    plausible_torque,
    random_state,
    ref_problem,
)

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

STEP_IN = ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, CLibrary]:
    model = itasc_spec.load(CYLINDER_SPEC)
    folder = tmp_path_factory.mktemp("c_rel") / "c"
    emit_and_build(model, folder)
    return model, load(folder)


@pytest.fixture(scope="module")
def built_off(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, CLibrary]:
    """With solver.limits: off: q̇_d is eq. 8's, so an absurd sample gives an absurd q̇_d (with
    limits on it is slowed down to the limits: test_an_absurd_torque_sample_is_slowed_down)."""
    model = itasc_spec.load(CYLINDER_SPEC, limits=False)
    folder = tmp_path_factory.mktemp("c_rel_off") / "c"
    emit_and_build(model, folder)
    return model, load(folder)


def started(lib: CLibrary) -> tuple[object, np.ndarray, np.ndarray]:
    """A controller with the loop closed at nominal_q, and (q0, y there)."""
    c = lib.controller()
    q0 = np.array(lib.manifest["nominal_q"])
    chi, y = c.closed_loop(q0)
    c.set_state(q0, chi)
    return c, q0, y


def implausible_bound(lib: CLibrary) -> np.ndarray:
    config = Tolerances()  # the status rules' (every backend's)
    return np.array(
        [
            config.implausible_qdot if j["velocity"] is None else 10.0 * j["velocity"]
            for j in lib.manifest["joints"]
        ]
    )


# --- item 1: one absurd but finite sample --------------------------------------------------------


def test_a_large_torque_sample_is_slowed_down_to_the_limits(built) -> None:  # type: ignore[no-untyped-def]
    """A torque sample within its plausible range (9 × the joint's effort: an absurd one is held
    as IMPLAUSIBLE_MEASUREMENT, below) asks for a large velocity; with limits on (the default)
    the step is taken within the velocity limits: the command moves by at most period × the
    limit, and SATURATED | TASK_SCALED say so."""
    model, lib = built
    c, q0, y = started(lib)
    bad = np.zeros(7)
    bad[1] = 0.9 * plausible_torque(model)[1]  # joint 2: 1584 N.m (joint 7's turns the tool)
    before = c.q_cmd
    out = c.step(q0, bad, y)
    status = Status(int(out["status"]))
    assert status & (Status.SATURATED | Status.TASK_SCALED) == Status.SATURATED | Status.TASK_SCALED
    assert not status & (HOLDS | Status.VELOCITY_LIMIT)
    limits = np.array([j.velocity for j in model.spec.robot.joints])
    assert np.all(np.abs(out["qdot_d"]) <= limits)
    period = model.spec.control.period
    assert np.all(np.abs(c.q_cmd - before) <= limits * period * (1 + 1e-12))


def test_an_absurd_torque_sample_is_held_and_the_next_good_one_continues(built_off) -> None:  # type: ignore[no-untyped-def]
    """tau_ext[6] = 1e300 gave qdot_d ~ 4e282 and q_cmd = 4.2e279, taken (finite, only the
    VELOCITY_LIMIT|JOINT_LIMIT warnings) and kept for good: q_cmd integrates period * qdot_d
    and no later step depends on q_cmd - q, so nothing ever pulled it back."""
    _, lib = built_off
    c, q0, y = started(lib)
    twin, _, _ = started(lib)
    bad = np.zeros(7)
    bad[6] = 1e300
    raw = lib(q=q0, q_cmd=q0, tau_ext=bad, chi_f_guess=c.chi_f, y_d=y, **c.params)
    assert np.abs(raw["qdot_d"]).max() > 1e280  # what the kernel computes
    before = (c.q_cmd, c.chi_f)
    out = c.step(q0, bad, y)
    status = Status(int(out["status"]))
    # beyond 10 x the joint's effort limit: held before the kernel runs, the cause named
    assert status == Status.IMPLAUSIBLE_MEASUREMENT and status & HOLDS, status
    assert np.isnan(out["y"]).all() and np.isnan(out["A"]).all()
    np.testing.assert_array_equal(out["q_cmd_next"], before[0])
    np.testing.assert_array_equal(out["qdot_d"], 0.0)
    np.testing.assert_array_equal(c.q_cmd, before[0])
    np.testing.assert_array_equal(c.chi_f, before[1])
    # the next good samples continue exactly as if the bad one had never come
    rng = np.random.default_rng(4)
    for _ in range(20):
        tau = rng.uniform(-3, 3, 7)
        a, b = c.step(q0, tau, y), twin.step(q0, tau, y)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
        assert int(a["status"]) & ~int(Status.SINGULAR_A) == 0


def test_implausible_result_is_exactly_a_qdot_beyond_ten_times_the_limit(built_off) -> None:  # type: ignore[no-untyped-def]
    """Over set-points far within their plausible ranges (solver.limits: off, where nothing
    slows the step down): the bit is set exactly when the kernel's |qdot_d| (the stateless
    call) passes the bound on some joint, and then the step is held; torques beyond the
    plausible ones are held before (IMPLAUSIBLE_MEASUREMENT)."""
    model, lib = built_off
    bound = implausible_bound(lib)
    assert np.all(np.isfinite(bound)) and np.all(bound > 10.0)
    problem = ref_problem(model)
    rng = np.random.default_rng(12)
    seen = {True: 0, False: 0}
    for k in range(300):
        state = implausible_or_far_state(model, problem, rng, k)
        params = {n: state[n] for n in lib.controller().params}
        c = lib.controller(params)
        c.set_state(state["q_cmd"], state["chi_f_guess"])
        raw = lib(**state)
        out = c.step(*(state[n] for n in STEP_IN))
        status = Status(int(out["status"]))
        if k % 4 == 0:
            assert status == Status.IMPLAUSIBLE_MEASUREMENT, (k, status)
            np.testing.assert_array_equal(out["q_cmd_next"], state["q_cmd"])
            continue
        finite = np.all(np.isfinite(raw["qdot_d"]))
        beyond = bool(finite and np.any(np.abs(raw["qdot_d"].ravel()) > bound))
        if not finite or status & (Status.CLOSURE_NOT_CONVERGED | Status.NONFINITE_RESULT):
            continue
        seen[beyond] += 1
        assert bool(status & Status.IMPLAUSIBLE_RESULT) == beyond, (k, status)
        if status & HOLDS:  # beyond, or a set-point rate or force beyond what A allows
            np.testing.assert_array_equal(out["q_cmd_next"], state["q_cmd"])
        else:
            np.testing.assert_array_equal(out["q_cmd_next"], raw["q_cmd_next"].ravel())
    assert seen[True] > 30 and seen[False] > 30, seen


# --- item 2: no controller without a good init ---------------------------------------------------


def test_refused_init_raises_instead_of_commanding_zeros(built) -> None:  # type: ignore[no-untyped-def]
    _, lib = built
    with pytest.raises(ValueError, match=r"cylinder_lwr_init refused w\[0\] = 2\.0: w must lie"):
        lib.controller({"w": [2.0] * 6})
    c = lib.controller()
    q0 = np.array(lib.manifest["nominal_q"])
    bad_q = q0.copy()
    bad_q[3] = np.nan
    with pytest.raises(ValueError, match=r"q0\[3\] = nan: q0 must be finite"):
        c.init(bad_q)
    with pytest.raises(ValueError, match=r"joint_stiffness\[2\] = 1e-310"):
        c.init(q0, {"joint_stiffness": [1000.0, 1000.0, 1e-310, 1000, 1000, 1000, 1000]})
    assert c.params["joint_stiffness"][2] == 1000.0  # the Python copy is kept too
    twin = lib.controller()  # and the C controller: it steps as one that was never refused
    a, b = c.step(q0, np.ones(7)), twin.step(q0, np.ones(7))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


# --- item 4: ranges that make sense, set_params all or nothing -----------------------------------


@pytest.mark.parametrize(
    ("params", "fragment"),
    [
        ({"conflict_weights": [5e-324] * 6}, "conflict_weights[0] = 5e-324"),
        ({"joint_weights": [1.0] * 6 + [1e-310]}, "joint_weights[6] = 1e-310"),
        ({"joint_stiffness": [1e-310] * 7}, "joint_stiffness[0] = 1e-310"),
        ({"damping": 1e300}, "damping = 1e+300: damping must lie in [0, 10]"),
        ({"period": 1e300}, "period = 1e+300: period must lie in [1e-06, 1]"),
        ({"period": 0.002}, "period = 0.002: the period is fixed by init"),
        ({"kp": [1e300] * 6}, "kp[0] = 1e+300: kp must be >= 0 with kp * period <= 1"),
        ({"kp": [1000.0000001] + [5.0] * 5}, "kp[0] = 1000.0000001"),
        ({"compliance_cylinder": np.diag([0, 0, 2.0, 0, 0, 0])}, "compliance_cylinder[2, 2]"),
    ],
)
def test_accepted_but_unworkable_parameters_are_refused(built, params, fragment) -> None:  # type: ignore[no-untyped-def]
    _, lib = built
    c, q0, y = started(lib)
    twin, _, _ = started(lib)
    before = c.params
    with pytest.raises(ValueError, match="refused") as err:
        c.set_params(params)
    assert fragment in str(err.value) and "nothing was changed" in str(err.value)
    for name, value in before.items():
        np.testing.assert_array_equal(c.params[name], value)
    a, b = c.step(q0, np.ones(7), y), twin.step(q0, np.ones(7), y)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def test_set_params_is_all_or_nothing_in_c_and_in_the_python_copy(built) -> None:  # type: ignore[no-untyped-def]
    """set_params({"kp": [7]*6, "x": 1}) raised KeyError but kept kp = 7 in the Python copy,
    which reached C with the next call."""
    _, lib = built
    c, q0, y = started(lib)
    twin, _, _ = started(lib)
    for bad, error in (
        ({"kp": [7.0] * 6, "x": 1}, KeyError),
        ({"kp": [7.0] * 6, "w": [0.5] * 5}, ValueError),  # a wrong size after a good value
        ({"kp": [7.0] * 6, "damping": -1.0}, ValueError),  # out of range after a good value
        ({"kp": [7.0] * 6, "compliance_cylinder": np.zeros((6, 5))}, ValueError),
    ):
        with pytest.raises(error):
            c.set_params(bad)
        np.testing.assert_array_equal(c.params["kp"], [5.0] * 6)
        c.set_params({"w": c.params["w"]})  # the Python copy goes to C again
        a, b = c.step(q0, np.ones(7), y), twin.step(q0, np.ones(7), y)
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
    c.set_params({"kp": [7.0] * 6, "damping": 0.5})
    assert c.params["kp"][0] == 7.0 and c.params["damping"][0] == 0.5


def test_the_period_is_set_by_init_only(built) -> None:  # type: ignore[no-untyped-def]
    _, lib = built
    c = lib.controller()
    q0 = np.array(lib.manifest["nominal_q"])
    with pytest.raises(ValueError, match="fixed by init"):
        c.set_params({"period": 0.002})
    assert c.init(q0, {"period": 0.002}) == Status.OK and c.params["period"][0] == 0.002
    c.set_params({"period": 0.002, "kp": [400.0] * 6})  # the same period: accepted
    with pytest.raises(ValueError, match="kp \\* period <= 1"):
        c.set_params({"kp": [600.0] * 6})  # 600 * 0.002 > 1


def _boundary_cases(signal: str, period: float) -> list[tuple[int, float, bool]]:
    """(element, value, accepted?) at both ends of ``signal``'s range and just beyond."""
    r = parameter_range(signal)
    hi = r.hi / period if r.per_period else r.hi
    k = 1 if r.symmetric_off_diagonal else 0  # an off-diagonal element too
    cases = [(0, r.lo, not r.lo_open), (0, np.nextafter(r.lo, -np.inf), False), (0, hi, True)]
    cases += [(0, np.nextafter(hi, np.inf) * (1 + 4e-16), False), (0, np.nan, False)]
    cases += [(0, np.inf, False), (0, -np.inf, False)]
    if r.symmetric_off_diagonal:
        cases += [(k, -r.hi, True), (k, np.nextafter(-r.hi, -np.inf), False)]
    return cases


def test_every_binding_applies_the_same_ranges(built) -> None:  # type: ignore[no-untyped-def]
    """The table (itasc_spec.ranges), the C capsule (NAME_params_refusal via set_params), the
    CasADi runtime controller and the spec's defaults agree at both ends of every range."""
    model, lib = built
    c = lib.controller()
    defaults = c.params
    period = float(defaults["period"][0])
    casadi = CasadiController.of(model)
    signals = [*PARAMETERS, "compliance_cylinder"]
    assert sorted(signals) == sorted(defaults)
    checked = 0
    for signal in signals:
        r = parameter_range(signal)
        for k, value, accepted in _boundary_cases(signal, period):
            if signal == "period":
                continue  # fixed by init: below
            x = np.array(defaults[signal], dtype=float)
            if x.ndim == 2:
                x[k, 0] = value  # (0, 0) on the diagonal, (1, 0): column-major index 1
            else:
                x[k] = value
            assert r.accepts(float(value), k, period) == accepted
            for binding in (c.set_params, casadi.set_parameters):
                if accepted:
                    binding({signal: x})
                else:
                    with pytest.raises(ValueError):
                        binding({signal: x})
            checked += 1
            c.set_params({signal: defaults[signal]})
            casadi.set_parameters({signal: defaults[signal]})
    q0 = np.array(lib.manifest["nominal_q"])
    for _, value, accepted in _boundary_cases("period", 1.0):
        fresh = lib.controller({"kp": [0.0] * 6})  # kp * period within range for any period
        if accepted:
            assert not fresh.init(q0, {"period": value}) & Status.INVALID_PARAMS
        else:
            with pytest.raises(ValueError, match="period"):
                fresh.init(q0, {"period": value})
        checked += 1
    assert checked == 7 * 7 + 2 + 7  # every parameter, the compliance's off-diagonal, period


# --- item 3: the stateless call and closed_loop from several threads -----------------------------


def test_stateless_call_and_closed_loop_are_thread_safe(built) -> None:  # type: ignore[no-untyped-def]
    """592 of 6,000 results were wrong from two threads: the library object shared one set of
    buffers. Four threads now give the sequential results bit for bit."""
    model, lib = built
    problem = ref_problem(model)
    rng = np.random.default_rng(3)
    states = [random_state(model, problem, rng) for _ in range(40)]
    want = [lib(**s) for s in states]
    c = lib.controller()
    q0 = np.array(lib.manifest["nominal_q"])
    qs = [q0 + rng.uniform(-0.2, 0.2, model.n) for _ in range(6)]
    want_loop = [c.closed_loop(q) for q in qs]
    wrong: list[str] = []
    barrier = threading.Barrier(4)

    def work(seed: int) -> None:
        order = np.random.default_rng(seed).permutation(len(states))
        barrier.wait()
        for _ in range(15):
            for i in order:
                got = lib(**states[i])
                if any(not np.array_equal(got[k], want[i][k], equal_nan=True) for k in got):
                    wrong.append(f"call {i}")
        barrier.wait()
        for rep in range(40):  # one controller's closed_loop from every thread at once
            j = (rep + seed) % len(qs)
            chi, y = c.closed_loop(qs[j])
            if not (np.array_equal(chi, want_loop[j][0]) and np.array_equal(y, want_loop[j][1])):
                wrong.append(f"closed_loop {j}")

    threads = [threading.Thread(target=work, args=(s,)) for s in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not wrong, (len(wrong), wrong[:5])


def test_each_thread_has_its_own_buffers(built) -> None:  # type: ignore[no-untyped-def]
    _, lib = built
    mine = lib._buffers()
    other: list[object] = []
    t = threading.Thread(target=lambda: other.append(lib._buffers()))
    t.start()
    t.join()
    assert lib._buffers() is mine and other[0] is not mine
