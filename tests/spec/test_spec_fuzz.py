"""Property-based fuzzing of the loader: a mutated spec is accepted (and then builds) or it is
rejected with the project's own :class:`SpecError` in one line — never any other exception.

Mutations work on the parsed tree of the valid specs (drop a key, insert junk, change a type,
swap a list and a mapping, NaN / ±inf / huge numbers, random strings for names, duplicate or
drop list items) and on the YAML text (truncate it, splice in random characters or bytes).
Deterministic (``derandomize``), no example database; about 20 s in total.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from itasc_spec.diagnostics import check_model, format_report
from itasc_spec.errors import SpecError
from itasc_spec.model import Model
from itasc_spec.spec import load_spec
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC

BASES = {p.name: p.read_text(encoding="utf-8") for p in (CYLINDER_SPEC, TWO_TASK_SPEC)}
TREES = {name: yaml.safe_load(text) for name, text in BASES.items()}
SETTINGS = settings(
    max_examples=400,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

Path_ = tuple[Any, ...]  # keys and indices from the root


def _paths(tree: Any, prefix: Path_ = ()) -> Iterator[Path_]:
    yield prefix
    if isinstance(tree, dict):
        for k, v in tree.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(tree, list):
        for i, v in enumerate(tree):
            yield from _paths(v, (*prefix, i))


def _get(tree: Any, path: Path_) -> Any:
    for p in path:
        tree = tree[p]
    return tree


def _copy(tree: Any) -> Any:
    if isinstance(tree, dict):
        return {k: _copy(v) for k, v in tree.items()}
    if isinstance(tree, list):
        return [_copy(v) for v in tree]
    return tree


NUMBERS = st.one_of(
    st.sampled_from(
        [
            0,
            -1,
            1,
            0.5,
            -0.0,
            1e308,
            -1e308,
            1e-308,
            5e-324,
            math.nan,
            math.inf,
            -math.inf,
            10**30,
            -(10**30),
            10**400,
        ]
    ),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
)
NAMES = st.one_of(
    st.text(max_size=12),
    st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_]{0,10}\Z"),
    st.sampled_from(
        ["world", "tool", "null", "jac", "hess", "_", "x__y", "y_", "cylinder", "lwr_link_7", "h"]
    ),
)
SCALARS = st.one_of(st.none(), st.booleans(), NUMBERS, NAMES)
JUNK = st.recursive(
    SCALARS,
    lambda inner: st.one_of(st.lists(inner, max_size=7), st.dictionaries(NAMES, inner, max_size=4)),
    max_leaves=12,
)


@st.composite
def mutated_tree(draw: st.DrawFn) -> Any:
    tree = _copy(TREES[draw(st.sampled_from(sorted(TREES)))])
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(tree))
        path = paths[draw(st.integers(0, len(paths) - 1))]
        if not path:  # the root itself
            if draw(st.booleans()):
                return draw(JUNK)
            continue
        parent, key = _get(tree, path[:-1]), path[-1]
        value = parent[key]
        action = draw(
            st.sampled_from(
                ["drop", "junk", "number", "name", "swap", "unknown_key", "dup", "scale"]
            )
        )
        if action == "drop":
            del parent[key]
        elif action == "junk":
            parent[key] = draw(JUNK)
        elif action == "number":
            parent[key] = draw(NUMBERS)
        elif action == "name":
            parent[key] = draw(NAMES)
        elif action == "swap":
            if isinstance(value, list):
                parent[key] = {f"k{i}": v for i, v in enumerate(value)}
            elif isinstance(value, dict):
                parent[key] = list(value.values())
            else:
                parent[key] = [value]
        elif action == "unknown_key" and isinstance(value, dict):
            value[draw(NAMES)] = draw(JUNK)
        elif action == "dup" and isinstance(parent, list):
            parent.insert(int(key), _copy(value))
        elif action == "scale" and isinstance(value, int | float) and not isinstance(value, bool):
            parent[key] = value * draw(st.sampled_from([-1, 0, 1e-12, 1e6, 1e300]))
    return tree


def _dump(tree: Any) -> str:
    return yaml.safe_dump(tree, sort_keys=False, allow_unicode=True, width=200)


@st.composite
def mutated_text(draw: st.DrawFn) -> bytes:
    """Text-level damage: truncation, random characters, random bytes."""
    text = BASES[draw(st.sampled_from(sorted(BASES)))].encode("utf-8")
    action = draw(
        st.sampled_from(["truncate", "drop_line", "splice_text", "splice_text", "splice_bytes"])
    )
    at = draw(st.integers(0, len(text)))
    if action == "truncate":
        return text[:at]
    if action == "drop_line":
        lines = text.splitlines(keepends=True)
        del lines[draw(st.integers(0, len(lines) - 1))]
        return b"".join(lines)
    if action == "splice_text":
        junk = draw(st.text(min_size=1, max_size=8)).encode("utf-8")
        return text[:at] + junk + text[at + draw(st.integers(0, 4)) :]
    if draw(st.booleans()):
        return text[:at] + draw(st.binary(min_size=1, max_size=8)) + text[at:]
    return draw(st.binary(max_size=64))


def _assert_loads_or_spec_error(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_bytes(data)
        try:
            spec = load_spec(path)
        except SpecError as exc:
            line = exc.one_line()
            assert "\n" not in line and line.startswith(str(path)), line
            event(f"rejected: {exc.key.split('[')[0]}")
            return
        Model(spec).step_function()  # an accepted spec must build
        event("accepted")


@SETTINGS
@given(tree=mutated_tree())
def test_mutated_spec_is_accepted_or_spec_error(tree: Any) -> None:
    _assert_loads_or_spec_error(_dump(tree).encode("utf-8"))


@settings(SETTINGS, max_examples=250)
@given(data=mutated_text())
def test_damaged_text_is_accepted_or_spec_error(data: bytes) -> None:
    _assert_loads_or_spec_error(data)


# --- the well-posedness checks never crash either, whatever the numbers ----------------------

NUMERIC_PATHS = [
    p
    for p in _paths(TREES["cylinder_lwr.yaml"])
    if isinstance(_get(TREES["cylinder_lwr.yaml"], p), int | float)
    and p[:1] in (("robot",), ("objects",), ("tasks",))
]


@settings(
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(
    changes=st.lists(
        st.tuples(
            st.sampled_from(NUMERIC_PATHS),
            st.one_of(st.floats(-4, 4), st.sampled_from([0.0, 1e6, -1e6, 1e-9, math.pi / 2])),
        ),
        min_size=1,
        max_size=4,
    )
)
def test_checks_return_findings_for_any_numbers(changes: list[tuple[Path_, float]]) -> None:
    tree = _copy(TREES["cylinder_lwr.yaml"])
    for path, value in changes:
        _get(tree, path[:-1])[path[-1]] = value
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_text(_dump(tree), encoding="utf-8")
        try:
            model = Model(load_spec(path))
        except SpecError:
            return
        report = check_model(model)
        text = format_report(report)
    event(f"{len(report.errors)} errors, {len(report.warnings)} warnings")
    for f in report.findings:
        assert f.severity in ("error", "warning", "info")
        assert "\n" not in f.one_line() and f.one_line().startswith(str(path))
        assert f.one_line() in text
    for r in report.rows:
        assert r.stiffness >= 0.0 and (np.isnan(r.damping) or r.damping >= 0.0)
