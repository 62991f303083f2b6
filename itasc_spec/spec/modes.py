"""Output modes: ``mode``/``weight`` of an output, and ``--mode OUTPUT=MODE`` overrides."""

from __future__ import annotations

import math
from collections.abc import Iterable
from collections.abc import Mapping as AbcMapping
from pathlib import Path

from itasc_spec.errors import Location, SpecError
from itasc_spec.spec.reader import Mapping, as_choice, as_float
from itasc_spec.spec.schema import Mode

MODES = ", ".join(m.value for m in Mode)


def parse_mode(text: str) -> tuple[Mode, float | None]:
    """'position', 'force', 'impedance' or 'impedance:W' → (mode, weight or None)."""
    head, _, tail = text.partition(":")
    try:
        mode = Mode(head)
    except ValueError:
        raise ValueError(f"unknown mode '{head}'; valid: {MODES} (impedance:W)") from None
    if not tail:
        return mode, None
    if mode is not Mode.IMPEDANCE:
        raise ValueError(f"only impedance takes a weight, got '{text}'")
    try:
        weight = float(tail)
    except ValueError:
        raise ValueError(f"weight '{tail}' is not a number") from None
    return mode, weight


def output_override(overrides: AbcMapping[str, str], task: str, label: str) -> str | None:
    """The override of output ``label`` (a coordinate or ``joint:NAME``) of ``task``, if any."""
    for key in (f"{task}.{label}", label):
        if key in overrides:
            return overrides[key]
    return None


def check_overrides_used(
    overrides: AbcMapping[str, str], outputs: Iterable[tuple[str, str]], path: Path
) -> None:
    """Every override names an output; ``outputs`` are (task, label) pairs."""
    labels = set()
    for task, label in outputs:
        labels.update({label, f"{task}.{label}"})
    for key in overrides:
        if key not in labels:
            raise SpecError(
                Location(str(path)),
                f"--mode {key}",
                "names no output of the spec",
                ", ".join(sorted(labels)),
            )


def mode_and_weight(m: Mapping, key: str, override: str | None) -> tuple[Mode, float]:
    """An output's mode and its weight w of eq. 24 (0 position, (0, 1) impedance, 1 force)."""
    mode, mode_node = as_choice(m, "mode", f"{key}.mode", Mode, "mode", MODES)
    weight: float | None = None
    wnode = m.get("weight")
    if wnode is not None:
        weight = as_float(wnode, f"{key}.weight", "a number in [0, 1]")
        if not 0.0 <= weight <= 1.0:
            raise SpecError(
                wnode.loc, f"{key}.weight", f"{weight} is outside [0, 1]", "a number in [0, 1]"
            )
    if override is not None:
        try:
            mode, override_weight = parse_mode(override)
        except ValueError as exc:
            raise SpecError(mode_node.loc, f"{key}.mode (override)", str(exc)) from None
        # the override's weight, else the spec's for impedance; position/force imply theirs
        keep = weight if override_weight is None else override_weight
        weight = keep if mode is Mode.IMPEDANCE else None
    where = wnode.loc if wnode is not None else mode_node.loc
    if mode is Mode.POSITION:
        if weight not in (None, 0.0):
            raise SpecError(
                where,
                f"{key}.weight",
                f"position means w = 0, got {weight}",
                "omit it, or use mode impedance",
            )
        return mode, 0.0
    if mode is Mode.FORCE:
        if weight not in (None, 1.0):
            raise SpecError(
                where,
                f"{key}.weight",
                f"force means w = 1, got {weight}",
                "omit it, or use mode impedance",
            )
        return mode, 1.0
    if weight is None:
        m.skip_if_unknown("weight")
    if weight is None or math.isnan(weight) or not 0.0 < weight < 1.0:
        got = "none" if weight is None else str(weight)
        raise SpecError(
            where,
            f"{key}.weight",
            f"impedance needs 0 < w < 1, got {got}",
            "a number strictly between 0 and 1",
        )
    return mode, weight
