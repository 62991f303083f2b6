"""The FMU in a closed loop: the C library's numbers and status at every step of experiment 6,
and ``simulate --backend fmu`` against the CasADi backend."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from runtime.commands import simulate
from runtime.scenario import load_scenario, scenario_path
from tests.backends.fmu.conftest import TOL, Tee, rel_diff
from tests.conftest import CYLINDER_SPEC, ROOT

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the FMU", allow_module_level=True)


def test_fmu_equals_the_c_library_at_every_step_of_experiment_6(exp6: Tee) -> None:
    assert exp6.status_differs == 0
    assert max(exp6.worst.values()) <= TOL, exp6.worst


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
