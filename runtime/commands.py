"""``simulate``, ``reproduce`` and ``examples``: the runtime's subcommands of ``itasc``.

Exit status: 0 when every bound of every run was met, 1 when one was not (everything is still
written: the log, the figures, ``summary.md``, the report; stderr names the figures that
failed), 2 for bad input (a located one-line error, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from itasc_spec.errors import Location, SpecError
from itasc_spec.spec.overrides import mode_overrides
from runtime.api import BUILD_CACHE, make_plant_for, prepare, run_prepared
from runtime.loop import RunLog
from runtime.plots import plot_run
from runtime.progress import Progress
from runtime.report import RunSummary, status_lines, write_report, write_summary
from runtime.scenario import EXPERIMENTS, Scenario
from runtime.scenario_read import load_scenario

__all__ = ["BUILD_CACHE", "simulate"]


def simulate(
    spec: Path | None,
    scenario: Scenario,
    backend: str,
    out: Path,
    modes: dict[str, str] | None = None,
    render: bool = False,
    quiet: bool = False,
    label: str | None = None,
    animate: bool = False,
    limits: bool | None = None,
) -> RunSummary:
    """Run one scenario and write its log, figures and summary (and, asked for, rendered frames
    and an animation) into ``out``; ``limits`` overrides the spec's ``solver.limits``."""
    model, sc = prepare(spec, scenario, modes, limits=limits)
    plant = make_plant_for(model, sc)  # before anything is written
    progress = Progress(label or f"{sc.name} ({backend})", enabled=False if quiet else None)
    progress.note(f"building the {backend} controller")
    out.mkdir(parents=True, exist_ok=True)
    recorder = None
    if render or animate:
        from runtime.render import recorders

        recorder = recorders(plant, out, sc.duration, render, animate)
    pictures: list[Path] = []
    try:
        log = run_prepared(model, sc, backend, BUILD_CACHE, progress, recorder, plant)
    finally:
        progress.close()
        if recorder is not None:
            pictures = recorder.close()
    save_log(log, out / "log.npz")
    images = plot_run(log, model, sc, out) + pictures
    status = status_lines(log.t, log.status)
    summary = RunSummary(sc, backend, log.figures, out, log.wall_time, images, status)
    write_summary(summary, model)
    return summary


def save_log(log: RunLog, path: Path) -> None:
    log.save(path)


def experiment_path(text: str) -> Path:
    """``--experiment N`` (Table I's, ``specs/experiments/expN.yaml``) or a scenario file."""
    if text.isdigit():
        path = EXPERIMENTS / f"exp{text}.yaml"
        if not path.is_file():
            numbers = sorted(p.stem[3:] for p in EXPERIMENTS.glob("exp*.yaml"))
            raise SpecError(
                Location("<command line>"),
                "--experiment",
                f"no experiment {text}",
                ", ".join(numbers) + ", or a scenario file",
            )
        return path
    return Path(text)


def _scenario(args: argparse.Namespace) -> Scenario:
    given = [a for a in (args.scenario, args.experiment) if a is not None]
    if len(given) != 1:
        raise SpecError(
            Location("<command line>"),
            "--scenario",
            "give one scenario: --scenario FILE (or --experiment N)",
            "a scenario file, e.g. specs/examples/scenarios/panda_press.yaml",
        )
    path = Path(args.scenario) if args.scenario is not None else experiment_path(args.experiment)
    if not path.is_file():
        raise SpecError(
            Location("<command line>"), "--scenario", f"no such file {path}", "a scenario file"
        )
    sc = load_scenario(path)
    if args.sensing is not None:
        sc = sc.with_sensing(args.sensing)
    if args.duration is not None:
        if not args.duration > 0.0:
            raise SpecError(
                Location("<command line>"),
                "--duration",
                f"{args.duration:g} s",
                "a positive number of seconds",
            )
        sc = sc.shortened(args.duration)
    return sc


def _verdict(summary: RunSummary) -> str:
    return summary.verdict


def cmd_simulate(args: argparse.Namespace) -> int:
    sc = _scenario(args)
    default = f"exp{sc.number}" if sc.number is not None and args.scenario is None else sc.name
    out = Path(args.out) if args.out else Path("runs") / default
    spec = None if args.spec is None else Path(args.spec)
    summary = simulate(
        spec,
        sc,
        args.backend,
        out,
        mode_overrides(args.mode),
        args.render,
        args.quiet,
        animate=args.animate,
        limits=None if args.limits is None else args.limits == "on",
    )
    for f in summary.figures:
        print(" | ".join(f.row()))
    print("controller status: " + "; ".join(summary.status))
    print(f"wrote {out / 'summary.md'}: {_verdict(summary)}")
    if not summary.passed:
        print(f"{sc.source}: {_verdict(summary)}", file=sys.stderr)
        return 1
    return 0


def experiments() -> list[Scenario]:
    """The scenarios of ``specs/experiments/`` that are rows of Table I, in its order."""
    found = [load_scenario(p) for p in sorted(EXPERIMENTS.glob("*.yaml"))]
    rows = [sc for sc in found if sc.table_i is not None]
    return sorted(rows, key=lambda sc: (sc.number or 0, sc.name))


