"""Issue 12's guards in the float build (``--precision float``): the parameter ranges of
``NAME_params_refusal`` in float literals, the init guard (NOT_INITIALISED), the
IMPLAUSIBLE_RESULT hold, the period fixed at init and set_params all or nothing, as
test_c_reliability.py checks them for the double build."""

from __future__ import annotations

import ctypes
import shutil

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CLibrary, Status, emit_and_build, load
from itasc_spec.backends.c.config import HOLDS, CConfig
from itasc_spec.model import Model
from itasc_spec.ranges import PARAMETERS, parameter_range
from tests.conftest import CYLINDER_SPEC, implausible_or_far_state, ref_problem

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

STEP_IN = ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")
F32 = np.float32


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, CLibrary]:
    model = itasc_spec.load(CYLINDER_SPEC)
    folder = tmp_path_factory.mktemp("c_float_rel") / "c"
    emit_and_build(model, folder, CConfig(precision="float"))
    lib = load(folder)
    assert lib.precision == "float"
    return model, lib


@pytest.fixture(scope="module")
def built_off(tmp_path_factory: pytest.TempPathFactory) -> tuple[Model, CLibrary]:
    """solver.limits: off (eq. 8's q̇_d, which can be implausible)."""
    model = itasc_spec.load(CYLINDER_SPEC, limits=False)
    folder = tmp_path_factory.mktemp("c_float_rel_off") / "c"
    emit_and_build(model, folder, CConfig(precision="float"))
    return model, load(folder)


def _refusal(lib: CLibrary, signal: str, k: int, value: float, period: float) -> int:
    """NAME_params_refusal on the defaults with the period set and then element k of
    ``signal`` set to ``value`` (the other kp 0 when the period or a kp is under test): the
    index it reports, -1 if accepted."""
    p = lib._defaults()
    p.period = period
    if signal in ("period", "kp"):
        p.kp[:] = [0.0] * len(p.kp)
    field = next(f for f in lib.manifest["c"]["params"] if f["signal"] == signal)
    if field["scalar"]:
        setattr(p, field["name"], value)
    else:
        getattr(p, field["name"])[k] = value
    return lib._refusal_index(p)[0]


def test_the_ranges_hold_at_both_ends_in_float(built) -> None:  # type: ignore[no-untyped-def]
    """Each bound of the table, rounded to float, is accepted, the next float beyond it and
    NaN/Inf are refused, with the index of that element; the table agrees on those values."""
    _, lib = built
    period = float(lib.default_params()["period"][0])
    offsets, first = {}, 0
    for f in lib.manifest["c"]["params"]:
        offsets[f["signal"]] = first
        first += int(f["size"])
    checked = 0
    rng = np.random.default_rng(41)
    down, up = F32(-np.inf), F32(np.inf)
    for signal in [*PARAMETERS, "compliance_cylinder"]:
        r = parameter_range(signal)
        if r.per_period:
            continue  # kp: below
        cases = [(0, F32(r.lo), True), (0, np.nextafter(F32(r.lo), down), False)]
        cases += [(0, F32(r.hi), True), (0, np.nextafter(F32(r.hi), up), False)]
        cases += [(0, F32(np.nan), False), (0, up, False), (0, down, False)]
        if r.symmetric_off_diagonal:
            cases += [(1, F32(-r.hi), True), (1, np.nextafter(F32(-r.hi), down), False)]
        for index, value, accepted in cases:
            got = _refusal(lib, signal, index, float(value), period)
            assert got == (-1 if accepted else offsets[signal] + index), (signal, value, got)
            checked += 1
        # what the table accepts (in double, as the spec's values are checked), the float
        # controller accepts rounded to float: rounding is monotonic
        for bound in (r.lo, r.hi, *([-r.hi] if r.symmetric_off_diagonal else [])):
            index = 1 if bound == -r.hi and r.symmetric_off_diagonal else 0
            for value in bound + max(abs(bound), 1e-30) * rng.uniform(-1e-6, 1e-6, 20):
                if r.accepts(float(value), index, period if signal != "period" else 1.0):
                    assert _refusal(lib, signal, index, float(value), period) == -1, value
    assert checked == 7 * 7 + 2  # six parameters and the compliance, its off-diagonal too


def test_kp_at_one_over_the_period_is_accepted_as_the_spec_accepts_it(built) -> None:  # type: ignore[no-untyped-def]
    """kp = 1/period passes the table (in double) for every period; in float, kp * period of
    the two rounded values exceeds 1.0f for about one period in twenty, so the float bound is
    the next float above 1: none of them is refused, and kp 1e-6 above the bound is."""
    _, lib = built
    rng = np.random.default_rng(14)
    periods = [*rng.uniform(1e-6, 1.0, 300), 1e-3, 2e-3, 3e-3, 5e-3, 1e-2, 2.5e-4, 1e-6, 1.0]
    kp_range = parameter_range("kp")
    naive_refusals = 0
    for period in periods:
        kp = 1.0 / period
        assert kp_range.accepts(kp, 0, period)
        naive_refusals += bool(F32(kp) * F32(period) > F32(1.0))
        assert _refusal(lib, "kp", 3, kp, period) == -1, period
        assert _refusal(lib, "kp", 3, kp * (1 + 1e-6), period) == 6 + 3, period
    assert naive_refusals > 5  # without the float bound's ulp these would be refused
    q0 = np.array(lib.manifest["nominal_q"])
    c = lib.controller()
    for period in periods[:5]:
        c.init(q0, {"period": period, "kp": [1.0 / period] * 6})
        assert c.params["period"][0] == float(F32(period))


