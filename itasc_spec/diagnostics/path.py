"""``check`` and ``inspect`` along a set of configurations (``--q-csv FILE``).

A surface-following task's stiffness changes along the way, so one configuration says little.
The CSV holds one configuration per line: n joint values [rad|m] in the robot's joint order, or
in the order of a first line of joint names. ``#`` starts a comment; blank lines are skipped.
Each configuration's loops are closed from the previous one's χ (the first from the spec's warm
start), as the controller follows them along the path. Every finding is reported once, with the
lines it occurs at; eqs. 27/28 are reported as their range along the path.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_spec.diagnostics.checks import check_model
from itasc_spec.diagnostics.findings import Finding, Report
from itasc_spec.diagnostics.plausibility import check_plausibility
from itasc_spec.diagnostics.report import finding_line, range_table
from itasc_spec.diagnostics.velocity_limits import check_velocity_limits
from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model
from itasc_spec.model.analysis import RowAnalysis, analyse_rows

KEY = "--q-csv"
MAX_CONFIGURATIONS = 100_000


@dataclass(frozen=True)
class QPath:
    """The configurations of a CSV: ``q[k]`` was written on line ``lines[k]`` of ``source``."""

    source: str
    q: np.ndarray  # K × n
    lines: tuple[int, ...]


def read_q_csv(model: Model, path: str | Path) -> QPath:
    """The configurations of ``path``, or a SpecError naming its file, line and column."""
    joints = model.spec.robot.joints
    names = [j.name for j in joints]
    valid = f"{len(names)} joint values per line [rad|m] ({', '.join(names)})"
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SpecError(Location(source), KEY, f"cannot read the file: {reason}", valid) from None
    order: list[int] | None = None  # column → joint index, from a header
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        content = raw.split("#", 1)[0]
        if not content.strip():
            continue
        fields = [f.strip() for f in next(csv.reader([content]))]
        loc = Location(source, number, 1)
        if order is None and not rows and not _numeric(fields[0]):
            order = _header(fields, names, loc, valid)
            continue
        rows.append(_configuration(fields, order, joints, source, number, valid))
        lines.append(number)
        if len(rows) > MAX_CONFIGURATIONS:
            raise SpecError(loc, KEY, f"more than {MAX_CONFIGURATIONS} configurations", valid)
    if not rows:
        raise SpecError(Location(source), KEY, "no configuration in the file", valid)
    return QPath(source, np.array(rows, dtype=float), tuple(lines))


def _numeric(field: str) -> bool:
    try:
        float(field)
    except ValueError:
        return False
    return True


def _header(fields: list[str], names: list[str], loc: Location, valid: str) -> list[int]:
    unknown = [f for f in fields if f not in names]
    if unknown:
        raise SpecError(
            loc, KEY, f"'{unknown[0]}' in the header is not a joint of the robot chain", valid
        )
    if len(set(fields)) != len(fields) or len(fields) != len(names):
        missing = [n for n in names if n not in fields]
        what = f"misses {', '.join(missing)}" if missing else "names a joint twice"
        raise SpecError(loc, KEY, f"the header {what}", f"each of {', '.join(names)} once")
    return [names.index(f) for f in fields]


def _configuration(
    fields: list[str],
    order: list[int] | None,
    joints: Sequence,  # type: ignore[type-arg]
    source: str,
    number: int,
    valid: str,
) -> list[float]:
    n = len(joints)
    if len(fields) != n:
        raise SpecError(
            Location(source, number, 1), KEY, f"{len(fields)} values, expected {n}", valid
        )
    q = [0.0] * n
    col = 1
    for k, field in enumerate(fields):
        j = k if order is None else order[k]
        loc = Location(source, number, col)
        col += len(field) + 1
        try:
            value = float(field)
        except ValueError:
            raise SpecError(loc, KEY, f"'{field}' is not a number", valid) from None
        joint = joints[j]
        if not math.isfinite(value):
            raise SpecError(loc, KEY, f"{joint.name} = {field} is not finite", valid)
        if not joint.lower <= value <= joint.upper:
            raise SpecError(
                loc,
                KEY,
                f"{joint.name} = {value:g} is outside its limits",
                f"[{joint.lower:g}, {joint.upper:g}]",
            )
        q[j] = value
    return q


@dataclass
class PathReport:
    """``check`` at every configuration of a path."""

    path: QPath
    spec_findings: list[Finding]  # of the spec alone (plausibility, velocity limits)
    reports: list[Report]  # one per configuration

    def findings(self) -> list[tuple[Finding, list[int]]]:
        """Each finding once (by severity, code and key, worded as where it first occurs),
        with the CSV lines it occurs at."""
        seen: dict[tuple[str, str, str], tuple[Finding, list[int]]] = {}
        for report, line in zip(self.reports, self.path.lines, strict=True):
            for f in report.findings:
                entry = seen.setdefault((f.severity, f.code, f.key), (f, []))
                entry[1].append(line)
        return list(seen.values())

    def failures(self, strict: bool = False) -> list[Finding]:
        keep = {"error", "warning"} if strict else {"error"}
        return [f for f in self.spec_findings if f.severity in keep] + [
            _at_lines(f, lines, self.path) for f, lines in self.findings() if f.severity in keep
        ]


def check_path(model: Model, path: QPath) -> PathReport:
    spec_findings = [*check_plausibility(model.spec), *check_velocity_limits(model)]
    reports: list[Report] = []
    guess = None
    for q in path.q:
        report = check_model(model, q, guess, spec_checks=False)
        reports.append(report)
        if not report.errors:
            guess = np.concatenate([st.chi for st in report.tasks])
    return PathReport(path, spec_findings, reports)


def _lines_text(lines: list[int], path: QPath) -> str:
    """``at 3 of 50 configurations: lines 4-6 of path.csv``."""
    spans: list[str] = []
    start = prev = lines[0]
    for line in [*lines[1:], None]:
        if line is not None and path.lines.index(line) == path.lines.index(prev) + 1:
            prev = line
            continue
        spans.append(f"{start}" if start == prev else f"{start}-{prev}")
        if line is not None:
            start = prev = line
    if len(lines) == len(path.lines):
        return f"at every configuration of {path.source}"
    where = ", ".join(spans[:8]) + (", ..." if len(spans) > 8 else "")
    word = "line" if len(lines) == 1 else "lines"
    return f"at {len(lines)} of {len(path.lines)} configurations: {word} {where} of {path.source}"


def _at_lines(f: Finding, lines: list[int], path: QPath) -> Finding:
    return Finding(
        f.severity,
        f.code,
        f.key,
        f"{f.message} ({_lines_text(lines, path)})",
        f.loc,
        f.hint,
        f.subjects,
    )


def format_path_report(model: Model, report: PathReport) -> str:
    spec, path = model.spec, report.path
    lines = [
        f"check {spec.name} ({spec.source}) along {len(path.lines)} configurations of {path.source}"
    ]
    for f in report.spec_findings:
        lines.append(finding_line(f))
    for f, at in report.findings():
        lines.append(finding_line(_at_lines(f, at, path)))
    tables = [(r.rows, line) for r, line in zip(report.reports, path.lines, strict=True) if r.rows]
    if tables:
        lines.extend(_ranges(tables, len(path.lines)))
    found = report.spec_findings + [f for f, _ in report.findings()]
    n = {s: sum(f.severity == s for f in found) for s in ("error", "warning", "info")}
    lines.append(f"{n['error']} error(s), {n['warning']} warning(s), {n['info']} note(s)")
    return "\n".join(lines)


def _ranges(tables: list[tuple[list[RowAnalysis], int]], total: int) -> list[str]:
    head = "what the robot will feel like along the path (eq. 27 stiffness, eq. 28 free-space "
    head += "damping), least … most (line)"
    if len(tables) < total:
        head += f", at the {len(tables)} of {total} configurations where A and C_y exist"
    return [head + ":", *("  " + ln for ln in range_table(tables))]


def path_tables(model: Model, path: QPath) -> list[tuple[list[RowAnalysis], int]]:
    """Eqs. 27/28 per output at each configuration of ``path`` (with its line), the loops
    closed from the previous configuration's χ. A configuration where a loop does not close is
    a SpecError naming its line."""
    model.require_regular_vkc()  # a spec error, not one of the path
    params = model.default_parameters()
    step: Callable = model.analysis_function()  # type: ignore[type-arg]
    guess = None
    tables: list[tuple[list[RowAnalysis], int]] = []
    for q, line in zip(path.q, path.lines, strict=True):
        try:
            inputs = model.default_inputs(q, guess)
        except SpecError as exc:
            raise SpecError(Location(path.source, line, 1), KEY, exc.message, exc.valid) from None
        guess = inputs["chi_f_guess"]
        c_y = np.asarray(step(**inputs)["C_y"])
        tables.append((analyse_rows(model.rows, c_y, params["w"], params["kp"]), line))
    return tables


def inspect_path(model: Model, path: QPath) -> list[str]:
    """``inspect`` along a path: eqs. 27/28 as their range (:func:`path_tables`)."""
    spec = model.spec
    lines = [
        f"spec {spec.name} ({spec.source}), sha256 {spec.sha256[:12]}",
        f"robot {spec.robot.urdf_name}, tip {spec.robot.tip}, along {len(path.lines)} "
        f"configurations of {path.source}",
    ]
    return lines + _ranges(path_tables(model, path), len(path.lines))
