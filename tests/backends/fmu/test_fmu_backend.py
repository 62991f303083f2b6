"""The FMU backend: the modelDescription (fmpy's validator), fmpy's standalone simulation and
rebuild from sources, the fmi2 behaviour (step sizes, parameter ranges, FMU state, reset and
re-instantiation), the FMU against the C library at every step of a closed-loop experiment, a
C driver of the fmi2 API under AddressSanitizer + UBSan, and ``simulate --backend fmu``."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends.c import CConfig
from itasc_spec.backends.c.build import run_tool
from itasc_spec.backends.fmu import FmuConfig, build_binary, emit_and_build
from itasc_spec.backends.fmu.controller import FmuController, FmuError, step_rate
from itasc_spec.cli import main as cli_main
from itasc_spec.model import Model
from runtime.commands import simulate
from runtime.loop import run
from runtime.plant import LwrPlant
from runtime.scenario import load_scenario, scenario_path
from tests.conftest import CYLINDER_SPEC, ROOT, TWO_TASK_SPEC

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)

SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")
TOL = 1e-12


@dataclass
class Built:
    model: Model
    fmu: Path
    c: cbackend.CLibrary
    folder: Path


@pytest.fixture(scope="module")
def cyl(tmp_path_factory: pytest.TempPathFactory) -> Built:
    root = tmp_path_factory.mktemp("fmu")
    model = itasc_spec.load(CYLINDER_SPEC)
    files, result = emit_and_build(model, root / "fmu")
    assert result is not None and files[0].name == "cylinder_lwr.fmu"
    cbackend.emit(model, root / "c")
    return Built(model, files[0], cbackend.load(root / "c"), root)


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    if a.size == 0:
        return 0.0
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    if same.all():
        return 0.0
    return float(np.max(np.abs(a - b)[~same] / np.maximum(1.0, np.abs(b)[~same])))


def inputs_at(model: Model, q: np.ndarray | None = None) -> dict[str, np.ndarray]:
    base = model.default_inputs(q)
    return {k: base[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")}


# --- the modelDescription and the archive ---------------------------------------------------------


def test_model_description_validates_and_names_every_element(cyl: Built) -> None:
    assert validate_fmu(str(cyl.fmu)) == []
    md = fmpy.read_model_description(str(cyl.fmu), validate_variable_names=True)
    model = cyl.model
    assert md.fmiVersion == "2.0" and md.modelExchange is None
    cs = md.coSimulation
    assert cs.modelIdentifier == "cylinder_lwr" and cs.canGetAndSetFMUstate
    assert cs.canSerializeFMUstate and cs.canHandleVariableCommunicationStepSize
    assert float(md.defaultExperiment.stepSize) == model.spec.control.period
    assert md.variableNamingConvention == "structured"
    by_name = {v.name: v for v in md.modelVariables}
    n, m = model.n, model.m
    inputs = {"q": n, "tau_ext": n, "y_d": m, "y_d_dot": m, "tau_y_d": m, "tau_y_d_dot": m}
    outputs = {"q_cmd": n, "qdot_d": n, "y": m, "ydot_d": m, "tau_y": m, "chi_f": 6}
    outputs |= {"closure_residual": 1, "jf_ratio": 1}
    for names, causality in ((inputs, "input"), (outputs, "output")):
        for base, size in names.items():
            for i in range(1, size + 1):
                v = by_name.pop(f"{base}[{i}]")
                assert v.causality == causality and v.type == "Real" and v.description
                assert v.unit is not None or base == "closure_residual"
                assert (v.start is not None) == (causality == "input")
    for base, rows, cols in (("C_y", m, m), ("A", m, n), ("J_vkc", 6, 6)):
        for i in range(1, rows + 1):
            for j in range(1, cols + 1):
                v = by_name.pop(f"{base}[{i},{j}]")
                assert v.causality == "output" and v.unit is not None
    assert by_name.pop("a_ratio").causality == "output"
    status = by_name.pop("status")
    assert status.type == "Integer" and status.causality == "output"
    # the rest are the parameters, at the spec's values, tunable except the period
    defaults = model.default_parameters()
    for name, value in defaults.items():
        value = np.asarray(value, dtype=float)
        if value.size == 1:
            v = by_name.pop(name)
            assert float(v.start) == float(value.ravel()[0])
            assert v.variability == ("fixed" if name == "period" else "tunable")
            continue
        for idx in np.ndindex(value.shape):
            label = ",".join(str(k + 1) for k in idx)
            v = by_name.pop(f"{name}[{label}]")
            assert v.causality == "parameter" and v.variability == "tunable"
            assert float(v.start) == float(value[idx]) and v.unit is not None
    assert by_name == {}
    # units per element: a revolute joint in rad, h in m, theta's force in N.m
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["q[2]"] == "rad" and units["y[1]"] == "m" and units["tau_y[2]"] == "N.m"
    assert units["joint_stiffness[1]"] == "N.m/rad" and units["C_y[1,1]"] == "m/N"
    assert len({v.valueReference for v in md.modelVariables}) == len(md.modelVariables)
    with zipfile.ZipFile(cyl.fmu) as zf:
        names = set(zf.namelist())
    want = {"binaries/linux64/cylinder_lwr.so", "sources/cylinder_lwr.c", "sources/cylinder_lwr.h"}
    want |= {"sources/cylinder_lwr_fmi2.c", "sources/buildDescription.xml"}
    want |= {f"sources/{h}" for h in ("fmi2Functions.h", "fmi2FunctionTypes.h")}
    want |= {"sources/link_libm.o"}  # INPUT(-lm) for fmpy compile's link
    assert want <= names and "sources/fmi2TypesPlatform.h" in names
    (config,) = read_build_description(str(cyl.fmu), validate=True)
    assert config.sourceFileSets[0].sourceFiles == ["cylinder_lwr.c", "cylinder_lwr_fmi2.c"]


def test_two_task_fmu_validates_and_equals_the_c_library(tmp_path: Path) -> None:
    model = itasc_spec.load(TWO_TASK_SPEC)
    (fmu, _), _ = emit_and_build(model, tmp_path / "fmu")
    assert validate_fmu(str(fmu)) == []
    cbackend.emit(model, tmp_path / "c")
    lib = cbackend.load(tmp_path / "c")
    rng = np.random.default_rng(5)
    params = {"w": rng.uniform(0, 1, model.m), "kp": rng.uniform(1, 8, model.m)}
    params["compliance_cylinder"] = np.diag(rng.uniform(0, 3e-4, 6))
    with FmuController(fmu, params) as f:
        c = lib.controller(params)
        x = inputs_at(model)
        worst = 0.0
        for k in range(200):
            x["q"] = x["q"] + 1e-4 * np.sin(0.05 * k + np.arange(model.n))
            x["tau_ext"] = 0.5 * np.cos(0.03 * k + np.arange(model.n))
            a, b = f.step(**x), c.step(**x)
            assert set(a) == set(b)
            worst = max(worst, *(rel_diff(a[key], b[key]) for key in b))
        assert worst <= TOL


# --- fmpy: standalone simulation and rebuild from the sources ----------------------------------


def test_simulate_fmu_standalone_with_input_signals(cyl: Built) -> None:
    model, lib = cyl.model, cyl.c
    x = inputs_at(model)
    steps, period = 400, model.spec.control.period
    t = np.arange(steps + 1) * period
    y1 = x["y_d"][0] + 0.02 * np.sin(2 * np.pi * t)
    tau = 3.0 * np.minimum(t / 0.2, 1.0)
    md = fmpy.read_model_description(str(cyl.fmu))
    names = [v.name for v in md.modelVariables if v.causality == "input"]
    signals = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in names])
    signals["time"] = t
    for v in md.modelVariables:
        if v.causality == "input":
            signals[v.name] = float(v.start)
    signals["y_d[1]"], signals["tau_ext[4]"] = y1, tau
    outputs = ["q_cmd[1]", "q_cmd[4]", "y[1]", "tau_y[1]", "status"]
    result = fmpy.simulate_fmu(
        str(cyl.fmu), stop_time=steps * period, input=signals, output=outputs
    )
    assert result.shape == (steps + 1,) and np.allclose(result["time"], t)
    c = lib.controller()
    for k in range(steps):
        x["y_d"][0], x["tau_ext"][3] = y1[k], tau[k]
        out = c.step(**x)
        row = result[k + 1]  # after the k-th step
        assert int(row["status"]) == int(out["status"])
        for name, value in (("q_cmd[1]", out["q_cmd_next"][0]), ("q_cmd[4]", out["q_cmd_next"][3])):
            assert abs(row[name] - value) <= TOL
        assert rel_diff(row["y[1]"], out["y"][0]) <= TOL
        assert rel_diff(row["tau_y[1]"], out["tau_y"][0]) <= TOL
    assert np.ptp(result["q_cmd[4]"]) > 1e-3  # it did move


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy compile needs cmake")
def test_source_fmu_rebuilt_by_fmpy_compile(cyl: Built, tmp_path: Path) -> None:
    spec = str(CYLINDER_SPEC)
    out = tmp_path / "src"
    assert cli_main(["compile", spec, "--target", "fmu", "--no-build", "--out", str(out)]) == 0
    fmu = out / "cylinder_lwr.fmu"
    assert fmpy.supported_platforms(str(fmu)) == ["c-code"]
    assert validate_fmu(str(fmu)) == []
    proc = subprocess.run(
        [sys.executable, "-m", "fmpy", "compile", str(fmu)],
        capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "linux64" in fmpy.supported_platforms(str(fmu))
    _loads_in_a_host_without_libm(fmu, tmp_path)
    x = inputs_at(cyl.model)
    with FmuController(fmu) as rebuilt, FmuController(cyl.fmu) as ours:
        for k in range(50):
            x["tau_ext"] = np.full(cyl.model.n, 0.1 * k)
            a, b = rebuilt.step(**x), ours.step(**x)
            assert max(rel_diff(a[n], b[n]) for n in b) <= TOL


def _loads_in_a_host_without_libm(fmu: Path, tmp_path: Path) -> None:
    """The binary fmpy rebuilt links libm itself (sources/link_libm.o): a C host built without
    -lm dlopens it (RTLD_NOW) and steps it. The same sources linked without that script fail
    in this host (undefined symbol), so the check can fail."""
    tree = tmp_path / "unzipped"
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(tree)
    md = fmpy.read_model_description(str(fmu))
    sources = tree / "sources"
    host = tmp_path / "nolibm_host"
    run_tool(["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{sources}",
              str(ROOT / "tests" / "c" / "nolibm_host.c"), "-o", str(host), "-ldl"])  # fmt: skip
    needed = subprocess.run(["readelf", "-d", str(host)], capture_output=True, text=True,
                            check=True).stdout  # fmt: skip
    assert "libm.so" not in needed, needed
    period = md.defaultExperiment.stepSize
    rebuilt = tree / "binaries" / "linux64" / "cylinder_lwr.so"
    without = tmp_path / "without_libm.so"
    run_tool(["gcc", "-std=c99", "-O2", "-shared", "-fPIC", f"-I{sources}",
              str(sources / "cylinder_lwr.c"), str(sources / "cylinder_lwr_fmi2.c"),
              "-o", str(without)])  # fmt: skip
    runs = {}
    for key, binary in (("rebuilt", rebuilt), ("without", without)):
        cmd = [str(host), str(binary), md.guid, str(period)]
        runs[key] = subprocess.run(cmd, capture_output=True, text=True, check=False, timeout=60)
    assert runs["rebuilt"].returncode == 0, runs["rebuilt"].stdout + runs["rebuilt"].stderr
    assert runs["rebuilt"].stdout.startswith("ok 10 steps")
    assert runs["without"].returncode != 0 and "undefined symbol" in runs["without"].stdout


# --- fmi2 behaviour -------------------------------------------------------------------------


def test_step_sizes_whole_multiples_and_fmu_state(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.linspace(-2, 2, model.n)
    with FmuController(cyl.fmu) as f:
        for _ in range(5):
            f.step(**x)
        saved = f.snapshot()
        three = f.step(**x, periods=3)
        f.restore(saved)
        singles = [f.step(**x) for _ in range(3)]
        for name in three:
            if name != "status":
                np.testing.assert_array_equal(three[name], singles[-1][name])
        # whole multiples within rounding, anything else refused with the reason logged
        f.do_step(f.period * (1 + 1e-9))
        for h in (1.5 * f.period, 0.5 * f.period, 0.0, -f.period, float("nan")):
            f.restore(saved)
            before = f.outputs_now()
            with pytest.raises(FmuError, match=r"fmi2DoStep failed: .* refused"):
                f.do_step(h)
            after = f.outputs_now()
            for name in before:
                np.testing.assert_array_equal(before[name], after[name])
        assert any("not a whole multiple of the controller period" in m.message for m in f.messages)
        # a state restored into another instance continues identically
        f.restore(saved)
        want = [f.step(**x) for _ in range(20)]
    with FmuController(cyl.fmu, instance_name="other") as g:
        g.restore(saved)
        for w in want:
            got = g.step(**x)
            for name in w:
                np.testing.assert_array_equal(got[name], w[name])
        for broken in (saved[:-8] + b"garbage!", saved[:300] + b"\x01" + saved[301:], saved[:-1]):
            with pytest.raises(Exception, match=r"fmi2DeSerializeFMUstate"):
                g.restore(broken)
        assert "not a serialised state of this FMU" in g.messages[-1].message


@pytest.mark.parametrize(
    ("name", "index", "value", "reason"),
    [
        ("w", 0, 1.5, "w must lie in [0, 1]"),
        ("w", 2, -0.1, "w must lie in [0, 1]"),
        ("joint_stiffness", 3, -100.0, "joint_stiffness must lie in [0.001, 1e+08]"),
        ("joint_weights", 1, 0.0, "joint_weights must lie in [1e-06, 1e+06]"),
        ("conflict_weights", 0, -1.0, "conflict_weights must lie in [1e-06, 1e+06]"),
        ("damping", 0, -0.01, "damping must lie in [0, 10]"),
        ("kp", 5, float("nan"), "kp must be >= 0 with kp * period <= 1"),
        ("compliance_cylinder", 7, -1e-4, "[0, 1] on the diagonal"),
        ("compliance_cylinder", 1, float("inf"), "[-1, 1] off it"),
    ],
)
def test_out_of_range_parameters_are_refused_and_change_nothing(
    cyl: Built, name: str, index: int, value: float, reason: str
) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.full(model.n, 1.0)
    with FmuController(cyl.fmu) as f, FmuController(cyl.fmu) as twin:
        good = np.array(model.default_parameters()[name], dtype=float)
        bad = good.copy()
        bad.flat[index] = value
        f.step(**x), twin.step(**x)
        with pytest.raises(ValueError, match=re.escape(reason)) as err:
            f.set_parameters({name: bad})
        assert "refused" in str(err.value) and "nothing was changed" in str(err.value)
        for _ in range(3):
            a, b = f.step(**x), twin.step(**x)
            for key in a:
                np.testing.assert_array_equal(a[key], b[key])


def test_tunable_parameters_match_the_c_library_and_period_is_fixed(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    x["tau_ext"] = np.full(model.n, -0.7)
    c = cyl.c.controller()
    with FmuController(cyl.fmu) as f:
        for k in range(60):
            if k == 20:
                p = {"w": [1.0, 0.3, 0, 0, 0, 0], "kp": np.full(6, 2.0), "damping": [0.05]}
                p["joint_stiffness"] = np.linspace(500, 1500, model.n)
                p["compliance_cylinder"] = np.diag([1e-4] * 3 + [0] * 3)
                f.set_parameters(p)
                c.set_params(p)
            a, b = f.step(**x), c.step(**x)
            assert max(rel_diff(a[n], b[n]) for n in b) <= TOL
        with pytest.raises(ValueError, match="fixed parameter"):
            f.set_parameters({"period": [0.002]})
        with pytest.raises(KeyError, match="parameters: w, kp"):
            f.set_parameters({"gain": [1.0]})


def test_reset_terminate_and_reinstantiate_in_one_process(cyl: Built) -> None:
    model = cyl.model
    q0 = np.array(model.spec.robot.nominal_q)
    x = inputs_at(model)

    def run_steps(f: FmuController) -> list[dict[str, np.ndarray]]:
        outs = []
        for k in range(30):
            x["tau_ext"] = np.full(model.n, 0.2 * k)
            outs.append(f.step(**x))
        return outs

    with FmuController(cyl.fmu, {"w": np.full(6, 0.5)}) as f:
        first = run_steps(f)
        f.reset(q0, None)  # the parameters set survive the reset
        again = run_steps(f)
        other = FmuController(cyl.fmu)  # a second instance, interleaved
        other.step(**x)
    fresh = FmuController(cyl.fmu, {"w": np.full(6, 0.5)})
    third = run_steps(fresh)
    fresh.close()
    other.close()
    for outs in (again, third):
        for a, b in zip(first, outs, strict=True):
            for name in a:
                np.testing.assert_array_equal(a[name], b[name])


# --- the closed loop: FMU = C library at every step -----------------------------------------------


class Tee:
    """Drives the loop with the FMU and steps the C library's controller on the same inputs,
    recording the inputs, the w the loop sets, and the worst difference of every output."""

    def __init__(self, fmu: FmuController, c: cbackend.CController, w: np.ndarray) -> None:
        self.fmu, self.c, self.w = fmu, c, np.array(w, dtype=float)
        self.inputs: list[np.ndarray] = []
        self.c_outputs: list[dict[str, np.ndarray]] = []
        self.worst: dict[str, float] = {}
        self.status_differs = 0

    def reset(self, q0: np.ndarray, chi_guess: np.ndarray) -> None:
        self.fmu.reset(q0, chi_guess)
        self.c.init(q0)  # what the FMU's initialisation runs: NAME_init at q0

    def set_parameters(self, params: dict[str, np.ndarray]) -> None:
        self.fmu.set_parameters(params)
        self.c.set_params(params)
        if "w" in params:
            self.w = np.array(params["w"], dtype=float)

    def step(self, *args: np.ndarray) -> dict[str, np.ndarray]:
        a, b = self.fmu.step(*args), self.c.step(*args)
        self.inputs.append(np.concatenate([np.ravel(v) for v in (*args, self.w)]))
        self.c_outputs.append(b)
        self.status_differs += int(a["status"]) != int(b["status"])
        for name, value in b.items():
            self.worst[name] = max(self.worst.get(name, 0.0), rel_diff(a[name], value))
        return a


@pytest.fixture(scope="module")
def exp6(cyl: Built) -> Tee:
    sc = load_scenario(scenario_path(6))
    model = itasc_spec.load(sc.spec, sc.modes)
    params = model.default_parameters()
    plant = LwrPlant.for_robot(model.spec.robot)
    tee = Tee(FmuController(cyl.fmu, params), cyl.c.controller(params), params["w"])
    log = run(model, sc, tee, plant)
    tee.fmu.close()
    assert log.t.size == len(tee.inputs) == round(sc.duration / plant.dt)
    assert log.tau_y[:, 0].min() < -19.0  # it pressed on the table, after the w switch
    return tee


def test_fmu_equals_the_c_library_at_every_step_of_experiment_6(exp6: Tee) -> None:
    assert exp6.status_differs == 0
    assert max(exp6.worst.values()) <= TOL, exp6.worst


# --- the fmi2 API from C under AddressSanitizer + UBSan -----------------------------------------

DRIVER = r"""
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "fmi2FunctionTypes.h"

