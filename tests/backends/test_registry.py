"""The backend registry: one line per backend, each a Backend the CLI and the runtime use alike."""

from __future__ import annotations

from pathlib import Path

import pytest

import itasc_spec
from itasc_spec.backends.base import Backend
from itasc_spec.backends.registry import BACKENDS, backend
from itasc_spec.manifest import read_manifest
from runtime.backends import _is_built, build_dir
from tests.conftest import CYLINDER_SPEC


def test_every_registered_backend_is_one() -> None:
    for name in BACKENDS:
        b = backend(name)
        assert isinstance(b, Backend) and b.name == name
    with pytest.raises(KeyError, match="backends: casadi"):
        backend("nope")


def test_c_float_writes_a_c_folder_the_runtime_reuses(tmp_path: Path) -> None:
    """c-float is the C target with float reals: its folder is a C controller (one loader reads
    either precision), and the runtime's cache recognises it instead of emitting again."""
    model = itasc_spec.load(CYLINDER_SPEC)
    b = backend("c-float")
    assert not b.target and b.manifest_target == "c"
    folder = build_dir(model, tmp_path, "c-float")
    b.emit(model, folder, build_library=False)
    data = read_manifest(folder, "c", spec=model)
    assert data.sections["c"]["precision"] == "float"
    assert _is_built(folder, model, b.manifest_target)
