"""The C backend's checks again, under AddressSanitizer + UBSan, in a C driver: the stateless
Function at the random states and the closed loop, against the checked ctypes run."""

from __future__ import annotations

import ctypes
import shutil
import subprocess

import numpy as np
import pytest

from itasc_spec.backends.c import CConfig, CLibrary, Status
from itasc_spec.backends.c.build import build_executable
from itasc_spec.backends.c.config import HOLDS
from itasc_spec.model import Model
from tests.backends.c.conftest import SPECS, Built, casadi_eval, rel_error, states
from tests.backends.c.trajectory import (
    trajectory,
)
from tests.c_support import SANITIZE_FLAGS, sanitizer_env

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)


# --- the same checks under AddressSanitizer and UBSan --------------------------------------------

DRIVER = r"""
/* test driver: replays states and closed-loop inputs through the generated C API */
#include <stdio.h>
#include <stdlib.h>
#include "PFX.h"

static const int in_size[] = {IN_SIZES};
static const int out_size[] = {OUT_SIZES};
#define N_IN ((int)(sizeof in_size / sizeof in_size[0]))
#define N_OUT ((int)(sizeof out_size / sizeof out_size[0]))

static FILE *open_file(const char *path, const char *mode) {
    FILE *f = fopen(path, mode);
    if (!f) { perror(path); exit(3); }
    return f;
}
static void get(void *p, size_t n, FILE *f) {
    if (fread(p, 1, n, f) != n) { fprintf(stderr, "short read\n"); exit(3); }
}
static void put(const void *p, size_t n, FILE *f) {
    if (fwrite(p, 1, n, f) != n) { fprintf(stderr, "short write\n"); exit(3); }
}

int main(int argc, char **argv) {
    /* argv: states.bin n_states eval.bin  steps.bin n_steps stepped.bin */
    int i, k, n_states, n_steps, status[2];
    const double *arg[N_IN];
    double *argbuf[N_IN], *res[N_OUT];
    PFX_controller *c, *c1, *c2;
    PFX_params params;
    double q0[PFXU_NQ];
    FILE *in, *out;
    if (argc != 7) return 2;
    n_states = atoi(argv[2]);
    n_steps = atoi(argv[5]);
    c = malloc(sizeof *c);  /* exactly sized: ASan sees any access past the struct */
    for (i = 0; i < N_IN; ++i) {
        argbuf[i] = malloc(sizeof(double) * (size_t)in_size[i]);
        arg[i] = argbuf[i];
    }
    for (i = 0; i < N_OUT; ++i) res[i] = malloc(sizeof(double) * (size_t)out_size[i]);
    in = open_file(argv[1], "rb");
    out = open_file(argv[3], "wb");
    for (k = 0; k < n_states; ++k) {
        for (i = 0; i < N_IN; ++i) get(argbuf[i], sizeof(double) * (size_t)in_size[i], in);
        PFX_eval(c, arg, res);
        for (i = 0; i < N_OUT; ++i) put(res[i], sizeof(double) * (size_t)out_size[i], out);
    }
    fclose(in); fclose(out);
    for (i = 0; i < N_IN; ++i) free(argbuf[i]);
    for (i = 0; i < N_OUT; ++i) free(res[i]);
    free(c);

    in = open_file(argv[4], "rb");
    out = open_file(argv[6], "wb");
    get(&params, sizeof params, in);
    get(q0, sizeof q0, in);
    c1 = malloc(sizeof *c1);
    c2 = malloc(sizeof *c2);
    status[0] = PFX_init(c1, &params, q0);
    status[1] = PFX_init(c2, 0, q0);
    put(status, sizeof status, out);
    for (k = 0; k < n_steps; ++k) {
        PFX_inputs *x1 = malloc(sizeof *x1), *x2 = malloc(sizeof *x2);
        PFX_outputs *y1 = malloc(sizeof *y1), *y2 = malloc(sizeof *y2);
        get(x1, sizeof *x1, in);
        get(x2, sizeof *x2, in);
        PFX_step(c1, x1, y1);
        PFX_step(c2, x2, y2);
        put(y1, sizeof *y1, out);
        put(y2, sizeof *y2, out);
        free(x1); free(x2); free(y1); free(y2);
    }
    fclose(in); fclose(out);
    free(c1); free(c2);
    return 0;
}
"""


def _fill(struct: ctypes.Structure, values: dict[str, np.ndarray], fields: list[dict]) -> None:
    for f in fields:
        v = np.asarray(values[f["signal"]], dtype=float).ravel(order="F")
        if f["scalar"]:
            setattr(struct, f["name"], float(v[0]))
        else:
            getattr(struct, f["name"])[:] = v.tolist()


