"""The spec's ``objects``: named frames in the world, each with its compliance (eq. 15)."""

from __future__ import annotations

import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.ranges import parameter_range
from itasc_spec.spec.collect import Errors
from itasc_spec.spec.names import IDENT_VALID, identifier
from itasc_spec.spec.reader import Mapping, as_list, as_pose, as_vector, check_range
from itasc_spec.spec.schema import ObjectSpec, Pose
from itasc_spec.spec.yaml_source import Node

COMPLIANCE_VALID = (
    "6 non-negative diagonal values or a symmetric positive semi-definite 6×6 matrix "
    "[m/N, rad/(N·m)]"
)
RIGID = tuple((0.0,) * 6 for _ in range(6))
STIFFNESS_LIKE = 100.0  # a "compliance" from here on is a stiffness written for its inverse


def compliance(node: Node, key: str, errors: Errors) -> tuple[tuple[float, ...], ...]:
    """6 diagonal values or a 6×6 matrix; every negative diagonal value is its own error."""
    valid = COMPLIANCE_VALID
    items = as_list(node, key, valid)
    if len(items) == 6 and all(not isinstance(i.value, list) for i in items):
        diag = as_vector(node, key, 6, valid)
        for i, v in enumerate(diag):
            if v < 0:
                errors.add(SpecError(items[i].loc, f"{key}[{i}]", f"must be >= 0, got {v}", valid))
        if min(diag) >= 0:  # a negative value is its own error above
            _in_range(
                diag, [items[i].loc for i in range(6)], [f"{key}[{i}]" for i in range(6)], errors
            )
        return tuple(tuple(diag[i] if i == j else 0.0 for j in range(6)) for i in range(6))
    if len(items) != 6:
        raise SpecError(node.loc, key, f"expected 6 rows or values, got {len(items)}", valid)
    rows = tuple(as_vector(row, f"{key}[{i}]", 6, valid) for i, row in enumerate(items))
    mat = np.array(rows)
    scale = max(1.0, float(np.abs(mat).max()))
    if not np.allclose(mat, mat.T, rtol=0.0, atol=1e-12 * scale):
        raise SpecError(node.loc, key, "matrix is not symmetric", valid)
    if float(np.linalg.eigvalsh(mat).min()) < -1e-12 * scale:
        raise SpecError(node.loc, key, "matrix is indefinite (negative eigenvalue)", valid)
    diagonal = [rows[i][i] for i in range(6)]
    locs = [items[i].value[i].loc for i in range(6)]
    if _in_range(diagonal, locs, [f"{key}[{i}][{i}]" for i in range(6)], errors):
        check_range(node, key, [v for row in rows for v in row], "compliance", loc=node.loc)
    return rows


def _in_range(
    diagonal: list[float] | tuple[float, ...],
    locs: list[Location],
    keys: list[str],
    errors: Errors,
) -> bool:
    """Each diagonal entry within the controller's range (:mod:`itasc_spec.ranges`, at most 1
    m/N or rad/(N·m)); one above it is a stiffness written where its inverse belongs, and says
    so. False if any is out of range."""
    rng = parameter_range("compliance")
    ok = True
    for i, (value, loc, key) in enumerate(zip(diagonal, locs, keys, strict=True)):
        if rng.accepts(value, 7 * i):
            continue
        ok = False
        unit, inverse = ("m/N", "N/m") if i < 3 else ("rad/(N·m)", "N·m/rad")
        if value >= STIFFNESS_LIKE:
            message = (
                f"a compliance of {value:g} {unit} looks like a stiffness: a stiffness of "
                f"{value:g} {inverse} is a compliance of {1 / value:.3g} {unit}"
            )
        else:
            message = (
                f"{value:g} {unit} is out of the controller's range: a compliance above "
                f"{rng.hi:g} {unit} is softer than a {1 / rng.hi:g} {inverse} spring"
            )
        errors.add(
            SpecError(
                loc,
                key,
                message,
                f"a compliance [{unit}] = 1/stiffness; the controller's range: {rng.text()}",
            )
        )
    return ok


def _pose(m: Mapping, key: str) -> Pose:
    return as_pose(m.require("pose", "{xyz: [x, y, z], rpy: [r, p, y]}"), f"{key}.pose")


def objects(node: Node | None, errors: Errors) -> tuple[tuple[ObjectSpec, ...], list[str], bool]:
    """The objects (with stand-ins where an error was recorded), the names written, and
    whether every object's name could be read (else a task's o1 may name the one that could
    not: not an error of its own)."""
    if node is None:
        return (), [], True
    out: list[ObjectSpec] = []
    names: list[str] = []
    all_named = True
    for i, item in enumerate(as_list(node, "objects", "a list of objects")):
        key = f"objects[{i}]"
        m = errors.attempt(
            Mapping, item, key, ("name", "pose", "compliance", "description"), errors
        )
        name = None if m is None else errors.attempt(_name, m, key, names)
        all_named = all_named and name is not None
        if m is None:
            continue
        pose = errors.attempt(_pose, m, key)
        comp: tuple[tuple[float, ...], ...] | None = RIGID
        if (comp_node := m.get("compliance")) is not None:
            comp = errors.attempt(compliance, comp_node, f"{key}.compliance", errors)
        if name is not None and pose is not None and comp is not None:
            out.append(ObjectSpec(name, pose, comp, item.loc))
    return tuple(out), names, all_named


def _name(m: Mapping, key: str, names: list[str]) -> str:
    node = m.require("name", IDENT_VALID)
    name = identifier(node, f"{key}.name")
    if name == "world" or name in names:
        raise SpecError(
            node.loc,
            f"{key}.name",
            f"duplicate object name '{name}'",
            "a unique name other than 'world'",
        )
    names.append(name)
    return name
