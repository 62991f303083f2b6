"""A built controller used with a spec it was not built from is refused (issue 10 §5): an
edited table pose must not run with the old build. The C and CasADi loaders compare the
manifest's spec_sha256 with the spec they are given; the runtime rebuilds a stale cache entry
and refuses to run a build of another spec."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.backends import c as cbackend
from itasc_spec.backends import casadi as casadi_backend
from itasc_spec.provenance import StaleBuild
from runtime.backends import build_dir, make_controller
from tests.conftest import CYLINDER_SPEC

POSE = "pose: {xyz: [-1, 0, 0.5], rpy: [0, 0, 0]}"


@pytest.fixture(scope="module")
def built(tmp_path_factory):  # type: ignore[no-untyped-def]
    tmp = tmp_path_factory.mktemp("stale")
    spec = tmp / "cylinder_lwr.yaml"
    shutil.copyfile(CYLINDER_SPEC, spec)
    model = itasc_spec.load(spec)
    cbackend.emit(model, tmp / "c")
    casadi_backend.emit(model, tmp / "casadi")
    return tmp, spec, model


def _edit(spec: Path) -> None:
    text = spec.read_text(encoding="utf-8")
    assert text.count(POSE) == 1
    spec.write_text(text.replace(POSE, "pose: {xyz: [-1, 0.05, 0.5], rpy: [0, 0, 0]}"), "utf-8")


def test_the_loaders_refuse_a_build_of_an_earlier_spec(built) -> None:  # type: ignore[no-untyped-def]
    tmp, spec, model = built
    original = spec.read_text(encoding="utf-8")
    assert cbackend.load(tmp / "c", spec=spec).spec_sha256 == model.spec.sha256
    casadi_backend.load(tmp / "casadi", spec=model)
    try:
        _edit(spec)  # the table moved by 5 cm after the build
        for load, folder in ((cbackend.load, "c"), (casadi_backend.load, "casadi")):
            with pytest.raises(StaleBuild) as info:
                load(tmp / folder, spec=spec)
            line = info.value.one_line()
            assert line.startswith(f"{tmp / folder / 'manifest.json'}: spec_sha256: "), line
            assert f"built from a spec with sha256 {model.spec.sha256[:12]}" in line
            assert f"not from {spec} as it is now" in line and "rebuild it" in line
        # the Model loaded before the edit is what the build was made from: accepted
        cbackend.load(tmp / "c", spec=model)
    finally:
        spec.write_text(original, encoding="utf-8")


def test_the_runtime_rebuilds_a_stale_cache_entry(built, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    tmp, _, model = built
    work = tmp_path / "cache"
    folder = build_dir(model, work, "c")
    folder.parent.mkdir(parents=True)
    shutil.copytree(tmp / "c", folder)
    manifest = folder / "manifest.json"
    data = json.loads(manifest.read_text(encoding="utf-8"))
    data["spec_sha256"] = "0" * 64  # a build of some other spec in the spec's cache folder
    manifest.write_text(json.dumps(data), encoding="utf-8")
    controller = make_controller(model, "c", work)
    assert controller.lib.spec_sha256 == model.spec.sha256  # rebuilt, not run stale
    assert json.loads(manifest.read_text(encoding="utf-8"))["spec_sha256"] == model.spec.sha256


def test_an_edited_urdf_is_a_stale_build(tmp_path: Path) -> None:
    """The hash covers the robot's URDF: a joint limit edited after the build is refused."""
    urdf = tmp_path / "lwr.urdf"
    shutil.copyfile(Path(itasc_spec.__file__).parent / "robots" / "lwr.urdf", urdf)
    spec = tmp_path / "cylinder_lwr.yaml"
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    assert text.count("urdf: lwr\n") == 1
    spec.write_text(text.replace("urdf: lwr\n", "urdf: lwr.urdf\n"), encoding="utf-8")
    model = itasc_spec.load(spec)
    casadi_backend.emit(model, tmp_path / "casadi")
    casadi_backend.load(tmp_path / "casadi", spec=spec)  # as built: accepted
    limits = urdf.read_text(encoding="utf-8")
    assert 'upper="2.96' in limits
    urdf.write_text(limits.replace('upper="2.96', 'upper="2.5', 1), encoding="utf-8")
    with pytest.raises(StaleBuild, match="spec_sha256"):
        casadi_backend.load(tmp_path / "casadi", spec=spec)
