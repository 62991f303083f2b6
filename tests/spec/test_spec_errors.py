"""Bad specs: one line naming file:line:col, the key and what would be valid; exit status 2."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.errors import SpecError
from tests.conftest import CYLINDER_SPEC, ROOT

GOOD = CYLINDER_SPEC.read_text(encoding="utf-8")


def _mutate(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new, 1)


def _line_of(text: str, needle: str) -> int:
    lines = text.splitlines()
    exact = [i for i, ln in enumerate(lines, 1) if ln.rstrip().endswith(needle)]
    return exact[0] if exact else next(i for i, ln in enumerate(lines, 1) if needle in ln)


CASES = [
    # (id, mutated text, line marker, key, words in the message)
    ("unknown_top_key", GOOD + "colour: red\n", "colour: red", "colour", "unknown key"),
    (
        "unknown_robot_key",
        _mutate("  tip: lwr_link_ee", "  tip: lwr_link_ee\n  tipp: x"),
        "tipp:",
        "robot.tipp",
        "unknown key",
    ),
    (
        "wrong_type",
        _mutate("joint_stiffness: 1000 ", "joint_stiffness: stiff "),
        "joint_stiffness",
        "robot.joint_stiffness",
        "expected a number",
    ),
    (
        "unknown_link",
        _mutate("tip: lwr_link_ee", "tip: lwr_link_99"),
        "lwr_link_99",
        "robot.tip",
        "does not exist",
    ),
    (
        "unknown_robot",
        _mutate("urdf: lwr", "urdf: kuka_kr16"),
        "kuka_kr16",
        "robot.urdf",
        "no such robot",
    ),
    (
        "unknown_coord",
        _mutate("{coord: r, mode: position}", "{coord: rho, mode: position}"),
        "rho",
        "tasks[0].outputs[2].coord",
        "not in this task",
    ),
    (
        "unknown_primitive",
        _mutate("{type: trans_y, coord: r}", "{type: trans_w, coord: r}"),
        "trans_w",
        "tasks[0].vkc[2].type",
        "unknown primitive",
    ),
    (
        "five_primitives",
        _mutate("      - {type: rot_z, coord: gamma}\n", ""),
        "    vkc:",
        "tasks[0].vkc",
        "exactly six",
    ),
    (
        "seven_primitives",
        _mutate(
            "      - {type: rot_z, coord: gamma}\n",
            "      - {type: rot_z, coord: gamma}\n      - {type: rot_x, coord: delta}\n",
        ),
        "    vkc:",
        "tasks[0].vkc",
        "exactly six",
    ),
    (
        "weight_out_of_range",
        _mutate(
            "{coord: h, mode: impedance, weight: 0.8}", "{coord: h, mode: impedance, weight: 1.5}"
        ),
        "weight: 1.5",
        "tasks[0].outputs[0].weight",
        "outside [0, 1]",
    ),
    (
        "impedance_w1",
        _mutate(
            "{coord: h, mode: impedance, weight: 0.8}", "{coord: h, mode: impedance, weight: 1}"
        ),
        "weight: 1}",
        "tasks[0].outputs[0].weight",
        "0 < w < 1",
    ),
    (
        "impedance_w0",
        _mutate(
            "{coord: h, mode: impedance, weight: 0.8}", "{coord: h, mode: impedance, weight: 0}"
        ),
        "weight: 0}",
        "tasks[0].outputs[0].weight",
        "0 < w < 1",
    ),
    (
        "unknown_mode",
        _mutate("{coord: r, mode: position}", "{coord: r, mode: admittance}"),
        "admittance",
        "tasks[0].outputs[2].mode",
        "unknown mode",
    ),
    (
        "missing_key",
        _mutate("    o1: cylinder\n", ""),
        "  - name: cyl",
        "tasks[0].o1",
        "missing required key",
    ),
    (
        "yaml_syntax",
        _mutate("name: cylinder_lwr", "name: [cylinder_lwr"),
        None,
        "yaml",
        "syntax error",
    ),
]


@pytest.mark.parametrize(
    ("text", "marker", "key", "words"), [c[1:] for c in CASES], ids=[c[0] for c in CASES]
)
def test_bad_spec_message(
    tmp_path: Path, text: str, marker: str | None, key: str, words: str
) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        itasc_spec.load(path)
    err = info.value
    line = err.one_line()
    assert "\n" not in line
    assert line.startswith(f"{path}:"), line
    assert err.key == key, line
    assert words in err.message, line
    assert "; valid: " in line or key == "yaml", line
    if marker is not None:
        assert err.where.line == _line_of(text, marker), line


def test_cli_reports_one_line_exit_2_and_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(_mutate("tip: lwr_link_ee", "tip: lwr_link_99"), encoding="utf-8")
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "cli.py"),
            "compile",
            str(bad),
            "--target",
            "casadi",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert f"{bad}:{_line_of(bad.read_text(), 'lwr_link_99')}:" in lines[0]
    assert "robot.tip" in lines[0] and "valid:" in lines[0]
    assert not out.exists() and list(tmp_path.iterdir()) == [bad]


def test_cli_mode_override_names_unknown_output(tmp_path: Path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "cli.py"),
            "inspect",
            str(CYLINDER_SPEC),
            "--mode",
            "zeta=force",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 2 and "zeta" in proc.stderr and "valid:" in proc.stderr