def test_refusals_name_the_float_value_and_change_nothing(built) -> None:  # type: ignore[no-untyped-def]
    _, lib = built
    c = lib.controller()
    q0 = np.array(lib.manifest["nominal_q"])
    with pytest.raises(ValueError, match=r"cylinder_lwr_init refused w\[0\] = 2\.0: w must lie"):
        lib.controller({"w": [2.0] * 6})
    with pytest.raises(ValueError, match=r"period = 0\.0020000000949949026: the period is fixed"):
        c.set_params({"period": 0.002})
    with pytest.raises(ValueError, match=r"kp\[0\] = 1000\.0009765625: kp must be >= 0"):
        c.set_params({"kp": [1000.001] + [5.0] * 5})  # the float nearest 1000.001
    with pytest.raises(KeyError):
        c.set_params({"kp": [7.0] * 6, "x": 1})
    np.testing.assert_array_equal(c.params["kp"], [5.0] * 6)
    twin = lib.controller()
    a, b = c.step(q0, np.ones(7)), twin.step(q0, np.ones(7))
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])
    assert c.init(q0, {"period": 0.002}) == Status.OK
    c.set_params({"kp": [400.0] * 6})  # 400 * 0.002 = 0.8
    with pytest.raises(ValueError, match=r"kp \* period <= 1"):
        c.set_params({"kp": [600.0] * 6})


def test_a_controller_never_initialised_refuses_in_float(built) -> None:  # type: ignore[no-untyped-def]
    """Zeroed controller memory: step, set_params and set_state are refused (NOT_INITIALISED),
    the step outputs q_cmd = q, zero velocities and NaN; a refused init keeps it so."""
    _, lib = built
    mem = lib._controller_memory()
    q0 = np.array(lib.manifest["nominal_q"], dtype=F32)
    inputs, out = lib.Inputs(), lib.Outputs()
    inputs.q[:] = q0.tolist()
    real_p = ctypes.POINTER(lib.real)
    chi = np.zeros(len(out.chi_f), F32)
    for attempt in ("fresh", "refused init"):
        status = lib._step(mem, ctypes.byref(inputs), ctypes.byref(out))
        assert status == out.status == Status.NOT_INITIALISED, attempt
        np.testing.assert_array_equal(np.array(out.q_cmd, F32), q0)
        assert not any(out.qdot_d) and not any(out.ydot_d)
        assert np.all(np.isnan(np.array(out.chi_f))) and np.isnan(out.a_ratio)
        assert lib._set_params(mem, ctypes.byref(lib._defaults())) == Status.NOT_INITIALISED
        q_p, chi_p = q0.ctypes.data_as(real_p), chi.ctypes.data_as(real_p)
        assert lib._set_state(mem, q_p, chi_p) == Status.NOT_INITIALISED
        bad = lib._defaults()
        bad.w[0] = 2.0
        assert lib._init(mem, ctypes.byref(bad), q0.ctypes.data_as(real_p)) == Status.INVALID_PARAMS
    status = lib._init(mem, ctypes.byref(lib._defaults()), q0.ctypes.data_as(real_p))
    assert status == Status.OK
    assert not lib._step(mem, ctypes.byref(inputs), ctypes.byref(out)) & HOLDS  # taken


def test_implausible_result_is_exactly_a_qdot_beyond_ten_times_the_limit_in_float(
    built_off,
) -> None:  # type: ignore[no-untyped-def]
    """NAME_QDOT_IMPLAUSIBLE holds the float values of 10 x the limits (the manifest says which);
    over set-points far within their ranges the bit is set exactly when the stateless call's
    |qdot_d| passes one, and such a step is held."""
    model, lib = built_off
    limits = [j["velocity"] for j in lib.manifest["joints"]]
    bound = np.array(lib.manifest["c"]["qdot_implausible"])
    want = [float(F32(100.0 if v is None else 10.0 * v)) for v in limits]
    np.testing.assert_array_equal(bound, want)
    problem = ref_problem(model)
    rng = np.random.default_rng(12)
    seen = {True: 0, False: 0}
    for k in range(240):
        state = implausible_or_far_state(model, problem, rng, k)
        params = {n: state[n] for n in lib.controller().params}
        c = lib.controller(params)
        c.set_state(state["q_cmd"], state["chi_f_guess"])
        held = c.q_cmd
        raw = lib(**state)
        out = c.step(*(state[n] for n in STEP_IN))
        status = Status(int(out["status"]))
        if k % 4 == 0:
            assert status == Status.IMPLAUSIBLE_MEASUREMENT, (k, status)
            np.testing.assert_array_equal(out["q_cmd_next"], held)
            continue
        finite = np.all(np.isfinite(raw["qdot_d"]))
        if not finite or status & (Status.CLOSURE_NOT_CONVERGED | Status.NONFINITE_RESULT):
            continue
        beyond = bool(np.any(np.abs(raw["qdot_d"].ravel()) > bound))
        seen[beyond] += 1
        assert bool(status & Status.IMPLAUSIBLE_RESULT) == beyond, (k, status)
        if beyond:
            assert status & HOLDS
        if status & HOLDS:  # beyond, or a set-point rate or force beyond what A allows
            np.testing.assert_array_equal(out["q_cmd_next"], held)
            np.testing.assert_array_equal(out["qdot_d"], 0.0)
        else:
            np.testing.assert_array_equal(out["q_cmd_next"], raw["q_cmd_next"].ravel())
    assert seen[True] > 30 and seen[False] > 30, seen
