"""Every independent error of a spec in one run: each its own located line, in file order, with
a cap; an error that makes later checks meaningless stops only those checks."""

from __future__ import annotations

from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.errors import MAX_REPORTED, SpecError, SpecErrors
from tests.conftest import CYLINDER_SPEC, run_cli

GOOD = CYLINDER_SPEC.read_text(encoding="utf-8")


def _mutate(text: str, *pairs: tuple[str, str]) -> str:
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    return text


def _errors(tmp_path: Path, text: str) -> tuple[Path, list[SpecError]]:
    path = tmp_path / "bad.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        itasc_spec.load(path)
    err = info.value
    return path, list(err.errors) if isinstance(err, SpecErrors) else [err]


def _line(text: str, needle: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


# eight independent mistakes, the first of which (nominal_q) used to hide the rest
SIX_AND_MORE = _mutate(
    GOOD,
    ("nominal_q: [0.0, 0.42, 0.0, -1.27,", "nominal_q: [0.0, 0.42, 0.0, -3.27,"),
    ("  base: {xyz: [0, 0, 0], rpy: [0, 0, 0]}", "  base: {xyz: [0, 0, 0], rpy: [0, 0]}"),
    ("    pose: {xyz: [-1, 0, 0.5]", "    pose: {xyz: [-1, .nan, 0.5]"),
    ("{type: rot_x, coord: alpha}", "{type: rot_w, coord: alpha}"),
    ("{coord: theta, mode: impedance, weight: 0.8}", "{coord: theta, mode: impedance, weight: 8}"),
    ("{coord: r, mode: position}", "{coord: r, mode: positon}"),
    ("  damping: 0.01 ", "  damping: -0.01 "),
    ("  period: 0.001 ", "  period: 0 "),
)
WANT = [  # (key, fragment, line marker) in file order
    ("robot.base.rpy", "expected 3 numbers", "  base:"),
    ("robot.nominal_q[3]", "outside the limits of lwr_joint_4", "nominal_q:"),
    ("objects[0].pose.xyz[1]", "must be finite", "pose: {xyz: [-1, .nan"),
    ("tasks[0].vkc[3].type", "unknown primitive 'rot_w'", "rot_w"),
    ("tasks[0].outputs[1].weight", "outside [0, 1]", "weight: 8"),
    ("tasks[0].outputs[2].mode", "unknown mode 'positon'", "positon"),
    ("solver.damping", "must be >= 0", "damping: -0.01"),
    ("control.period", "must be > 0", "period: 0 "),
]


def test_independent_errors_are_all_reported_in_file_order(tmp_path: Path) -> None:
    path, errors = _errors(tmp_path, SIX_AND_MORE)
    assert [e.key for e in errors] == [k for k, _, _ in WANT], [e.one_line() for e in errors]
    for err, (_, fragment, marker) in zip(errors, WANT, strict=True):
        assert fragment in err.message, err.one_line()
        assert err.where.file == str(path) and err.where.line == _line(SIX_AND_MORE, marker)
    lines = [err.one_line() for err in errors]
    assert all("\n" not in ln and "; valid: " in ln for ln in lines)


def test_the_cli_prints_one_located_line_per_error_and_exits_2(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(SIX_AND_MORE, encoding="utf-8")
    out = tmp_path / "out"
    proc = run_cli("compile", str(path), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == len(WANT)
    for line, (key, fragment, marker) in zip(lines, WANT, strict=True):
        assert line.startswith(f"error: {path}:{_line(SIX_AND_MORE, marker)}:"), line
        assert f": {key}: " in line and fragment in line, line
    assert not out.exists()


def test_more_errors_than_the_cap_are_counted(tmp_path: Path) -> None:
    many = MAX_REPORTED + 5
    text = GOOD + "".join(f"typo_{i}: 1\n" for i in range(many))
    path, errors = _errors(tmp_path, text)
    assert len(errors) == many and all(e.message == "unknown key" for e in errors)
    with pytest.raises(SpecErrors) as info:
        itasc_spec.load(path)
    lines = info.value.lines()
    assert len(lines) == MAX_REPORTED + 1
    assert lines[-1] == (
        f"{path}: 5 more error(s) not shown (at most {MAX_REPORTED} are reported per run); "
        "fix these and run again"
    )
    proc = run_cli("check", str(path))
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == MAX_REPORTED + 1


# --- an error stops only the checks that depend on it -------------------------------------------

DEPENDENT = [
    # (id, mutation, the only error's key): no second error from what depends on it
    (
        "unknown robot: no complaints about joints, o2, joint_stiffness or joint_weights",
        ("urdf: lwr", "urdf: kuka_kr16"),
        "robot.urdf",
    ),
    (
        "misspelled key: not also 'missing'",
        ("  tip: lwr_link_ee", "  tipp: lwr_link_ee"),
        "robot.tipp",
    ),
    (
        "misspelled weight: not also 'impedance needs a weight'",
        ("{coord: h, mode: impedance, weight: 0.8}", "{coord: h, mode: impedance, wieght: 0.8}"),
        "tasks[0].outputs[0].wieght",
    ),
    (
        "a wrong primitive: its coordinate's outputs and warm start are not checked against it",
        ("{type: trans_y, coord: r}", "{type: trans_w, coord: r}"),
        "tasks[0].vkc[2].type",
    ),
    (
        "an object's bad name: a task's o1 naming it is not a second error",
        ("  - name: cylinder\n", "  - name: 9cylinder\n"),
        "objects[0].name",
    ),
    (
        "an unknown tip: no complaint about o2",
        ("tip: lwr_link_ee", "tip: lwr_link_99"),
        "robot.tip",
    ),
]


@pytest.mark.parametrize(
    ("mutation", "key"), [c[1:] for c in DEPENDENT], ids=[c[0].split(":")[0] for c in DEPENDENT]
)
def test_an_error_stops_only_what_depends_on_it(
    tmp_path: Path, mutation: tuple[str, str], key: str
) -> None:
    text = _mutate(GOOD, mutation)
    text = _mutate(text, ("joint_weights: 1\n", "joint_weights: [1, 1, 1, 1, 1, 1, 1]\n"))
    _, errors = _errors(tmp_path, text)
    assert [e.key for e in errors] == [key], [e.one_line() for e in errors]


def test_independent_errors_next_to_a_wrong_robot_are_still_found(tmp_path: Path) -> None:
    text = _mutate(
        GOOD,
        ("urdf: lwr", "urdf: kuka_kr16"),
        ("{coord: r, mode: position}", "{coord: rho, mode: position}"),
        ("  kp: 5.0 ", "  kp: -5.0 "),
    )
    _, errors = _errors(tmp_path, text)
    assert [e.key for e in errors] == ["robot.urdf", "tasks[0].outputs[2].coord", "control.kp"]