def limit_experiments() -> list[Scenario]:
    """The other scenarios of ``specs/experiments/`` (issue 11's joint limits), by name."""
    found = [load_scenario(p) for p in sorted(EXPERIMENTS.glob("*.yaml"))]
    return [sc for sc in found if sc.table_i is None]


def limit_runs(
    table_i: list[RunSummary], backend: str, out: Path, quiet: bool = False
) -> tuple[list[str], list[str]]:
    """The joint-limit experiments with limits on and off, Table I's again with limits off
    (in ``out/limits_off``): REPORT.md's section (:mod:`runtime.limits_report`) and the names
    of the limits-on runs that missed a bound or Table I's that changed."""
    from runtime.limits_report import Comparison, limits_lines

    off = out / "limits_off"
    pairs = []
    for sc in limit_experiments():
        on = simulate(None, sc, backend, out / sc.name, quiet=quiet, label=f"{sc.name} on")
        again = simulate(None, sc, backend, off / sc.name, quiet=quiet, limits=False)
        pairs.append(Comparison(on, again))
        print(f"{sc.name}: {'ok' if on.passed else 'BOUND NOT MET'} — {on.folder / 'summary.md'}")
    table = []
    for done in table_i:
        sc = done.scenario
        again = simulate(None, sc, backend, off / done.folder.name, quiet=True, limits=False)
        table.append(Comparison(done, again))
        same = "the same figures" if table[-1].same_figures else "OTHER FIGURES"
        print(f"exp. {sc.number} ({sc.sensing}) with limits off: {same}")
    failed = [f"{c.on.scenario.name}" for c in pairs if not c.on.passed]
    failed += [
        f"{c.on.scenario.name} ({c.on.scenario.sensing}) with limits off"
        for c in table
        if not c.same_figures
    ]
    return limits_lines(pairs, table), failed


def cmd_reproduce(args: argparse.Namespace) -> int:
    from runtime.safety import all_studies, robustness_lines

    out = Path(args.out)
    plan = [(sc, sc.name) for sc in experiments()]
    plan += [(sc.with_sensing(v), f"{sc.name}_{v}") for sc, _ in list(plan) for v in sc.variants]
    runs = []
    for k, (sc, folder_name) in enumerate(plan, start=1):
        label = f"[{k}/{len(plan)}] {folder_name} ({args.backend})"
        summary = simulate(None, sc, args.backend, out / folder_name, quiet=args.quiet, label=label)
        runs.append(summary)
        verdict = "ok" if summary.passed else "BOUND NOT MET"
        print(f"exp. {sc.number} ({sc.sensing}): {verdict} — {out / folder_name / 'summary.md'}")
    studies = all_studies(args.backend, BUILD_CACHE, quiet=args.quiet)
    for st in studies:
        verdict = "ok" if all(f.passed is not False for f in st.figures) else "BOUND NOT MET"
        print(f"safety: {st.title}: {verdict}")
    limits, failed_limits = limit_runs(runs, args.backend, out, args.quiet)
    report = write_report(runs, out, robustness_lines(studies) + limits)
    print(f"wrote {report}")
    failed = [r for r in runs if not r.passed]
    failed_studies = [s for s in studies if any(f.passed is False for f in s.figures)]
    if failed or failed_studies or failed_limits:
        names = [f"{r.scenario.name} ({r.scenario.sensing})" for r in failed]
        names += [s.title for s in failed_studies] + failed_limits
        print(f"{report}: bounds not met in {', '.join(names)}", file=sys.stderr)
        return 1
    return 0


def cmd_examples(args: argparse.Namespace) -> int:
    """Every scenario of ``specs/examples/scenarios/`` on its spec: a folder each, and
    ``EXAMPLES.md`` with each one's verdict."""
    out = Path(args.out)
    scenarios = [load_scenario(p) for p in sorted(Path(args.scenarios).glob("*.yaml"))]
    if not scenarios:
        raise SpecError(
            Location(str(args.scenarios)),
            "--scenarios",
            "no scenario files",
            "a folder of scenario YAML files",
        )
    if args.duration is not None:
        scenarios = [sc.shortened(args.duration) for sc in scenarios]
    lines = [
        "# Example scenarios",
        "",
        "| scenario | spec | title | verdict |",
        "|---|---|---|---|",
    ]
    failed = []
    for k, sc in enumerate(scenarios, start=1):
        label = f"[{k}/{len(scenarios)}] {sc.name} ({args.backend})"
        summary = simulate(None, sc, args.backend, out / sc.name, quiet=args.quiet, label=label)
        verdict = summary.verdict.replace("BOUND NOT MET", "**bound not met**")
        lines.append(
            f"| [{sc.name}]({sc.name}/summary.md) | `{sc.spec.name}` | {sc.title} | {verdict} |"
        )
        print(f"{sc.name}: {_verdict(summary)} — {out / sc.name / 'summary.md'}")
        if not summary.passed:
            failed.append(sc.name)
    index = out / "EXAMPLES.md"
    index.write_text("\n".join([*lines, ""]), encoding="utf-8")
    print(f"wrote {index}")
    if failed:
        print(f"{index}: bounds not met in {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0
