"""``compile --precision float|double``: the float source holds no double anywhere, both
precisions build cleanly with gcc and clang under the tests' flags plus -Wdouble-promotion (and
as C++), and the float controller agrees with the CasADi Function within the bounds that
docs/c_backend.md documents."""

from __future__ import annotations

import functools
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from benchmarks.embedded_support import FLOAT_BOUNDS
from itasc_spec.backends.c import CConfig, CLibrary, Status, emit_and_build, load
from itasc_spec.backends.c.config import STRICT_WARNINGS
from itasc_spec.cli import main as cli_main
from itasc_spec.model import Model
from tests.conftest import CYLINDER_SPEC, ROOT, TWO_TASK_SPEC, random_state, ref_problem

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

SPECS = {"cylinder": CYLINDER_SPEC, "two_task": TWO_TASK_SPEC}
N_STATES = 300  # per spec (benchmarks/float_accuracy.py measures the table over 1000)
# the tests' strict flags (issue 3's and -Wvla) and the promotion warning clang enforces
STRICT = ("-std=c99", "-O2", *STRICT_WARNINGS, "-Wdouble-promotion")
CXX_STRICT = ("-std=c++17", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Wshadow", "-Wconversion",
              "-Wdouble-promotion", "-Werror")  # fmt: skip


@dataclass
class Built:
    model: Model
    folder: Path
    lib: CLibrary


@pytest.fixture(scope="module")
def builds(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], Built]:
    root = tmp_path_factory.mktemp("precision")
    out = {}
    for key, spec in SPECS.items():
        model = itasc_spec.load(spec)
        for precision in ("double", "float"):
            folder = root / f"{key}_{precision}"
            emit_and_build(model, folder, CConfig(precision=precision))
            out[key, precision] = Built(model, folder, load(folder))
    return out


def _code(path: Path) -> str:
    """C source without comments and string literals."""
    text = re.sub(r"/\*.*?\*/", "", path.read_text(encoding="ascii"), flags=re.S)
    return re.sub(r'"[^"\n]*"', '""', text)


def test_float_source_has_no_double(builds: dict[tuple[str, str], Built]) -> None:
    b = builds["cylinder", "float"]
    name = b.model.spec.name
    header, source = _code(b.folder / f"{name}.h"), _code(b.folder / f"{name}.c")
    assert f"typedef float {name}_num;" in header
    for text in (header, source):
        assert not re.search(r"\bdouble\b", text)
        # every floating literal has the f suffix (2.5e-01f, 1.f, 0.0f)
        literals = re.findall(r"(?<![\w.])(\d+\.\d*(?:[eE][+-]?\d+)?|\d+[eE][+-]?\d+)(\w?)", text)
        assert literals and all(suffix == "f" for _, suffix in literals), literals[:5]
        assert "HUGE_VAL" not in text.replace("HUGE_VALF", "")
    calls = set(re.findall(r"\b(sin|cos|sqrt|fabs|fmax|fmin|atan2|acos|asin|exp|log)f?\(", source))
    assert calls and all(f"{c}f(" in source and f" {c}(" not in source for c in calls), calls
    # the double build is the same API: one typedef apart
    dbl = _code(builds["cylinder", "double"].folder / f"{name}.h")
    assert f"typedef double {name}_num;" in dbl
    assert _api_lines(dbl) == _api_lines(header)


def _api_lines(header: str) -> list[str]:
    """The header's declarations (structs, prototypes) with the literals masked."""
    masked = re.sub(r"[-+]?\d[\d.eE+-]*f?", "N", header.replace("HUGE_VALF", "HUGE_VAL"))
    masked = masked.replace("typedef float", "typedef double")
    return [line for line in masked.splitlines() if line.strip()]


@pytest.mark.parametrize("precision", ["double", "float"])
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_strict_build(builds: dict[tuple[str, str], Built], cc: str, precision: str) -> None:
    """gcc and clang, -Wdouble-promotion on top of the tests' flags, every warning an error.
    gcc: the backend's own build of the parts has these flags; clang: the source as one unit."""
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} is not installed (.ci/run installs it)")
    for key in SPECS:
        b = builds[key, precision]
        name = b.model.spec.name
        if cc == "gcc":
            flags = b.lib.manifest["c"]["cflags"]
            assert all(f in flags for f in STRICT), flags
            continue
        cmd = [cc, *STRICT, "-c", f"{name}.c", "-o", "/dev/null"]
        proc = subprocess.run(cmd, cwd=b.folder, capture_output=True, text=True, check=False)
        assert proc.returncode == 0, (cmd, proc.stderr[-2000:])


