"""specs/cylinder_lwr_search.yaml is cylinder_lwr.yaml with a travel bound on h, nothing else;
the output keys travel and range reach the rows and the manifest."""

from __future__ import annotations

import json

import itasc_spec
from itasc_spec.manifest import Manifest, manifest
from tests.conftest import CYLINDER_SPEC, SPECS

SEARCH = SPECS / "cylinder_lwr_search.yaml"


def _body(text: str) -> list[str]:
    """The lines that are not comments, without trailing comments."""
    lines = [line.split("#")[0].rstrip() for line in text.splitlines()]
    return [line for line in lines if line]


def test_the_search_spec_is_the_cylinder_spec_with_a_travel_on_h() -> None:
    plain = _body(CYLINDER_SPEC.read_text(encoding="utf-8"))
    search = _body(SEARCH.read_text(encoding="utf-8"))
    assert len(plain) == len(search)
    changed = [(a, b) for a, b in zip(plain, search, strict=True) if a != b]
    assert changed == [
        ("name: cylinder_lwr", "name: cylinder_lwr_search"),
        (
            "      - {coord: h, mode: impedance, weight: 0.8}",
            "      - {coord: h, mode: impedance, weight: 0.8, travel: 0.05}",
        ),
    ]


def test_travel_and_range_reach_the_rows_and_the_manifest(tmp_path) -> None:  # type: ignore[no-untyped-def]
    text = SEARCH.read_text(encoding="utf-8").replace(
        "{coord: r, mode: position}", "{coord: r, mode: position, range: [-0.8, -0.2]}"
    )
    path = tmp_path / "search.yaml"
    path.write_text(text, encoding="utf-8")
    model = itasc_spec.load(path)
    rows = {r.name: r for r in model.rows}
    assert rows["h"].travel == 0.05 and rows["h"].range is None
    assert rows["r"].range == (-0.8, -0.2) and rows["r"].travel is None
    data = manifest(model)
    back = Manifest.from_json(json.loads(json.dumps(data.to_json())))
    assert back.rows == data.rows
    # the spec's range narrows the derived one of y_d (the reach, for a translation)
    lo, hi = back.signal("y_d").plausible[rows["r"].index]  # type: ignore[index]
    assert (lo, hi) == (-0.8, -0.2)
    lo, hi = back.signal("y_d").plausible[rows["h"].index]  # type: ignore[index]
    assert lo == -hi and hi > 4.0
