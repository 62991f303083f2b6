"""``--backend`` name → a :class:`~runtime.controllers.Controller` for a model."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

from itasc_spec.model import Model
from itasc_spec.provenance import require_built_from
from runtime.controllers import CasadiController, Controller

BACKENDS = ("casadi", "c", "c-float", "fmu")  # c-float: the C library built with float reals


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


def _is_built(folder: Path, model: Model) -> bool:
    manifest = folder / "manifest.json"
    if not manifest.is_file():
        return False
    return bool(
        json.loads(manifest.read_text(encoding="utf-8")).get("spec_sha256") == model.spec.sha256
    )


def make_controller(model: Model, backend: str, workdir: Path) -> Controller:
    """Build the controller of ``model`` with ``backend``; generated files are cached in
    ``workdir`` by spec hash, so repeated runs of one spec compile once. A build whose
    manifest names another spec than ``model``'s is refused
    (:class:`~itasc_spec.provenance.StaleBuild`), never run."""
    params = model.default_parameters()
    if backend == "casadi":
        return CasadiController(model.step_function(), params)
    if backend in ("c", "c-float"):
        from itasc_spec.backends import c

        precision = "float" if backend == "c-float" else "double"
        folder = build_dir(model, workdir, backend)
        if not _is_built(folder, model):
            c.emit(model, folder, c.CConfig(precision=precision))
        return c.load(folder, spec=model).controller(params)  # refuses a stale build
    if backend == "fmu":
        from itasc_spec.backends import fmu
        from itasc_spec.backends.fmu.controller import FmuController

        folder = build_dir(model, workdir, "fmu")
        if not _is_built(folder, model):
            fmu.emit(model, folder)
        manifest = folder / "manifest.json"
        built = json.loads(manifest.read_text(encoding="utf-8"))["spec_sha256"]
        require_built_from(manifest, built, model)  # refuses a stale build
        return FmuController(folder / f"{model.spec.name}.fmu", params)
    raise NotImplementedError(f"backend '{backend}' is not available yet")
