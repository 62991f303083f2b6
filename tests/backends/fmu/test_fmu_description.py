"""The FMU as a file: its modelDescription (fmpy's validator, every element named and
measured), the two-task FMU against the C library, fmpy's standalone simulation, and a rebuild
of the source FMU by ``fmpy compile``."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.model_description import read_build_description
from fmpy.validation import validate_fmu

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends.c.build import run_tool
from itasc_spec.backends.fmu import emit_and_build
from itasc_spec.backends.fmu.controller import FmuController
from itasc_spec.cli import main as cli_main
from tests.backends.fmu.conftest import TOL, Built, inputs_at, rel_diff
from tests.conftest import CYLINDER_SPEC, ROOT, TWO_TASK_SPEC

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)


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
    outputs = {"q_cmd": n, "qdot_d": n, "y": m, "ydot_d": m, "tau_y": m, "chi_f": 6, "ydot_cut": m}
    outputs |= {"closure_residual": 1, "jf_ratio": 1, "saturation": n}  # saturation: unit 1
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
    scale = by_name.pop("task_scale")  # the joint limit handling's s (issue 11)
    assert scale.causality == "output" and scale.unit is not None and scale.description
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
