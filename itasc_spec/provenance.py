"""Which spec a built controller came from, and refusing one used with another.

Every build's ``manifest.json`` records ``spec_sha256``: the SHA-256 of the spec file's text,
of its robot's URDF file and of the ``--mode`` overrides it was compiled with; the C library
returns the same string from ``NAME_spec_sha256()`` and the FMU's modelDescription.xml carries
it. A controller built from an earlier version of a spec (a table pose edited since, a gain
changed, a joint limit of the URDF) would run that earlier spec; :func:`require_built_from`
refuses it with one line saying so and how to rebuild. The C loader
(``itasc_spec.backends.c.load(folder, spec=...)``), the CasADi loader and the runtime call it.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Union

from itasc_spec.errors import Location, SpecError

if TYPE_CHECKING:
    from itasc_spec.model import Model
    from itasc_spec.spec.schema import Spec

SpecLike = Union["Spec", "Model", str, Path]


class StaleBuild(SpecError):
    """A built controller used with a spec it was not built from."""


def _spec(spec: SpecLike) -> Spec:
    from itasc_spec.model import Model
    from itasc_spec.spec import load_spec

    if isinstance(spec, Model):
        return spec.spec
    if isinstance(spec, str | Path):
        return load_spec(spec)
    return spec


def require_built_from(manifest: Path, built_sha256: str, spec: SpecLike) -> None:
    """Raise :class:`StaleBuild` unless the build whose manifest is ``manifest`` (recording
    ``built_sha256``) was built from ``spec`` (a Spec, a Model, or a spec file, read without
    mode overrides)."""
    s = _spec(spec)
    if built_sha256 == s.sha256:
        return
    raise StaleBuild(
        Location(str(manifest)),
        "spec_sha256",
        f"this controller was built from a spec with sha256 {built_sha256[:12]}…, not from "
        f"{s.source} as it is now (sha256 {s.sha256[:12]}…): it would run the spec as it was "
        "when it was built",
        f"rebuild it: python cli.py compile {s.source} --target TARGET --out {manifest.parent} "
        "(with the same --mode options)",
    )