@pytest.mark.parametrize("key", [*SPECS, "axis"])
def test_same_checks_under_sanitizers(built_all: dict[str, Built], key: str) -> None:
    b = built_all[key]
    lib, c = b.lib, b.lib.manifest.sections["c"]
    folder = b.folder / "asan"
    folder.mkdir(exist_ok=True)
    # the stateless states: the random ones (at and near r = 0 for the axis spec)
    if key == "axis":
        q0 = np.array(b.model.spec.robot.nominal_q)
        base = b.model.default_inputs(q0 + 0.3 * np.eye(b.model.n)[0])
        on_axis = {**base, "q": q0, "chi_f_guess": np.where(np.arange(6) == 2, 0.0, 1.0)}
        cases = [base, on_axis]
        traj_inputs = [
            ({"q": q0 + d * np.eye(b.model.n)[0], **_zero_setpoints(b.model)},) * 2
            for d in (0.0, 1e-5, 1e-5, 0.3)
        ]
        params = b.model.default_parameters()
    else:
        cases = states(key)
        traj = trajectory(b)
        traj_inputs = [tuple(pair) for pair in traj.inputs]
        params, q0 = traj.params, traj.q0
    want_init, want_steps = replay(lib, params, q0, traj_inputs)
    if key == "axis":  # exactly on the axis: flagged, and held or taken by rounding (see
        # test_c_status.test_singular_jf_at_r_zero): a taken step's velocities are bounded
        first = want_steps[0][0]
        assert Status.SINGULAR_JF in Status(int(first["status"]))
        if not Status(int(first["status"])) & HOLDS:
            limits = np.array([j.velocity for j in b.model.spec.robot.joints])
            assert np.all(np.abs(first["qdot_d"]) <= limits), first["qdot_d"]
    else:
        assert want_init == traj.init_status
        for pair, again in zip(traj.outputs, want_steps, strict=True):
            for out, out_again in zip(pair, again, strict=True):
                for name, value in out.items():
                    np.testing.assert_array_equal(out_again[name], value)
    names_in = [n for n, _ in lib.inputs]
    with open(folder / "states.bin", "wb") as fh:
        for inputs in cases:
            for name, (r, k) in lib.inputs:
                value = np.asarray(inputs.get(name, np.zeros((r, k))), dtype=float)
                fh.write(value.reshape(r, k).ravel(order="F").tobytes())
    with open(folder / "steps.bin", "wb") as fh:
        p = lib.Params()
        _fill(p, params, c["params"])
        fh.write(bytes(p))
        fh.write(np.asarray(q0, dtype=float).tobytes())
        for pair in traj_inputs:
            for inputs in pair:
                x = lib.Inputs()
                _fill(x, inputs, c["inputs"])
                fh.write(bytes(x))
    driver = folder / "driver.c"
    sizes_in = ", ".join(str(r * k) for _, (r, k) in lib.inputs)
    sizes_out = ", ".join(str(r * k) for _, (r, k) in lib.outputs)
    text = DRIVER.replace("PFXU", b.model.spec.name.upper()).replace("PFX", b.model.spec.name)
    text = text.replace("IN_SIZES", sizes_in)
    driver.write_text(text.replace("OUT_SIZES", sizes_out))
    exe = folder / "driver"
    config = CConfig(optimize=("-O0",), warnings=("-Wall", "-Werror"))
    build_executable(
        [driver, b.folder / f"{b.model.spec.name}.c"], exe, config, SANITIZE_FLAGS, [b.folder]
    )
    env = sanitizer_env()
    proc = subprocess.run(
        [exe, folder / "states.bin", str(len(cases)), folder / "eval.bin",
         folder / "steps.bin", str(len(traj_inputs)), folder / "stepped.bin"],
        capture_output=True, text=True, env=env, check=False, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0 and "runtime error" not in proc.stderr, proc.stderr[-3000:]
    assert "Sanitizer" not in proc.stderr, proc.stderr[-3000:]
    # the sanitized stateless results: the CasADi Function's
    raw = np.fromfile(folder / "eval.bin")
    offset = 0
    worst = 0.0
    for inputs in cases:
        want = casadi_eval(b.model, {k: v for k, v in inputs.items() if k in names_in})
        for name, (r, k) in lib.outputs:
            got = raw[offset : offset + r * k].reshape(r, k, order="F")
            offset += r * k
            if key == "axis":
                np.testing.assert_array_equal(got, want[name])
            else:
                worst = max(worst, rel_error(got, want[name]))
    assert offset == raw.size and worst <= 1e-12
    # the sanitized closed loop: what the checked ctypes run gave (status, outputs)
    data = (folder / "stepped.bin").read_bytes()
    init_status = tuple(np.frombuffer(data[:8], dtype=np.int32))
    size = ctypes.sizeof(lib.Outputs)
    outs = [
        lib.Outputs.from_buffer_copy(data, 8 + i * size) for i in range((len(data) - 8) // size)
    ]
    assert len(outs) == 2 * len(traj_inputs)
    assert init_status == want_init
    for k, pair in enumerate(want_steps):
        for i, want_out in enumerate(pair):
            got = outs[2 * k + i]
            assert got.status == int(want_out["status"]), (k, i)
            for f in c["outputs"]:
                value = np.array(getattr(got, f["name"]))
                np.testing.assert_array_equal(value, want_out[f["signal"]].ravel(order="F"))


def replay(
    lib: CLibrary,
    params: dict[str, np.ndarray],
    q0: np.ndarray,
    inputs: list[tuple[dict[str, np.ndarray], ...]],
) -> tuple[tuple[int, int], list[tuple[dict[str, np.ndarray], ...]]]:
    """The driver's closed loop through ctypes: controller 1 on ``params``, 2 on the defaults."""
    c1, c2 = lib.controller(), lib.controller()
    init = (int(c1.init(q0, params)), int(c2.init(q0)))
    return init, [(c1.step(**x1), c2.step(**x2)) for x1, x2 in inputs]


def _zero_setpoints(model: Model) -> dict[str, np.ndarray]:
    n, m = model.n, model.m
    zeros = {k: np.zeros(m) for k in ("y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")}
    return {"tau_ext": np.zeros(n), **zeros}