def test_the_flags_catch_a_promotion(tmp_path: Path) -> None:
    """The store that issue 14 found (a float NAN into a double) fails clang's build under these
    flags, and a double literal in float arithmetic fails gcc's: the checks above can fail."""
    (tmp_path / "nan.c").write_text(
        "#include <math.h>\ndouble f(void);\ndouble f(void) { double x = NAN; return x; }\n"
    )
    (tmp_path / "lit.c").write_text("float g(float x);\nfloat g(float x) { return x * 0.5; }\n")
    cases = [("gcc", "lit.c")]
    if shutil.which("clang") is not None:
        cases += [("clang", "nan.c"), ("clang", "lit.c")]
    for cc, src in cases:
        cmd = [cc, *STRICT, "-c", src, "-o", "/dev/null"]
        proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, check=False)
        assert proc.returncode != 0 and "double-promotion" in proc.stderr, (cc, src, proc.stderr)


FIRMWARE = r"""
// A C++17 firmware's use of the generated controller: the header as it is, the C library.
#include <cmath>
#include <cstdio>
#include "NAME.h"

int main() {
    static NAME_controller c;
    NAME_inputs in{};
    NAME_outputs out{};
    const NAME_num q0[UPPER_NQ] = {Q0};
    const NAME_num y0[UPPER_NY] = {Y0};
    int status = NAME_init(&c, nullptr, q0);
    for (int i = 0; i < UPPER_NQ; ++i) in.q[i] = q0[i];
    for (int i = 0; i < UPPER_NY; ++i) in.y_d[i] = y0[i];
    for (int k = 0; k < 100; ++k) {
        status |= NAME_step(&c, &in, &out);
        for (int i = 0; i < UPPER_NQ; ++i) in.q[i] = out.q_cmd[i];
    }
    std::printf("status %d q_cmd0 %.17g\n", status, static_cast<double>(out.q_cmd[0]));
    return status == UPPER_OK ? 0 : 1;
}
"""


def test_builds_as_cplusplus_and_links_into_a_cplusplus_firmware(
    builds: dict[tuple[str, str], Built], tmp_path: Path
) -> None:
    if shutil.which("g++") is None:
        pytest.skip("g++ is not installed")
    b = builds["cylinder", "double"]
    name = b.model.spec.name
    cmd = ["g++", "-x", "c++", *CXX_STRICT, "-c", f"{name}.c", "-o", "/dev/null"]
    proc = subprocess.run(cmd, cwd=b.folder, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for precision in ("double", "float"):
        f = builds["cylinder", precision]
        suffix = "f" if precision == "float" else ""
        q_init = np.array(b.model.spec.robot.nominal_q)
        y_d = np.asarray(b.model.default_inputs(q_init)["y_d"]).ravel() + 0.01
        text = FIRMWARE.replace("UPPER", name.upper()).replace("NAME", name)
        text = text.replace("Q0", ", ".join(f"{float(v)!r}{suffix}" for v in q_init))
        text = text.replace("Y0", ", ".join(f"{float(v)!r}{suffix}" for v in y_d))
        src = tmp_path / f"firmware_{precision}.cpp"
        src.write_text(text, encoding="ascii")
        exe = tmp_path / f"firmware_{precision}"
        cmd = ["g++", *CXX_STRICT, f"-I{f.folder}", str(src), str(f.folder / f"lib{name}.a"),
               "-lm", "-o", str(exe)]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=30, check=False)
        assert run.returncode == 0, run.stdout + run.stderr
        c = f.lib.controller()
        q = q_init.copy()
        for _ in range(100):
            q = c.step(q, y_d=y_d)["q_cmd_next"]
        assert run.stdout.split()[:2] == ["status", "0"]
        assert float(run.stdout.split()[3]) == q[0]  # the same library through ctypes


# --- accuracy --------------------------------------------------------------------------------


@functools.cache
def _states(key: str) -> list[dict[str, np.ndarray]]:
    model = itasc_spec.load(SPECS[key])
    problem = ref_problem(model)
    rng = np.random.default_rng(101 + len(key))
    return [random_state(model, problem, rng) for _ in range(N_STATES)]


