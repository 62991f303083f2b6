"""Print a :class:`~itasc_spec.diagnostics.findings.Report`: findings, then eqs. 27-28."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TextIO

import numpy as np

from itasc_spec.diagnostics.findings import Finding, Report, Severity
from itasc_spec.model.analysis import RowAnalysis


def finding_line(f: Finding) -> str:
    """``warning: file:line:col: key: message; valid: hint``."""
    return f"{f.severity}: {f.one_line()}"


def print_findings(
    findings: Iterable[Finding], stream: TextIO, severities: Iterable[Severity]
) -> None:
    keep = set(severities)
    for f in findings:
        if f.severity in keep:
            print(finding_line(f), file=stream)


def _num(value: float, unit: str) -> str:
    if math.isnan(value):
        return "-"
    if math.isinf(value):
        return "∞"
    return f"{value:.4g} {unit}"


def _table(header: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    table = [header, *rows]
    widths = [max(len(r[i]) for r in table) for i in range(len(header))]
    lines = []
    for k, row in enumerate(table):
        lines.append("  ".join(c.ljust(widths[i]) for i, c in enumerate(row)).rstrip())
        if k == 0:
            lines.append("  ".join("-" * w for w in widths))
    return lines


def analysis_table(rows: Sequence[RowAnalysis], equations: bool = False) -> list[str]:
    """The per-output table: mode, w, kp, 𝔆_y,ii, eq. 27 stiffness, eq. 28 damping."""
    body: list[tuple[str, ...]] = []
    for r in rows:
        cu = "m/N" if r.row.linear else "rad/(N·m)"
        body.append(
            (
                f"{r.row.task}.{r.row.name}",
                r.row.mode.value,
                f"{r.weight:g}",
                f"{r.kp:g}",
                _num(r.compliance, cu),
                _num(r.stiffness, r.stiffness_unit),
                _num(r.damping, r.damping_unit),
            )
        )
    stiff, damp = (
        ("stiffness (eq. 27)", "damping (eq. 28)") if equations else ("stiffness", "damping")
    )
    return _table(("output", "mode", "w", "kp [1/s]", "C_y,ii", stiff, damp), body)


def _span(values: list[tuple[float, int]], unit: str) -> str:
    """``least (line a) … most (line b)`` of (value, line) pairs; ``-`` if none is a number."""
    known = [(v, line) for v, line in values if not math.isnan(v)]
    if not known:
        return "-"
    lo, hi = min(known, key=lambda p: p[0]), max(known, key=lambda p: p[0])
    if lo[0] == hi[0] or abs(hi[0] - lo[0]) <= 1e-9 * abs(hi[0]):  # constant, up to rounding
        return _num(lo[0], unit)
    return f"{_num(lo[0], unit)} (line {lo[1]}) … {_num(hi[0], unit)} (line {hi[1]})"


def range_table(tables: Sequence[tuple[Sequence[RowAnalysis], int]]) -> list[str]:
    """The per-output table along a path: 𝔆_y,ii, eq. 27 stiffness and eq. 28 damping as their
    range over the configurations, each end with the line of the path it occurs at."""
    first = tables[0][0]
    body: list[tuple[str, ...]] = []
    for i, r in enumerate(first):
        cu = "m/N" if r.row.linear else "rad/(N·m)"
        col = [(rows[i], line) for rows, line in tables]
        body.append(
            (
                f"{r.row.task}.{r.row.name}",
                r.row.mode.value,
                f"{r.weight:g}",
                f"{r.kp:g}",
                _span([(a.compliance, line) for a, line in col], cu),
                _span([(a.stiffness, line) for a, line in col], r.stiffness_unit),
                _span([(a.damping, line) for a, line in col], r.damping_unit),
            )
        )
    header = ("output", "mode", "w", "kp [1/s]", "C_y,ii", "stiffness", "damping")
    return _table(header, body)


def format_report(report: Report) -> str:
    spec = report.spec
    lines = [
        f"check {spec.name} ({spec.source}) at q = {np.round(report.q, 4).tolist()}",
    ]
    for st in report.tasks:
        values = ", ".join(f"{c} = {v:.4f}" for c, v in zip(st.task.coords, st.chi, strict=True))
        cond = "∞" if st.ratio <= 0 else f"{1.0 / st.ratio:.3g}"
        lines.append(
            f"task {st.task.name}: {st.task.o1} → {st.task.o2}; starts from {values}; "
            f"closure residual {st.residual:.1e} (whole SE(3)); cond(J_f) = {cond}"
        )
    if report.a is not None and report.a_rank is not None:
        m, n = report.a.shape
        text = f"A: {m}×{n}, rank {report.a_rank}"
        if report.drift_dim is not None and report.self_motion_dim is not None:
            text += (
                f"; unconstrained: {report.drift_dim} task-space, "
                f"{report.self_motion_dim} self-motion"
            )
        lines.append(text)
    if report.c_y is not None and np.all(np.isfinite(report.c_y)) and report.c_y.size:
        lam = np.linalg.eigvalsh(0.5 * (report.c_y + report.c_y.T))
        lines.append(f"C_y: eigenvalues {lam[0]:.3g} … {lam[-1]:.3g}")
    for f in report.findings:
        lines.append(finding_line(f))
    if report.rows:
        lines.append("what the robot will feel like (eq. 27 stiffness, eq. 28 free-space damping):")
        lines.extend("  " + ln for ln in analysis_table(report.rows))
    n_err, n_warn = len(report.errors), len(report.warnings)
    n_info = len(report.of("info"))
    lines.append(f"{n_err} error(s), {n_warn} warning(s), {n_info} note(s)")
    return "\n".join(lines)
