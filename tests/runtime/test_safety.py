"""Runtime safety (issue 6, part 5): free-space force control, contact over w, and the paper's
section V on a mis-estimated environment compliance."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from runtime import safety

BACKEND = "c" if shutil.which("gcc") else "casadi"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("safety_build")


def _check(study: safety.Study) -> None:
    assert study.figures
    for f in study.figures:
        assert f.passed, f


def test_free_space_force_control_is_a_bounded_damper(workdir: Path) -> None:
    study = safety.free_space_force(BACKEND, workdir)
    _check(study)
    vel = study.figures[0]
    assert vel.measured < 0 and vel.predicted is not None  # τ_d < 0 drives it down, steadily


def test_contact_with_the_rigid_table_is_stable_over_w(workdir: Path) -> None:
    study = safety.contact_over_weights(BACKEND, workdir)
    assert len(study.figures) == len(safety.WEIGHTS)
    _check(study)


def test_compliance_misestimation_changes_the_time_constant_as_section_v_says(
    workdir: Path,
) -> None:
    study = safety.compliance_misestimation(BACKEND, workdir)
    _check(study)
    taus = [f.measured for f in study.figures if f.name.startswith("compliance ×")]
    nominal = taus[safety.COMPLIANCE_FACTORS.index(1.0)]
    assert taus[0] > 1.5 * nominal  # under-estimated ×0.1: slower
    assert taus[-1] < 0.5 * nominal  # over-estimated ×10: faster
