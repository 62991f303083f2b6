"""The fmi2 API called from C (every function, refused calls included) under AddressSanitizer +
UBSan and valgrind, against the C library's outputs of experiment 6."""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest

from itasc_spec.backends.c import CConfig
from itasc_spec.backends.c.build import run_tool
from itasc_spec.backends.fmu import FmuConfig, build_binary
from tests.backends.fmu.conftest import TOL, Built, Tee, rel_diff

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)

SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer")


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
        from itasc_spec.backends.fmu.controller import read_blocks
        from itasc_spec.model.signals import STEP_INPUTS

        blocks = read_blocks(md)
        self.inputs = [vr for n in STEP_INPUTS for vr in blocks[n].vrs]
        self.w = list(blocks["w"].vrs)
        self.out_blocks = [b for b in blocks.values() if b.causality == "output"]
        self.outputs = [vr for b in self.out_blocks for vr in b.vrs]

    def flatten(self, out: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([np.ravel(out[b.signal], order="F") for b in self.out_blocks])
