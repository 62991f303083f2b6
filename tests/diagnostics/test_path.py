"""``check`` and ``inspect`` along the configurations of a CSV (``--q-csv``, issue 10 §4): the
file's errors, one located line each; every finding once with the lines it occurs at; eqs.
27/28 as their range, equal to the least and most of the single-configuration values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.diagnostics import check_model
from itasc_spec.diagnostics.path import check_path, path_tables, read_q_csv
from itasc_spec.errors import SpecError
from tests.conftest import CYLINDER_SPEC, run_cli

NOMINAL = [0.0, 0.42, 0.0, -1.27, 0.0, 1.45, 0.0]
NAMES = [f"lwr_joint_{i}" for i in range(1, 8)]


def _sweep(k: int = 7) -> np.ndarray:
    """Joint 1 swept about nominal_q: the tool circles the base, its distance to the cylinder's
    axis and so the stiffness along θ change."""
    q = np.tile(NOMINAL, (k, 1))
    q[:, 0] = np.linspace(-0.3, 0.3, k)
    return q


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "path.csv"
    path.write_text(text, encoding="utf-8")
    return path


def _csv(q: np.ndarray, header: list[str] | None = None) -> str:
    lines = ["# a sweep of joint 1"]
    if header is not None:
        lines.append(", ".join(header))
    lines += [", ".join(repr(float(v)) for v in row) for row in q]
    return "\n".join(lines) + "\n"


def test_ranges_are_the_extremes_of_the_single_configurations(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    q = _sweep()
    path = read_q_csv(model, _write(tmp_path, _csv(q)))
    assert path.lines == tuple(range(2, 9))
    np.testing.assert_array_equal(path.q, q)
    tables = path_tables(model, path)
    singles = [check_model(model, qk).rows for qk in q]  # each from the warm start
    for i in range(model.m):
        along = [rows[i].stiffness for rows, _ in tables]
        alone = [rows[i].stiffness for rows in singles]
        np.testing.assert_allclose(along, alone, rtol=1e-9)
    theta = [rows[1].stiffness for rows, _ in tables]
    assert max(theta) > 1.5 * min(theta)  # the sweep really changes the stiffness
    res = run_cli("inspect", str(CYLINDER_SPEC), "--q-csv", str(tmp_path / "path.csv"))
    assert res.returncode == 0, res.stderr
    line = next(ln for ln in res.stdout.splitlines() if ln.strip().startswith("cyl.theta"))
    lo, hi = int(np.argmin(theta)), int(np.argmax(theta))
    assert f"{min(theta):.4g} N·m/rad (line {path.lines[lo]})" in line, line
    assert f"{max(theta):.4g} N·m/rad (line {path.lines[hi]})" in line, line


def test_a_header_orders_the_columns(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    q = _sweep(3)
    perm = [6, 0, 3, 1, 2, 5, 4]
    text = _csv(q[:, perm], [NAMES[j] for j in perm])
    path = read_q_csv(model, _write(tmp_path, text))
    np.testing.assert_array_equal(path.q, q)
    assert path.lines == (3, 4, 5)


def test_findings_are_reported_once_with_their_lines(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    q = _sweep(5)
    q[2] = 0.0  # the arm stretched out: singular
    path = read_q_csv(model, _write(tmp_path, _csv(q)))
    report = check_path(model, path)
    found = {(f.code, f.key): lines for f, lines in report.findings()}
    assert found[("robot-singular", "robot.nominal_q")] == [4]
    assert found[("self-motion", "robot")] == [2, 3, 4, 5, 6]
    assert report.failures()  # C_y singular along a force/impedance output at line 4
    res = run_cli("check", str(CYLINDER_SPEC), "--q-csv", str(tmp_path / "path.csv"))
    assert res.returncode == 2
    assert "(at 1 of 5 configurations: line 4 of" in res.stdout
    assert all("line 4 of" in ln for ln in res.stderr.splitlines()), res.stderr


@pytest.mark.parametrize(
    ("text", "where", "fragment"),
    [
        ("0, 0.42, 0, -1.27, 0, 1.45\n", ":1:1:", "6 values, expected 7"),
        ("0, 0.42, 0, -1.27, x, 1.45, 0\n", ":1:", "'x' is not a number"),
        ("0, 0.42, 0, -1.27, 0, 1.45, 0\n0, 0.42, 0, -2.5, 0, 1.45, 0\n", ":2:", "lwr_joint_4"),
        ("lwr_joint_1, lwr_joint_2, lwr_joint_9\n", ":1:1:", "'lwr_joint_9' in the header"),
        (", ".join(NAMES[:6]) + "\n", ":1:1:", "the header misses lwr_joint_7"),
        ("# nothing\n\n", ": --q-csv", "no configuration in the file"),
        ("0, 0.42, 0, -1.27, 0, nan, 0\n", ":1:", "is not finite"),
    ],
    ids=["count", "word", "limits", "header-unknown", "header-missing", "empty", "nan"],
)
def test_bad_csv(tmp_path: Path, text: str, where: str, fragment: str) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    path = _write(tmp_path, text)
    with pytest.raises(SpecError) as info:
        read_q_csv(model, path)
    line = info.value.one_line()
    assert line.startswith(f"{path}{where}") and fragment in line, line
    res = run_cli("check", str(CYLINDER_SPEC), "--q-csv", str(path))
    assert (res.returncode, res.stdout, res.stderr) == (2, "", f"error: {line}\n")


def test_a_missing_file(tmp_path: Path) -> None:
    res = run_cli("inspect", str(CYLINDER_SPEC), "--q-csv", str(tmp_path / "nope.csv"))
    assert res.returncode == 2 and res.stdout == ""
    assert res.stderr.startswith(f"error: {tmp_path / 'nope.csv'}: --q-csv: cannot read the file")