#define LOAD(f) do { *(void **)(&f) = dlsym(lib, #f); if (!f) fail("dlsym " #f); } while (0)
#define OK(call) do { if ((call) > fmi2Warning) fail(#call); } while (0)
#define ERR(call) do { if ((call) != fmi2Error) fail("expected fmi2Error: " #call); } while (0)

static void fail(const char *what) { fprintf(stderr, "FAIL %s\n", what); exit(1); }
static int errors_logged = 0;
static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...) {
    (void)env;
    if (status >= fmi2Error) ++errors_logged;
    fprintf(stderr, "[%s %d %s] %s\n", name, (int)status, category, message);
}
static void *alloc(size_t n, size_t size) { return calloc(n, size); }

static fmi2InstantiateTYPE *fmi2Instantiate;
static fmi2FreeInstanceTYPE *fmi2FreeInstance;
static fmi2SetDebugLoggingTYPE *fmi2SetDebugLogging;
static fmi2SetupExperimentTYPE *fmi2SetupExperiment;
static fmi2EnterInitializationModeTYPE *fmi2EnterInitializationMode;
static fmi2ExitInitializationModeTYPE *fmi2ExitInitializationMode;
static fmi2TerminateTYPE *fmi2Terminate;
static fmi2ResetTYPE *fmi2Reset;
static fmi2GetRealTYPE *fmi2GetReal;
static fmi2SetRealTYPE *fmi2SetReal;
static fmi2GetIntegerTYPE *fmi2GetInteger;
static fmi2DoStepTYPE *fmi2DoStep;
static fmi2GetFMUstateTYPE *fmi2GetFMUstate;
static fmi2SetFMUstateTYPE *fmi2SetFMUstate;
static fmi2FreeFMUstateTYPE *fmi2FreeFMUstate;
static fmi2SerializedFMUstateSizeTYPE *fmi2SerializedFMUstateSize;
static fmi2SerializeFMUstateTYPE *fmi2SerializeFMUstate;
static fmi2DeSerializeFMUstateTYPE *fmi2DeSerializeFMUstate;
static fmi2GetRealStatusTYPE *fmi2GetRealStatus;

