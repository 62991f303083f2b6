"""Markdown summaries: one per run (``summary.md``: every metric, its bound and whether it was
met), and ``runs/REPORT.md`` with the paper's Table I, built from the scenarios' ``table_i``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_spec.model import Model
from itasc_spec.model.status import HOLDS, Status
from runtime.metrics import Figure
from runtime.scenario import Scenario, TableRow


@dataclass(frozen=True)
class RunSummary:
    scenario: Scenario
    backend: str
    figures: list[Figure]
    folder: Path
    wall_time: float  # [s]
    images: list[Path]
    status: tuple[str, ...] = ()  # what the controller's status said during the run

    @property
    def passed(self) -> bool:
        return all(f.passed is not False for f in self.figures)

    @property
    def failed(self) -> list[Figure]:
        return [f for f in self.figures if f.passed is False]

    @property
    def measured(self) -> bool:
        """False when the run ended before the scenario's windows (``--duration``)."""
        return not any(f.name.startswith("not measured") for f in self.figures)

    @property
    def verdict(self) -> str:
        if self.failed:
            return "BOUND NOT MET: " + "; ".join(
                f"{f.name} ({f.row()[1]}, {f.bound})" for f in self.failed
            )
        if not self.measured:
            return "not measured: the run ends before the scenario's windows"
        return "every bound met"


def status_lines(t: np.ndarray, status: np.ndarray) -> tuple[str, ...]:
    """Per status bit seen in a run: on how many steps, from when to when, and whether those
    steps were held; ``("every step OK",)`` if none was set."""
    lines = []
    for bit in Status:
        if not bit:
            continue
        on = np.flatnonzero(status & int(bit))
        if on.size:
            kind = "held" if bit & HOLDS else "taken"
            lines.append(
                f"{bit.name}: {on.size} steps ({kind}), t = {t[on[0]]:.3f} … {t[on[-1]]:.3f} s"
            )
    return tuple(lines) or ("every step OK",)


def _table(figs: list[Figure]) -> list[str]:
    lines = ["| figure | measured | predicted | bound | met |", "|---|---|---|---|---|"]
    lines += ["| " + " | ".join(f.row()) + " |" for f in figs]
    return lines


def write_summary(run: RunSummary, model: Model) -> Path:
    sc = run.scenario
    modes = ", ".join(f"{r.label}: {r.mode.value} (w = {r.weight:g})" for r in model.rows)
    head = f"Experiment {sc.number}" if sc.number is not None else f"Scenario {sc.name}"
    verdict = run.verdict.replace("BOUND NOT MET", "**bound not met**")
    lines = [
        f"# {head}: {sc.title}",
        "",
        f"- scenario: `{sc.source}`; {verdict}",
        f"- spec: `{model.spec.source}` ({model.spec.sha256[:12]}), modes {modes}",
        f"- backend: {run.backend}; sensing: {sc.sensing} τ_ext; {sc.duration:g} s simulated "
        f"in {run.wall_time:.2f} s ({sc.duration / max(run.wall_time, 1e-9):.1f}× real time)",
        "",
        *_table(run.figures),
        "",
        "Controller status: " + "; ".join(run.status) if run.status else "",
        "",
        *[f"![{p.stem}]({p.name})" for p in run.images],
        "",
    ]
    path = run.folder / "summary.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def write_report(runs: list[RunSummary], out: Path, extra: list[str] | None = None) -> Path:
    lines = [
        "# Reproduction of Borghesan & De Schutter, Table I",
        "",
        "Each experiment of the paper's Table I, run against the simulated KUKA LWR 4+ (MuJoCo, "
        "1 kHz, joint impedance of eq. 12 in the loop). Measured figures are taken from the logs; "
        "predictions are the paper's equations evaluated on the same run (eq. 26/27 static "
        "stiffness, eq. 28 damper, eq. 25 first-order return).",
        "",
        "| exp. | pos. | imp. | for. | situation | sensing | figure | measured | predicted "
        "| bound | met |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in runs:
        sc = run.scenario
        row = sc.table_i or TableRow(0, situation=sc.name)
        pos, imp, force, situation = row.position, row.impedance, row.force, row.situation
        for k, f in enumerate(run.figures):
            head = (
                [
                    f"[{sc.number}]({run.folder.name}/summary.md)",
                    pos,
                    imp,
                    force,
                    situation,
                    sc.sensing,
                ]
                if k == 0
                else [""] * 6
            )
            lines.append("| " + " | ".join([*head, *f.row()]) + " |")
    failed = [f"{r.scenario.number} ({r.scenario.sensing})" for r in runs if not r.passed]
    lines += [
        "",
        "All bounds met."
        if not failed
        else f"Bounds not met in experiment(s): {', '.join(failed)}.",
        "",
        "Backends and wall time: "
        + "; ".join(f"exp. {r.scenario.number} {r.backend} {r.wall_time:.1f} s" for r in runs)
        + ".",
        "",
    ]
    lines += extra or []
    path = out / "REPORT.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
