"""docs/examples/fri_loop.c, the documented way to run the generated C in a 1 kHz loop, builds
with the issue's strict flags against the generated library and behaves as eq. 25 predicts."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.backends.c import emit_and_build
from itasc_spec.backends.c.build import build_executable
from itasc_spec.backends.c.config import CConfig
from tests.conftest import CYLINDER_SPEC, ROOT

EXAMPLE = ROOT / "docs" / "examples" / "fri_loop.c"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is needed")


def test_fri_loop_example_runs_and_h_returns_as_eq_25_predicts(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    emit_and_build(model, tmp_path / "c")
    exe = tmp_path / "fri_loop"
    build_executable([EXAMPLE, tmp_path / "c" / "libcylinder_lwr.a"], exe, CConfig(),
                     include=[tmp_path / "c"])  # fmt: skip
    run = subprocess.run([str(exe)], capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stdout + run.stderr
    counts = re.search(r"steps (\d+) taken (\d+) held (\d+) limited (\d+)", run.stdout)
    assert counts is not None, run.stdout
    assert [int(g) for g in counts.groups()] == [4000, 4000, 0, 0]
    dev = re.search(r"h yields ([\d.]+) mm under the push and is back to ([\d.e-]+) mm", run.stdout)
    assert dev is not None, run.stdout
    pushed, after = float(dev[1]), float(dev[2])
    # h is an impedance output (w = 0.8, kp = 5/s): it yields to the push, and once released
    # returns as exp(-t / tau), tau = w / ((1 - w) kp) = 0.8 s, for the 2 s the example runs on
    row = next(r for r in model.rows if r.name == "h")
    tau = row.weight / ((1.0 - row.weight) * row.kp)
    assert pushed > 1.0  # mm
    assert after / pushed == pytest.approx(math.exp(-2.0 / tau), rel=0.2)
