"""A structurally singular VKC stops every start-up closure with the located error that
``check`` reports (``vkc-structural``), not a "does not close at nominal_q" that blames the
warm start: ``Model.closed_chi``, ``default_inputs``, the start-up Function (so every backend's
emit), ``inspect`` and ``simulate``."""

from __future__ import annotations

from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.backends import c
from itasc_spec.diagnostics import check_model
from tests.conftest import CYLINDER_SPEC, TESTS, run_cli

SINGULAR = sorted((TESTS / "implausible_specs").glob("vkc_*.yaml"))


def _check_error(path: Path) -> str:
    report = check_model(itasc_spec.load(path))
    (finding,) = [f for f in report.errors if f.code == "vkc-structural"]
    return finding.one_line()


@pytest.mark.parametrize("path", SINGULAR, ids=lambda p: p.stem)
def test_the_model_raises_the_check_error(path: Path, tmp_path: Path) -> None:
    want = _check_error(path)
    assert "singular for every χ" in want
    model = itasc_spec.load(path)
    q = model.spec.robot.nominal_q
    for call in (
        lambda: model.closed_chi(q),
        lambda: model.default_inputs(),
        lambda: model.close_at_startup(q),
        model.startup_function,
        model.require_regular_vkc,
    ):
        with pytest.raises(itasc_spec.SpecError) as info:
            call()
        assert info.value.one_line() == want
    out = tmp_path / "build"
    with pytest.raises(itasc_spec.SpecError) as info:
        c.emit(model, out)
    assert info.value.one_line() == want
    assert not out.exists()  # nothing half-written


def test_inspect_and_simulate_print_it(tmp_path: Path) -> None:
    # the paper's cylinder with rot_z beta for rot_y beta: rotations about two axes only
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    old = "{type: rot_y, coord: beta}"
    assert text.count(old) == 1
    path = tmp_path / "cylinder_lwr.yaml"
    path.write_text(text.replace(old, "{type: rot_z, coord: beta}"), encoding="utf-8")
    want = f"error: {_check_error(path)}"
    assert "tasks[0].vkc[5]" in want
    res = run_cli("inspect", str(path))
    assert (res.returncode, res.stdout, res.stderr.splitlines()) == (2, "", [want])
    out = tmp_path / "run"
    res = run_cli("simulate", str(path), "--experiment", "1", "--out", str(out))
    assert (res.returncode, res.stderr.splitlines()) == (2, [want])
    assert not out.exists()


def test_a_regular_vkc_has_no_defect() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    assert model.vkc_defects == ()
    model.require_regular_vkc()
