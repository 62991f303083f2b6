"""``check`` names the joints the nominal pose (or ``--q``) is near a position limit of."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.diagnostics.checks import check_model
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, run_cli

NOMINAL = "  nominal_q: [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]"


def spec_with(tmp_path: Path, q7: float, extra: str = "") -> Path:
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    assert NOMINAL in text
    # the spec's own margin (0.05 rad) gives way to this one
    lines = text.splitlines(keepends=True)
    text = "".join(ln for ln in lines if not ln.startswith("  position_margins:"))
    new = NOMINAL.replace("0.0]", f"{q7!r}]") + "\n  position_margins: 0.1" + extra
    path = tmp_path / "near.yaml"
    path.write_text(text.replace(NOMINAL, new), encoding="utf-8")
    return path


def near(report) -> list:  # type: ignore[no-untyped-def]
    return [f for f in report.findings if f.code == "near-joint-limit"]


@pytest.mark.parametrize("spec", [CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two_task"])
def test_the_shipped_specs_are_not_near_a_limit(spec: Path) -> None:
    assert near(check_model(itasc_spec.load(spec))) == []


def test_inside_the_margin_is_a_warning_naming_the_joint(tmp_path: Path) -> None:
    path = spec_with(tmp_path, 2.9)  # lwr_joint_7's upper limit is 2.967 rad, the margin 0.1
    (f,) = near(check_model(itasc_spec.load(path)))
    assert f.severity == "warning" and f.subjects == ("lwr_joint_7",)
    assert f.key == "robot.nominal_q[6]" and f.loc.line > 0
    assert "0.0671 rad from its upper limit" in f.message and "margin of 0.1 rad" in f.message
    res = run_cli("check", str(path), "--strict")  # a warning: --strict fails
    assert res.returncode != 0 and "robot.nominal_q[6]: lwr_joint_7 is" in res.stdout + res.stderr


def test_near_the_band_is_a_note(tmp_path: Path) -> None:
    # 0.367 rad from the limit: beyond the margin, within it + 5 % of the range (0.297 rad)
    (f,) = near(check_model(itasc_spec.load(spec_with(tmp_path, 2.6))))
    assert f.severity == "info" and "slows the task down" in f.message
    assert near(check_model(itasc_spec.load(spec_with(tmp_path, 2.5)))) == []  # 0.467: not near
    # an acceleration limit adds the distance to stop from the velocity limit (3.21 rad/s):
    # v²/2a = 1.03 rad at a = 5 rad/s²
    slow = spec_with(tmp_path, 2.0, "\n  acceleration_limits: 5")
    found = {f.subjects[0]: f for f in near(check_model(itasc_spec.load(slow)))}
    assert found["lwr_joint_7"].severity == "info" and "v²/2a" in found["lwr_joint_7"].hint
    assert "lwr_joint_6" in found  # 0.644 rad from its limit, v = 3.21 rad/s: 1.03 rad to stop


def test_with_limits_off_it_says_they_are_only_flagged(tmp_path: Path) -> None:
    model = itasc_spec.load(spec_with(tmp_path, 2.9), limits=False)
    (f,) = near(check_model(model))
    assert "only flag" in f.message and "JOINT_LIMIT" in f.message


def test_at_a_given_q_it_names_the_configuration(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    q = np.array(model.spec.robot.nominal_q)
    q[3] = -2.05  # lwr_joint_4, 0.044 rad from its lower limit (no margin in the spec)
    (f,) = near(check_model(model, q))
    assert f.key == "robot" and "at this configuration" in f.message and "lower limit" in f.message
