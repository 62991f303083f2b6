"""The new user's path (issue 13, checked by): a robot the project has never seen (a 6-DOF arm
of capsules, its URDF written here, its meshes missing), its spec, one scenario file, and
``simulate`` runs it on the generated C controller and meets the scenario's bound."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import ROOT
from tests.runtime import capsule_arm

SCENARIO = """\
title: a new arm pressing 10 N on its table
spec: capsule_press.yaml
duration: 3.0
environment:
  surfaces:
    - {object: table, shape: box, size: [0.2, 0.2, 0.05], friction: 0.1}
forces:
  press.z:
    - {hold: -10.0}     # press down: the force on the table along its +z is -10 N
windows: {late: [2.0, 3.0]}
metrics:
  - {kind: force_error, output: press.z, source: contact, window: late, stat: max,
     bound: {below: 0.5}, name: contact force within 0.5 N of 10 N after 2 s}
  - {kind: error, output: press.x, window: late, unit: mm, bound: {below: 1}}
"""


@pytest.mark.skipif(shutil.which("gcc") is None, reason="the C backend needs gcc")
def test_a_robot_never_seen_runs_its_scenario_and_meets_its_bound(tmp_path: Path) -> None:
    capsule_arm.write_spec(tmp_path, meshes=True, gap=0.005)
    (tmp_path / "press.yaml").write_text(SCENARIO, encoding="utf-8")
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "cli.py"),
            "simulate",
            "--scenario",
            "press.yaml",
            "--backend",
            "c",
            "--out",
            "out",
        ],
        capture_output=True,
        text=True,
        check=False,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    assert "capsules along the link" in proc.stderr  # the missing meshes, one warning line each
    assert all(line.startswith("warning: ") for line in proc.stderr.splitlines())
    summary = (tmp_path / "out" / "summary.md").read_text(encoding="utf-8")
    assert "every bound met" in summary
    assert "| contact force within 0.5 N of 10 N after 2 s |" in summary
    assert "wrote out/summary.md: every bound met" in proc.stdout
