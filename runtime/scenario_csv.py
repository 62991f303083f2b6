"""A set-point time series from a CSV file: a header line naming the columns (``t`` and one per
output, any order), then one line per sample; ``#`` starts a comment. Every mistake is located
in the CSV (``file:line:col``) or, if the file cannot be read, at the scenario's ``csv`` key."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from itasc_spec.errors import Location, SpecError

MAX_SAMPLES = 1_000_000


def read_series(
    path: Path, where: Location, column: str, time: str, duration: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(times, values) of ``column`` against the time column ``time`` of the CSV ``path``:
    times strictly increasing, within [0, duration]."""
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SpecError(
            where, "csv", f"cannot read {source}: {reason}", "a CSV file, relative to the scenario"
        ) from None
    header: list[str] | None = None
    cols = (0, 0)
    times: list[float] = []
    values: list[float] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("#", 1)[0]
        if not content.strip():
            continue
        fields = [f.strip() for f in next(csv.reader([content]))]
        if header is None:
            header = fields
            valid = f"a header naming {time!r} and {column!r}; this one has {', '.join(fields)}"
            for name in (time, column):
                if name not in fields:
                    raise SpecError(
                        Location(source, number, 1), f"column '{name}'", "not in the header", valid
                    )
            cols = (fields.index(time), fields.index(column))
            continue
        if len(fields) != len(header):
            raise SpecError(
                Location(source, number, 1),
                "csv",
                f"{len(fields)} fields, the header has {len(header)}",
                f"one value per column: {', '.join(header)}",
            )
        pair = []
        for c in cols:
            col = 1 + sum(len(f) + 1 for f in content.split(",")[:c])
            try:
                v = float(fields[c])
            except ValueError:
                v = math.nan
            if not math.isfinite(v):
                raise SpecError(
                    Location(source, number, col),
                    f"column '{header[c]}'",
                    f"'{fields[c]}' is not a finite number",
                    "a finite number",
                )
            pair.append(v)
        t, v = pair
        if not 0.0 <= t <= duration:
            raise SpecError(
                Location(source, number, 1),
                f"column '{time}'",
                f"{t:g} s is outside the run",
                f"0 to the duration, {duration:g} s",
            )
        if times and t <= times[-1]:
            raise SpecError(
                Location(source, number, 1),
                f"column '{time}'",
                f"{t:g} s is not after the previous sample ({times[-1]:g} s)",
                "strictly increasing times",
            )
        times.append(t)
        values.append(v)
        if len(times) > MAX_SAMPLES:
            raise SpecError(
                Location(source, number, 1),
                "csv",
                f"more than {MAX_SAMPLES} samples",
                "a shorter series",
            )
    if header is None or not times:
        raise SpecError(
            Location(source),
            "csv",
            "no samples in the file",
            f"a header naming {time!r} and {column!r}, then one line per sample",
        )
    return tuple(times), tuple(values)
