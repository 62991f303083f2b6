"""Write ``NAME.casadi`` (the serialised step Function) and ``manifest.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import casadi as ca

from itasc_spec.backends.staging import staged_dir
from itasc_spec.manifest import manifest
from itasc_spec.model import Model
from itasc_spec.provenance import SpecLike, require_built_from


def write_manifest(model: Model, folder: Path, extra: dict[str, Any] | None = None) -> Path:
    data = manifest(model)
    data.update(extra or {})
    path = folder / "manifest.json"
    path.write_text(json.dumps(data, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
    return path


def emit(model: Model, out: Path) -> list[Path]:
    """Emit into ``out`` (replaced atomically); returns the files written."""
    name = model.spec.name
    with staged_dir(out) as tmp:
        model.step_function().save(str(tmp / f"{name}.casadi"))
        write_manifest(model, tmp, {"target": "casadi", "function_file": f"{name}.casadi"})
    return [out / f"{name}.casadi", out / "manifest.json"]


def load(folder: str | Path, spec: SpecLike | None = None) -> tuple[ca.Function, dict[str, Any]]:
    """The step Function and the manifest of a folder written by :func:`emit`; with ``spec``,
    a :class:`~itasc_spec.provenance.StaleBuild` if it was built from another version of it."""
    folder = Path(folder)
    data = json.loads((folder / "manifest.json").read_text(encoding="utf-8"))
    if spec is not None:
        require_built_from(folder / "manifest.json", data["spec_sha256"], spec)
    return ca.Function.load(str(folder / data["function_file"])), data
