"""The corpus of malformed scenarios in tests/bad_scenarios/: each gets its one located line.

Every file starts with ``# expect: KEY: MESSAGE FRAGMENT`` and ``# expect-line: N [FILE]`` (the
line of the scenario, or of the CSV named FILE, where the mistake is); ``# run-with: SPEC`` runs
it on another spec than its own. Everything a run checks before it starts (the scenario's
syntax, its times and windows, its CSVs, its names against the spec, its surfaces against the
plant) must raise :class:`SpecError` with exactly that key, a message containing the fragment,
at that line. A sample goes through ``cli.py simulate``: exit 2, one line on stderr, no
traceback, nothing written.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from itasc_spec.errors import SpecError
from runtime.api import make_plant_for, prepare
from tests.conftest import ROOT, TESTS

BAD = TESTS / "bad_scenarios"
FILES = sorted(BAD.glob("*.yaml"))
_EXPECT = re.compile(r"\A# expect: (?P<key>.+?): (?P<fragment>.+)$", re.M)
_LINE = re.compile(r"^# expect-line: (?P<line>\d+)(?: (?P<file>\S+))?$", re.M)
_SPEC = re.compile(r"^# run-with: (?P<spec>\S+)$", re.M)


def expectation(path: Path) -> tuple[str, str, int, str, Path | None]:
    text = path.read_text(encoding="utf-8")
    m, line = _EXPECT.match(text), _LINE.search(text)
    assert m and line, f"{path.name}: '# expect: KEY: MESSAGE' and '# expect-line: N' first"
    spec = _SPEC.search(text)
    return (
        m["key"],
        m["fragment"].strip(),
        int(line["line"]),
        line["file"] or path.name,
        None if spec is None else path.parent / spec["spec"],
    )


def test_the_corpus_is_large_and_every_file_says_what_it_expects() -> None:
    assert len(FILES) >= 40
    for f in FILES:
        expectation(f)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_bad_scenario_gets_its_located_line(path: Path) -> None:
    key, fragment, line, file, spec = expectation(path)
    with pytest.raises(SpecError) as info:
        model, sc = prepare(spec, path)
        make_plant_for(model, sc)
    err = info.value
    text = err.one_line()
    assert "\n" not in text, text
    assert err.key == key, text
    assert fragment in err.message, text
    assert Path(err.where.file).name == file and err.where.line == line, text
    assert text.startswith(f"{err.where.file}:{line}:"), text


CLI_SAMPLE = ["unknown_output", "csv_missing_column", "other_spec", "surface_unknown_shape"]


@pytest.mark.parametrize("stem", CLI_SAMPLE)
def test_cli_simulate_of_a_bad_scenario(stem: str, tmp_path: Path) -> None:
    path = BAD / f"{stem}.yaml"
    key, fragment, line, file, spec = expectation(path)
    out = tmp_path / "out"
    argv = [sys.executable, str(ROOT / "cli.py"), "simulate"]
    argv += [] if spec is None else [str(spec)]
    argv += ["--scenario", str(path), "--backend", "casadi", "--out", str(out)]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert lines[0].startswith("error: ") and f"{file}:{line}:" in lines[0], lines[0]
    assert f" {key}: " in lines[0] and fragment in lines[0], lines[0]
    assert not out.exists()  # nothing written