static int32_t n_set, n_get, n_steps;
static uint32_t status_vr, w_vr, *vr_set, *vr_get;
static double period, *in, *out;
static int32_t *st;

static void init(fmi2Component c) {
    OK(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    OK(fmi2EnterInitializationMode(c));
    OK(fmi2SetReal(c, vr_set, (size_t)n_set, in));
    OK(fmi2ExitInitializationMode(c));
}
/* steps [k0, k1) into o (n_get doubles a step) and s */
static void steps(fmi2Component c, int k0, int k1, double *o, int32_t *s) {
    int k;
    for (k = k0; k < k1; ++k) {
        OK(fmi2SetReal(c, vr_set, (size_t)n_set, in + (size_t)k * (size_t)n_set));
        OK(fmi2DoStep(c, k * period, period, fmi2True));
        OK(fmi2GetReal(c, vr_get, (size_t)n_get, o + (size_t)(k - k0) * (size_t)n_get));
        OK(fmi2GetInteger(c, &status_vr, 1, (fmi2Integer *)&s[k - k0]));
    }
}
static void same(const double *a, const double *b, size_t n, const char *what) {
    if (memcmp(a, b, n * sizeof *a) != 0) fail(what);
}

int main(int argc, char **argv) {
    FILE *fh;
    void *lib;
    fmi2Component c, bad;
    fmi2FMUstate saved = NULL, copy = NULL;
    fmi2CallbackFunctions cb = {logger, alloc, free, NULL, NULL};
    const char *cats[] = {"logStatusError", "logStatusWarning"};
    const char *unknown[] = {"logNothing"};
    size_t size, R = 200;
    char *bytes;
    double *tmp, *tmp2, x, t;
    int32_t *stmp, s3;
    int mid, j;
    fmi2ValueReference nowhere = 99999;
    if (argc != 5) fail("usage: driver FMU.so GUID script.bin out.bin");
    fh = fopen(argv[3], "rb");
    if (!fh || fread(&n_set, 4, 1, fh) != 1 || fread(&n_get, 4, 1, fh) != 1 ||
        fread(&n_steps, 4, 1, fh) != 1 || fread(&status_vr, 4, 1, fh) != 1 ||
        fread(&w_vr, 4, 1, fh) != 1 || fread(&period, 8, 1, fh) != 1) fail("script header");
    vr_set = malloc(4 * (size_t)n_set); vr_get = malloc(4 * (size_t)n_get);
    in = malloc(8 * (size_t)n_set * (size_t)n_steps);
    out = malloc(8 * (size_t)n_get * (size_t)n_steps); st = malloc(4 * (size_t)n_steps);
    tmp = malloc(8 * (size_t)n_get * R); tmp2 = malloc(8 * (size_t)n_get * R);
    stmp = malloc(4 * R);
    if (fread(vr_set, 4, (size_t)n_set, fh) != (size_t)n_set ||
        fread(vr_get, 4, (size_t)n_get, fh) != (size_t)n_get ||
        fread(in, 8, (size_t)n_set * (size_t)n_steps, fh) != (size_t)n_set * (size_t)n_steps)
        fail("script body");
    fclose(fh);
    lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) fail(dlerror());
    LOAD(fmi2Instantiate); LOAD(fmi2FreeInstance); LOAD(fmi2SetDebugLogging);
    LOAD(fmi2SetupExperiment); LOAD(fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationMode); LOAD(fmi2Terminate); LOAD(fmi2Reset); LOAD(fmi2GetReal);
    LOAD(fmi2SetReal); LOAD(fmi2GetInteger); LOAD(fmi2DoStep); LOAD(fmi2GetFMUstate);
    LOAD(fmi2SetFMUstate); LOAD(fmi2FreeFMUstate); LOAD(fmi2SerializedFMUstateSize);
    LOAD(fmi2SerializeFMUstate); LOAD(fmi2DeSerializeFMUstate); LOAD(fmi2GetRealStatus);

    /* refused instantiations */
    bad = fmi2Instantiate("bad", fmi2CoSimulation, "{not-the-guid}", "", &cb, fmi2False, fmi2False);
    if (bad) fail("wrong GUID accepted");
    bad = fmi2Instantiate("bad", fmi2ModelExchange, argv[2], "", &cb, fmi2False, fmi2False);
    if (bad) fail("Model Exchange accepted");

    c = fmi2Instantiate("driver", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2True);
    if (!c) fail("fmi2Instantiate");
    OK(fmi2SetDebugLogging(c, fmi2True, 2, cats));
    ERR(fmi2SetDebugLogging(c, fmi2True, 1, unknown));
    ERR(fmi2DoStep(c, 0.0, period, fmi2True)); /* not initialised */
    init(c);
    mid = n_steps / 2;
    steps(c, 0, mid, out, st);
    OK(fmi2GetFMUstate(c, &saved));
    OK(fmi2SerializedFMUstateSize(c, saved, &size));
    bytes = malloc(size);
    OK(fmi2SerializeFMUstate(c, saved, bytes, size));
    steps(c, mid, n_steps, out + (size_t)mid * (size_t)n_get, st + mid);
    OK(fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &t));

    /* refused calls change nothing */
    ERR(fmi2DoStep(c, t, 1.5 * period, fmi2True));
    ERR(fmi2DoStep(c, t, 0.0, fmi2True));
    x = 2.0;
    ERR(fmi2SetReal(c, &w_vr, 1, &x));
    ERR(fmi2SetReal(c, vr_get, 1, &x));
    ERR(fmi2GetReal(c, &nowhere, 1, &x));
    ERR(fmi2DeSerializeFMUstate(c, bytes, size - 1, &copy));
    ERR(fmi2SetFMUstate(c, NULL));

    /* the saved state, directly and through its bytes, replays the second half */
    if ((size_t)(n_steps - mid) < R) R = (size_t)(n_steps - mid);
    OK(fmi2SetFMUstate(c, saved));
    steps(c, mid, mid + (int)R, tmp, stmp);
    same(tmp, out + (size_t)mid * (size_t)n_get, R * (size_t)n_get, "replay from the state");
    OK(fmi2DeSerializeFMUstate(c, bytes, size, &copy));
    OK(fmi2SetFMUstate(c, copy));
    steps(c, mid, mid + (int)R, tmp, stmp);
    same(tmp, out + (size_t)mid * (size_t)n_get, R * (size_t)n_get, "replay from the bytes");
    /* 3 periods in one fmi2DoStep = 3 steps with held inputs */
    OK(fmi2SetFMUstate(c, saved));
    OK(fmi2SetReal(c, vr_set, (size_t)n_set, in + (size_t)mid * (size_t)n_set));
    OK(fmi2DoStep(c, mid * period, 3 * period, fmi2True));
    OK(fmi2GetReal(c, vr_get, (size_t)n_get, tmp));
    OK(fmi2GetInteger(c, &status_vr, 1, (fmi2Integer *)&s3));
    OK(fmi2SetFMUstate(c, saved));
    for (j = 0; j < 3; ++j) {
        OK(fmi2SetReal(c, vr_set, (size_t)n_set, in + (size_t)mid * (size_t)n_set));
        OK(fmi2DoStep(c, (mid + j) * period, period, fmi2True));
    }
    OK(fmi2GetReal(c, vr_get, (size_t)n_get, tmp2));
    same(tmp, tmp2, (size_t)n_get, "3 periods in one step");
    OK(fmi2FreeFMUstate(c, &saved));
    OK(fmi2FreeFMUstate(c, &copy));

    /* reset: the same first steps again */
    OK(fmi2Reset(c));
    init(c);
    steps(c, 0, (int)R, tmp, stmp);
    same(tmp, out, R * (size_t)n_get, "after fmi2Reset");
    OK(fmi2Terminate(c));
    ERR(fmi2DoStep(c, 0.0, period, fmi2True));
    fmi2FreeInstance(c);
    /* a new instance in the same process */
    c = fmi2Instantiate("again", fmi2CoSimulation, argv[2], "", &cb, fmi2False, fmi2False);
    if (!c) fail("second fmi2Instantiate");
    init(c);
    steps(c, 0, (int)R, tmp, stmp);
    same(tmp, out, R * (size_t)n_get, "re-instantiated");
    OK(fmi2Terminate(c));
    fmi2FreeInstance(c);

    fh = fopen(argv[4], "wb");
    if (!fh) fail("out file");
    fwrite(out, 8, (size_t)n_get * (size_t)n_steps, fh);
    fwrite(st, 4, (size_t)n_steps, fh);
    fclose(fh);
    fprintf(stderr, "driver done: %d steps, %d refusals logged\n", n_steps, errors_logged);
    free(bytes); free(vr_set); free(vr_get); free(in); free(out); free(st);
    free(tmp); free(tmp2); free(stmp);
    dlclose(lib);
    return 0;
}
"""


@pytest.mark.parametrize("tool", ["asan", "valgrind"])
def test_fmi2_api_from_c_is_clean_and_equals_the_c_library(
    cyl: Built, exp6: Tee, tmp_path: Path, tool: str
) -> None:
    """The driver calls every fmi2 function the FMU has, refused calls included; under ASan +
    UBSan (a sanitized FMU binary, the whole experiment) or valgrind (the FMU's own binary,
    the first 2000 steps)."""
    if tool == "valgrind" and shutil.which("valgrind") is None:
        pytest.skip("valgrind not installed")
    tree = tmp_path / "tree"
    with zipfile.ZipFile(cyl.fmu) as zf:
        zf.extractall(tree)
    so = tree / "binaries" / "linux64" / "cylinder_lwr.so"
    flags: tuple[str, ...] = ("-O1",)
    env = dict(os.environ)
    prefix: list[str] = []
    steps = len(exp6.inputs)
    if tool == "asan":
        cc = CConfig(optimize=("-O1",), warnings=("-Wall", "-Werror"))
        so = build_binary(tree, cyl.model.spec.name, FmuConfig(c=cc, sanitize=SANITIZE)).path
        flags += SANITIZE
        env["ASAN_OPTIONS"] = "detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=1"
        env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    else:
        prefix = ["valgrind", "--error-exitcode=9", "--leak-check=full"]
        prefix += ["--errors-for-leak-kinds=all", "--track-origins=yes"]
        steps = 2000
    driver = tmp_path / "driver.c"
    driver.write_text(DRIVER, encoding="utf-8")
    exe = tmp_path / "driver"
    run_tool(["gcc", "-std=c99", "-g", "-Wall", "-Werror", *flags, f"-I{tree / 'sources'}",
              str(driver), "-o", str(exe), "-ldl"])  # fmt: skip
    md = fmpy.read_model_description(str(cyl.fmu))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    layout = Layout(md)
    vr_set, vr_get = layout.inputs + layout.w, layout.outputs
    inputs = np.array(exp6.inputs[:steps], dtype=float)
    assert inputs.shape[1] == len(vr_set)
    script = tmp_path / "script.bin"
    with open(script, "wb") as fh:
        header = [len(vr_set), len(vr_get), steps, vrs["status"], vrs["w[1]"]]
        fh.write(np.array(header, dtype=np.int32).tobytes())
        fh.write(np.array([cyl.model.spec.control.period]).tobytes())
        fh.write(np.array(vr_set + vr_get, dtype=np.uint32).tobytes())
        fh.write(inputs.tobytes())
    out = tmp_path / "out.bin"
    proc = subprocess.run(
        [*prefix, str(exe), str(so), md.guid, str(script), str(out)],
        capture_output=True, text=True, env=env, check=False, timeout=600,
    )  # fmt: skip
    report = proc.stderr[-3000:]
    assert proc.returncode == 0, report
    for bad in ("Sanitizer", "runtime error", "Invalid read", "Invalid write", "uninitialised"):
        assert bad not in proc.stderr, report
    if tool == "valgrind":
        assert "ERROR SUMMARY: 0 errors" in proc.stderr, report
    assert f"driver done: {steps} steps" in proc.stderr
    assert "not a whole multiple of the controller period" in proc.stderr
    assert "w[1] = 2 refused: w must lie in [0, 1]" in proc.stderr
    raw = out.read_bytes()
    n_get = len(vr_get)
    got = np.frombuffer(raw[: 8 * steps * n_get]).reshape(steps, n_get)
    status = np.frombuffer(raw[8 * steps * n_get :], dtype=np.int32)
    want = np.array([layout.flatten(o) for o in exp6.c_outputs[:steps]])
    assert rel_diff(got, want) <= TOL
    np.testing.assert_array_equal(status, [int(o["status"]) for o in exp6.c_outputs[:steps]])


class Layout:
    """The value references of the FMU's inputs, w and outputs in FmuController's order."""

    def __init__(self, md: object) -> None:
        from itasc_spec.backends.fmu.controller import STEP_INPUTS, read_blocks

        blocks = read_blocks(md)
        self.inputs = [vr for n in STEP_INPUTS for vr in blocks[n].vrs]
        self.w = list(blocks["w"].vrs)
        self.out_blocks = [b for b in blocks.values() if b.causality == "output"]
        self.outputs = [vr for b in self.out_blocks for vr in b.vrs]

    def flatten(self, out: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([np.ravel(out[b.signal], order="F") for b in self.out_blocks])


# --- co-simulation from the command line ------------------------------------------------------


def test_simulate_backend_fmu_matches_casadi(tmp_path: Path) -> None:
    out = tmp_path / "fmu"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "simulate", str(CYLINDER_SPEC),
         "--experiment", "2", "--backend", "fmu", "--out", str(out)],
        capture_output=True, text=True, check=False, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    ref = simulate(None, load_scenario(scenario_path(2)), "casadi", tmp_path / "casadi", quiet=True)
    rows = [ln for ln in proc.stdout.splitlines() if " | " in ln]
    assert rows == [" | ".join(f.row()) for f in ref.figures]
    with np.load(out / "log.npz") as a, np.load(tmp_path / "casadi" / "log.npz") as b:
        for key in ("q", "q_cmd", "y", "tau_y", "ydot_d", "C_y"):
            assert rel_diff(a[key], b[key]) <= 1e-9, key
        np.testing.assert_array_equal(a["status"], b["status"])
    assert (out / "summary.md").stat().st_size > 0


def test_step_rate_for_the_benchmark(cyl: Built) -> None:
    rate = step_rate(cyl.fmu, steps=500, repeat=1)
    assert rate["period"] == cyl.model.spec.control.period
    assert rate["steps_per_s"] > 0 and rate["real_time_factor"] == pytest.approx(
        rate["steps_per_s"] * rate["period"]
    )


def test_refused_init_is_an_fmu_error(cyl: Built) -> None:
    with FmuController(cyl.fmu) as f, pytest.raises(FmuError, match="cannot start"):
        f.reset(np.full(cyl.model.n, np.nan), None)


def test_batch_rows_equal_single_steps(cyl: Built) -> None:
    model = cyl.model
    x = inputs_at(model)
    with FmuController(cyl.fmu) as a, FmuController(cyl.fmu) as b:
        batch = a.batch(40)
        for k in range(40):
            x["tau_ext"] = np.full(model.n, 0.1 * k)
            for name, value in x.items():
                batch.inputs[name][k] = value
            status = batch.step(k)
            want = b.step(**x)
            assert status == int(want["status"])
            for name, value in want.items():
                if name != "status":
                    assert batch.shapes[name][0] * batch.shapes[name][1] == value.size
                    np.testing.assert_array_equal(batch.outputs[name][k], value.ravel(order="F"))
        with pytest.raises(IndexError):
            batch.step(40)
