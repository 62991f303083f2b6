"""The README's Python block runs as written (issue 10 §5), with every warning an error (no
CasADi FutureWarning, no NumPy deprecation), and does what its comment says: a position output
moved by 1 cm closes its error by (1 − kp·period) per step."""

from __future__ import annotations

import contextlib
import io
import re
import warnings

import pytest

from tests.conftest import ROOT


def _blocks() -> list[str]:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"^```python\n(.*?)^```$", text, re.S | re.M)


def test_the_readme_python_block_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    (block,) = _blocks()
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