@pytest.mark.parametrize("key", list(SPECS))
def test_float_step_within_the_documented_bound(
    builds: dict[tuple[str, str], Built], key: str
) -> None:
    """One step of the float library against the CasADi Function (double) at random states:
    per output the normwise relative difference, the closure residual absolutely."""
    b = builds[key, "float"]
    f = b.model.step_function()
    bounds = FLOAT_BOUNDS["one_step"]
    worst: dict[str, float] = {}
    for inputs in _states(key):
        got = b.lib(**inputs)
        want = {k: np.asarray(v) for k, v in f(**inputs).items()}
        for name, value in want.items():
            if name == "closure_residual":
                err = float(np.abs(got[name]).max())
            elif name == "saturation":  # a joint whose velocity is at its bound within float
                # rounding may be marked saturated in one and not in the other: how far apart
                # the velocities of the joints marked differently are
                flip = got[name].ravel() != value.ravel()
                dq = np.abs(got["qdot_d"].ravel() - want["qdot_d"].ravel())
                err = float(dq[flip].max(initial=0.0) / np.abs(want["qdot_d"]).max())
            else:  # relative; absolute where the value is 0 (ydot_cut without a travel bound)
                diff, scale = np.abs(got[name] - value).max(), np.abs(value).max()
                err = float(diff / scale if scale > 0.0 else diff)
            assert not np.isnan(err), name
            worst[name] = max(worst.get(name, 0.0), err)
    assert set(worst) == set(bounds)
    over = {k: (v, bounds[k]) for k, v in worst.items() if not v <= bounds[k]}
    assert not over, over
    # and it is float: worse than double's 1e-12 (the comparison is not of two double builds)
    assert worst["y"] > 1e-9


def test_float_controller_status_and_state(builds: dict[tuple[str, str], Built]) -> None:
    b = builds["cylinder", "float"]
    model, lib = b.model, b.lib
    assert lib.precision == "float" and lib.manifest["c"]["real_bytes"] == 4
    assert lib.manifest["c"]["tolerances"]["CLOSURE_TOL"] == "1e-05f"
    q0 = np.array(model.spec.robot.nominal_q)
    c = lib.controller()
    assert c.status == Status.OK  # the loop closed at init, within float's INIT_TOL
    np.testing.assert_allclose(c.chi_f, model.closed_chi(q0), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(c.q_cmd, q0.astype(np.float32))
    y0 = c.step(q0)["y"]
    held = c.q_cmd
    bad = q0.copy()
    bad[2] = np.nan
    out = c.step(bad, y_d=y0)
    assert Status(int(out["status"])) == Status.NONFINITE_INPUT
    np.testing.assert_array_equal(out["q_cmd_next"], held)
    out = c.step(q0, y_d=y0 + 1.0)  # a jump of the set-point: beyond the velocity limits
    status = Status(int(out["status"]))  # slowed down to them (the limit handling, in float)
    assert status == Status.SATURATED | Status.TASK_SCALED, status
    vel = np.array([j.velocity for j in model.spec.robot.joints], dtype=np.float32)
    assert np.all(np.abs(out["qdot_d"]) <= vel) and 0 < out["task_scale"] < 1
    c.set_params({"w": np.full(model.m, 0.5)})
    np.testing.assert_array_equal(c.params["w"], np.full(model.m, 0.5))
    with pytest.raises(ValueError, match="refused"):
        c.set_params({"period": -1.0})


def test_precision_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = str(CYLINDER_SPEC)
    args = ["compile", spec, "--target", "c", "--no-build", "--precision", "float", "--out"]
    assert cli_main([*args, str(tmp_path / "f")]) == 0
    assert "typedef float cylinder_lwr_num;" in (tmp_path / "f" / "cylinder_lwr.h").read_text()
    for target in ("fmu", "casadi"):
        out = tmp_path / target
        code = cli_main(["compile", spec, "--target", target, "--precision", "float",
                         "--out", str(out)])  # fmt: skip
        err = capsys.readouterr().err.strip()
        assert code == 2 and not out.exists(), err
        assert err.startswith("error: <command line>: --precision float:") and "\n" not in err


def test_docs_table_states_the_bounds() -> None:
    """docs/c_backend.md's accuracy table shows the bounds these tests and the boards check."""
    text = (ROOT / "docs" / "c_backend.md").read_text(encoding="utf-8")
    for kind, bounds in FLOAT_BOUNDS.items():
        for name, bound in bounds.items():
            row = re.search(rf"^\| `{name}` \|.*$", text, re.M)
            assert row is not None, name
            assert f"{bound:.0e}".replace("e-0", "e-") in row.group(0), (kind, name, row.group(0))
