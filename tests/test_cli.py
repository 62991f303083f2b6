"""The compile and inspect commands as a user runs them."""

from __future__ import annotations

import json
import math
from pathlib import Path

import casadi as ca
import numpy as np

import itasc_spec
from itasc_spec.backends.casadi import load as load_casadi
from itasc_spec.model.analysis import analyse_rows
from tests.conftest import CYLINDER_SPEC, run_cli


def test_compile_casadi_writes_function_and_manifest(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    proc = run_cli("compile", str(CYLINDER_SPEC), "--target", "casadi", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    f, manifest = load_casadi(out)
    model = itasc_spec.load(CYLINDER_SPEC)
    assert isinstance(f, ca.Function) and f.name() == "cylinder_lwr"
    assert [s["name"] for s in manifest["inputs"]] == f.name_in()
    assert [s["name"] for s in manifest["outputs"]] == f.name_out()
    assert manifest["spec_sha256"] == model.spec.sha256
    rows = manifest["rows"]
    assert [(r["coord"], r["mode"], r["weight"]) for r in rows] == [
        ("h", "impedance", 0.8),
        ("theta", "impedance", 0.8),
        ("r", "position", 0.0),
        ("alpha", "position", 0.0),
        ("beta", "position", 0.0),
        ("gamma", "position", 0.0),
    ]
    assert all(r["task"] == "cyl" for r in rows)
    shapes = {s["name"]: tuple(s["shape"]) for s in manifest["inputs"]}
    assert shapes["q"] == (7, 1) and shapes["chi_f_guess"] == (6, 1)
    assert shapes["compliance_cylinder"] == (6, 6)
    inputs = model.default_inputs()
    got, want = f(**inputs), model.step_function()(**inputs)
    for k in f.name_out():
        np.testing.assert_array_equal(np.asarray(got[k]), np.asarray(want[k]))


def test_inspect_prints_the_analysis_table() -> None:
    proc = run_cli("inspect", str(CYLINDER_SPEC))
    assert proc.returncode == 0, proc.stderr
    model = itasc_spec.load(CYLINDER_SPEC)
    inputs = model.default_inputs()
    c_y = np.asarray(model.step_function()(**inputs)["C_y"])
    for info in analyse_rows(model.rows, c_y, inputs["w"], inputs["kp"]):
        line = next(ln for ln in proc.stdout.splitlines() if ln.startswith(f"cyl.{info.row.name} "))
        assert info.row.mode.value in line
        if math.isinf(info.stiffness):
            assert "∞" in line
        else:
            assert f"{info.stiffness:.4g} N" in line


def test_inspect_at_a_given_configuration_and_mode_override() -> None:
    q = ["0.1", "0.5", "0", "-1.2", "0", "1.4", "0.2"]
    proc = run_cli("inspect", str(CYLINDER_SPEC), "--q", *q, "--mode", "h=force")
    assert proc.returncode == 0, proc.stderr
    h_line = next(ln for ln in proc.stdout.splitlines() if ln.startswith("cyl.h "))
    assert "force" in h_line and "N·s/m" in h_line
    bad = run_cli("inspect", str(CYLINDER_SPEC), "--q", "0", "1")
    assert bad.returncode == 2 and "--q" in bad.stderr


def test_manifest_is_deterministic(tmp_path: Path) -> None:
    for name in ("a", "b"):
        assert run_cli("compile", str(CYLINDER_SPEC), "--out", str(tmp_path / name)).returncode == 0
    a = json.loads((tmp_path / "a" / "manifest.json").read_text())
    b = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert a == b


def test_compile_piece_size_option(tmp_path: Path) -> None:
    """--piece-size 0: the C as one kernel function (also for the FMU); a bad N: exit 2."""
    spec = str(CYLINDER_SPEC)
    for target, out in (("c", tmp_path / "c"), ("fmu", tmp_path / "fmu")):
        args = ("compile", spec, "--target", target, "--out", str(out), "--no-build")
        done = run_cli(*args, "--piece-size", "0")
        assert done.returncode == 0, done.stderr
        manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
        assert manifest["c"]["kernel_parts"] == 1
    done = run_cli("compile", spec, "--target", "c", "--out", str(tmp_path / "x"), "--no-build")
    assert done.returncode == 0, done.stderr
    parts = json.loads((tmp_path / "x" / "manifest.json").read_text("utf-8"))["c"]["kernel_parts"]
    finer_args = ("compile", spec, "--target", "c", "--out", str(tmp_path / "y"), "--no-build")
    done = run_cli(*finer_args, "--piece-size", "500")
    assert done.returncode == 0, done.stderr
    finer = json.loads((tmp_path / "y" / "manifest.json").read_text("utf-8"))["c"]["kernel_parts"]
    assert 1 < parts < finer  # pieces of about 1000 instructions by default, 500 when asked
    bad = run_cli("compile", spec, "--target", "c", "--piece-size", "-3")
    assert bad.returncode == 2 and "--piece-size: expected an integer >= 0" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_closed_pipe_is_not_a_traceback() -> None:
    """``check … | head -1``: the reader closes the pipe after one line; no traceback."""
    import subprocess
    import sys

    from tests.conftest import ROOT

    proc = subprocess.Popen(
        [sys.executable, str(ROOT / "cli.py"), "check", str(CYLINDER_SPEC)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None and proc.stderr is not None
    first = proc.stdout.readline()
    proc.stdout.close()  # as head does after its line
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert first.startswith(b"check cylinder_lwr")
    assert "Traceback" not in err, err
    assert proc.returncode in (0, 141), (proc.returncode, err)
