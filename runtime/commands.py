"""``simulate`` and ``reproduce``: the runtime's subcommands of ``itasc``."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import itasc_spec
from itasc_spec.errors import Location, SpecError
from itasc_spec.spec.overrides import mode_overrides
from runtime.backends import make_controller
from runtime.loop import RunLog, run
from runtime.metrics import figures
from runtime.plant import make_plant
from runtime.plots import plot_run
from runtime.report import RunSummary, write_report, write_summary
from runtime.safety import all_studies, robustness_lines
from runtime.scenario import Scenario, load_scenario, scenario_path

BUILD_CACHE = Path("generated") / "_build"  # backends' builds, by spec hash (relative to cwd)


class Progress:
    """A one-line progress bar on stderr for runs longer than a second of wall time."""

    def __init__(self, label: str) -> None:
        self.label = label
        self.start = time.perf_counter()
        self.shown = False

    def __call__(self, k: int, total: int) -> None:
        if time.perf_counter() - self.start < 1.0 and k < total:
            return
        if not sys.stderr.isatty() and k < total:
            return
        frac = k / max(total, 1)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%")
        if k >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def simulate(
    spec: Path | None,
    scenario: Scenario,
    backend: str,
    out: Path,
    modes: dict[str, str] | None = None,
    render: bool = False,
    quiet: bool = False,
    animate: bool = False,
) -> RunSummary:
    """Run one scenario and write its log, figures and summary into ``out``."""
    model = itasc_spec.load(spec or scenario.spec, {**scenario.modes, **(modes or {})})
    model.require_regular_vkc()  # before anything is written: the start-up closure would stop
    plant = make_plant(model, sensing=scenario.sensing)
    out.mkdir(parents=True, exist_ok=True)
    controller = make_controller(model, backend, BUILD_CACHE)
    recorder = None
    if render or animate:
        from runtime.render import recorders

        recorder = recorders(plant, out, scenario.duration, render, animate)
    progress = None if quiet else Progress(f"exp. {scenario.number} ({backend})")
    start = time.perf_counter()
    log = run(model, scenario, controller, plant, progress=progress, observer=recorder)
    wall = time.perf_counter() - start
    pictures = [] if recorder is None else recorder.close()
    save_log(log, out / "log.npz")
    images = plot_run(log, model, scenario, out) + pictures
    summary = RunSummary(scenario, backend, figures(log, model, scenario), out, wall, images)
    write_summary(summary, model)
    return summary


def save_log(log: RunLog, path: Path) -> None:
    np.savez_compressed(path, allow_pickle=False, **log.arrays())


def _scenario(number: int, sensing: str | None, duration: float | None) -> Scenario:
    path = scenario_path(number)
    if not path.is_file():
        raise SpecError(
            Location("<command line>"), "--experiment", f"no experiment {number}", "1 to 6"
        )
    sc = load_scenario(path)
    if sensing is not None:
        sc = replace(sc, sensing=sensing)
    if duration is not None:
        sc = sc.shortened(duration)
    return sc


def cmd_simulate(args: argparse.Namespace) -> int:
    sc = _scenario(args.experiment, args.sensing, args.duration)
    out = Path(args.out) if args.out else Path("runs") / f"exp{args.experiment}"
    summary = simulate(
        Path(args.spec),
        sc,
        args.backend,
        out,
        mode_overrides(args.mode),
        args.render,
        animate=args.animate,
    )
    for f in summary.figures:
        print(" | ".join(f.row()))
    print(f"wrote {out / 'summary.md'}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    out = Path(args.out)
    runs = []
    plan = [(n, None) for n in range(1, 7)] + [(5, "true")]
    for number, sensing in plan:
        sc = _scenario(number, sensing, None)
        folder = out / (f"exp{number}" if sensing is None else f"exp{number}_{sensing}")
        summary = simulate(None, sc, args.backend, folder)
        runs.append(summary)
        verdict = "ok" if summary.passed else "BOUND NOT MET"
        print(f"exp. {number} ({sc.sensing}): {verdict} — {folder / 'summary.md'}")
    studies = all_studies(args.backend, BUILD_CACHE)
    for st in studies:
        verdict = "ok" if all(f.passed is not False for f in st.figures) else "BOUND NOT MET"
        print(f"safety: {st.title}: {verdict}")
    report = write_report(runs, out, robustness_lines(studies))
    print(f"wrote {report}")
    return 0
