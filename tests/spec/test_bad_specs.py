"""The corpus of malformed specs in tests/bad_specs/: each gets its one clear located line.

Every file starts with ``# expect: KEY: MESSAGE FRAGMENT`` and may give ``# expect-line: N``;
the loader must raise :class:`SpecError` with exactly that key, a message containing the
fragment and, if given, that line. A sample also goes through ``cli.py compile``: exit 2, one
line on stderr, no traceback, nothing written.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.errors import SpecError
from tests.conftest import ROOT, TESTS

BAD = TESTS / "bad_specs"
FILES = sorted(BAD.glob("*.yaml"))
_EXPECT = re.compile(r"\A# expect: (?P<key>\S+): (?P<fragment>.+)$", re.M)
_LINE = re.compile(r"^# expect-line: (?P<line>\d+)$", re.M)


def expectation(path: Path) -> tuple[str, str, int | None]:
    text = path.read_text(encoding="utf-8")
    m = _EXPECT.match(text)
    assert m, f"{path.name}: the first line must be '# expect: KEY: MESSAGE'"
    line = _LINE.search(text)
    return m["key"], m["fragment"].strip(), int(line["line"]) if line else None


def test_the_corpus_is_large_and_every_file_says_what_it_expects() -> None:
    assert len(FILES) >= 40
    for f in FILES:
        expectation(f)


@pytest.mark.parametrize("path", FILES, ids=[f.stem for f in FILES])
def test_bad_spec_gets_its_message(path: Path, tmp_path: Path) -> None:
    key, fragment, line = expectation(path)
    copy = tmp_path / path.name  # loaded from elsewhere: messages name the file as given
    shutil.copyfile(path, copy)
    with pytest.raises(SpecError) as info:
        itasc_spec.load(copy)
    err = info.value
    text = err.one_line()
    assert "\n" not in text and text.startswith(f"{copy}"), text
    assert err.key == key, text
    assert fragment in err.message, text
    if line is not None:
        assert err.where.line == line, text
        assert text.startswith(f"{copy}:{line}:"), text


# one of each kind of mistake; every subprocess costs about a second
CLI_SAMPLE = [
    "yaml_tab_indent",
    "empty_file",
    "spec_is_list",
    "unknown_link",
    "vkc_seven",
    "nan_pose",
    "impedance_w1",
    "indefinite_compliance",
    "output_of_other_task",
    "yaml_recursive_alias",
]


@pytest.mark.parametrize("stem", CLI_SAMPLE)
def test_cli_compile_of_a_bad_spec(stem: str, tmp_path: Path) -> None:
    spec = tmp_path / f"{stem}.yaml"
    shutil.copyfile(BAD / f"{stem}.yaml", spec)
    key, fragment, line = expectation(spec)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "compile", str(spec), "--out", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"error: {spec}:"), lines[0]
    assert f": {key}: " in lines[0] and fragment in lines[0], lines[0]
    if line is not None:
        assert lines[0].startswith(f"error: {spec}:{line}:"), lines[0]
    assert proc.stdout == ""
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [spec.name]  # no staging folder left
