"""The README's Python blocks run as written, with every warning an error (no CasADi
FutureWarning, no NumPy deprecation), and do what their comments say: the compiler's (issue 10
§5), a position output moved by 1 cm closes its error by (1 − kp·period) per step; the
runtime's (issue 13 §5), the Panda press scenario meets every bound and its plots are drawn."""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from pathlib import Path

import pytest

from tests.conftest import ROOT


def _blocks() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"^```python\n(.*?)^```$", text, re.S | re.M)


def test_the_readme_python_block_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    block, _ = _blocks()
    monkeypatch.chdir(ROOT)  # it names specs/ relative to the repository, as a user runs it
    scope: dict[str, object] = {"__name__": "__readme__"}
    printed = io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(printed):
        warnings.simplefilter("error")
        exec(compile(block, "README.md", "exec"), scope)
    lines = printed.getvalue().splitlines()
    assert lines[2] == "2 cyl.r position m N", lines
    out, y_d, model = scope["out"], scope["y_d"], scope["model"]
    kp, period = 5.0, 0.001
    short = float(y_d[2] - out["y"][2])  # type: ignore[index]
    assert abs(short - 0.01 * (1 - kp * period) ** 100) < 2e-4, short
    assert lines[-1] == f"r is {short:.4f} m short after 0.1 s"
    assert {type(v).__name__ for v in out.values()} == {"ndarray"}  # type: ignore[attr-defined]
    assert out["C_y"].shape == (model.m, model.m)  # type: ignore[attr-defined,index]


def test_the_readme_runtime_block_runs(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    _, block = _blocks()
    monkeypatch.chdir(ROOT)
    assert '"runs/panda_press"' in block
    block = block.replace('"runs/panda_press"', repr(str(tmp_path / "press")))
    scope: dict[str, object] = {"__name__": "__readme__"}
    printed = io.StringIO()
    with warnings.catch_warnings(), contextlib.redirect_stdout(printed):
        warnings.simplefilter("error")
        exec(compile(block, "README.md", "exec"), scope)
    lines = printed.getvalue().splitlines()
    log = scope["log"]
    assert log.passed and len(lines) == len(log.figures) + 1  # type: ignore[attr-defined]
    head, _, rest = lines[-1].partition("τ_z = ")
    tau = rest.split()[0]
    assert head == "8000 steps, " and abs(float(tau) + 10.0) < 0.5, lines[-1]  # 10 N pressed
    assert lines[-1].endswith("every bound met: True")
    for path in scope["pictures"]:  # type: ignore[attr-defined]
        assert path.stat().st_size > 0
