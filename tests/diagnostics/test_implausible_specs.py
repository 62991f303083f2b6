"""The corpus of plausible-but-wrong specs in tests/implausible_specs/: each loads, and `check`
draws exactly the plausibility findings its header names.

Each file starts with one or more ``# expect: SEVERITY KEY @LINE: FRAGMENT``: a finding of that
severity at that key and line whose message contains the fragment. No other plausibility
finding may fire (a spec tests one mistake, and the thresholds do not misfire on the rest of
it). A sample goes through ``cli.py compile``: a warning is one located line on stderr and the
build is written; with ``--strict`` it is an error, exit 2, nothing written.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.diagnostics import Finding, check_model
from itasc_spec.diagnostics.plausibility import check_plausibility
from tests.conftest import TESTS, run_cli

CORPUS = TESTS / "implausible_specs"
FILES = sorted(CORPUS.glob("*.yaml"))
_EXPECT = re.compile(
    r"^# expect: (?P<severity>error|warning) (?P<key>\S+) @(?P<line>\d+): (?P<fragment>.+)$", re.M
)
PLAUSIBILITY = {
    "vkc-structural",
    "angle-degrees",
    "length-reach",
    "compliance-soft",
    "kp-period",
    "period-range",
}


def expectations(path: Path) -> list[tuple[str, str, int, str]]:
    found = [
        (m["severity"], m["key"], int(m["line"]), m["fragment"].strip())
        for m in _EXPECT.finditer(path.read_text(encoding="utf-8"))
    ]
    assert found, f"{path.name}: no '# expect: SEVERITY KEY @LINE: FRAGMENT' line"
    return found


def _matches(f: Finding, severity: str, key: str, line: int, fragment: str) -> bool:
    return f.severity == severity and f.key == key and f.loc.line == line and fragment in f.message


def test_the_corpus_has_at_least_twenty_specs_and_covers_every_check() -> None:
    assert len(FILES) >= 20
    codes = set()
    for path in FILES:
        spec = itasc_spec.load_spec(path)
        codes.update(f.code for f in check_plausibility(spec))
    assert codes == PLAUSIBILITY


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_implausible_spec_draws_its_finding(path: Path) -> None:
    spec = itasc_spec.load_spec(path)  # it is valid: only implausible
    found = check_plausibility(spec)
    for severity, key, line, fragment in expectations(path):
        hits = [f for f in found if _matches(f, severity, key, line, fragment)]
        assert hits, (f"{severity} {key} @{line}: {fragment}", [f.one_line() for f in found])
    assert len(found) == len(expectations(path)), [f.one_line() for f in found]
    for f in found:
        text = f.one_line()
        assert "\n" not in text and text.startswith(f"{path}:{f.loc.line}:{f.loc.col}: {f.key}: ")
        assert "; valid: " in text  # says what would be plausible
    report = check_model(itasc_spec.Model(spec))  # check reports them, whatever else it finds
    assert all(f in report.findings for f in found)


def test_the_structural_vkc_is_not_blamed_on_the_configuration() -> None:
    """trans_x twice used to read 'J_f singular at yaw = …, warm_start away from yaw'."""
    report = check_model(itasc_spec.load(CORPUS / "vkc_trans_x_twice.yaml"))
    assert [f.code for f in report.errors] == ["vkc-structural"]
    assert not [f for f in report.findings if f.code in ("jf-singular", "closure", "warm-start")]


# one warning, one error, one of two findings at one key; every subprocess costs about a second
CLI_SAMPLE = ["compliance_angular_soft", "tool_rpy_degrees", "kp_rings"]


@pytest.mark.parametrize("stem", CLI_SAMPLE)
def test_compile_prints_the_warning_and_strict_makes_it_fatal(stem: str, tmp_path: Path) -> None:
    path = CORPUS / f"{stem}.yaml"
    ((severity, key, line, fragment),) = expectations(path)
    assert severity == "warning"
    out = tmp_path / "out"
    proc = run_cli("compile", str(path), "--out", str(out), cwd=tmp_path)
    wanted = [ln for ln in proc.stderr.splitlines() if f": {key}: " in ln]
    assert len(wanted) == 1, proc.stderr
    assert wanted[0].startswith(f"warning: {path}:{line}:") and fragment in wanted[0]
    if proc.returncode == 0:
        assert out.is_dir()
    strict = tmp_path / "strict"
    proc = run_cli("compile", str(path), "--out", str(strict), "--strict", cwd=tmp_path)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stdout == ""
    assert any(
        ln.startswith(f"error: {path}:{line}:") and f": {key}: " in ln
        for ln in proc.stderr.splitlines()
    ), proc.stderr
    assert not strict.exists()


def test_a_unit_slip_beyond_the_controllers_range_is_named(tmp_path: Path) -> None:
    """Beyond the controller's range (itasc_spec.ranges) the loader refuses a value; where that
    is a unit slip, its one line says which: a stiffness for a compliance, Hz for a period."""
    text = (TESTS / "bad_specs" / "compliance_stiffness.yaml").read_text(encoding="utf-8")
    path = tmp_path / "spec.yaml"
    path.write_text(text.replace("control: {period: 0.001", "control: {period: 500"), "utf-8")
    proc = run_cli("check", str(path))
    assert proc.returncode == 2 and proc.stdout == "" and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 2, lines  # both in one run, in file order
    stiffness = ": objects[0].compliance[2]: a compliance of 10000 m/N looks like a stiffness"
    assert stiffness in lines[0]
    assert "is a compliance of 0.0001 m/N" in lines[0]
    assert ": control.period: a period of 500 s looks like a rate in Hz" in lines[1]
