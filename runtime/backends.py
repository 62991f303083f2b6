"""``--backend`` name → a :class:`~itasc_spec.backends.base.Controller` for a model, built once
per spec and generator into a cache folder."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from itasc_spec.backends.base import Controller
from itasc_spec.backends.registry import BACKENDS, backend
from itasc_spec.errors import ControllerError
from itasc_spec.manifest import read_manifest
from itasc_spec.model import Model

__all__ = ["BACKENDS", "build_dir", "generator_digest", "make_controller"]


@functools.cache
def generator_digest() -> str:
    """A hash of the code generator itself (the model and backend sources and templates), so
    that a changed generator never reuses a stale cached build."""
    import itasc_spec

    package = Path(itasc_spec.__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*")):
        if path.is_file() and path.suffix in {".py", ".j2", ".urdf"}:
            digest.update(str(path.relative_to(package)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def build_dir(model: Model, root: Path, backend: str) -> Path:
    """Where a backend's build of ``model`` is cached: one folder per spec and generator."""
    key = hashlib.sha256((model.spec.sha256 + generator_digest()).encode()).hexdigest()
    return root / f"{model.spec.name}-{backend}-{key[:12]}"


def _is_built(folder: Path, model: Model, target: str) -> bool:
    try:
        data = read_manifest(folder, target)
    except ControllerError:
        return False
    return data.spec_sha256 == model.spec.sha256


def make_controller(model: Model, name: str, workdir: Path) -> Controller:
    """The controller of ``model`` built by the backend ``name``, with the spec's parameters;
    generated files are cached in ``workdir`` by spec hash, so repeated runs compile once. A build
    whose manifest names another spec than ``model``'s is refused
    (:class:`~itasc_spec.provenance.StaleBuild`), never run."""
    b = backend(name)
    folder = build_dir(model, workdir, name)
    if not _is_built(folder, model, b.manifest_target):
        b.emit(model, folder)
    return b.open(folder, model.default_parameters(), spec=model)  # refuses a stale build
