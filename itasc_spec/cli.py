"""``itasc`` command line: compile, inspect (and the runtime's commands once installed)."""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import numpy as np

from itasc_spec.errors import BuildFailure, Location, SpecError, raise_errors

Command = Callable[[argparse.Namespace], int]


def _modes(values: Sequence[str] | None) -> dict[str, str]:
    """``--mode h=force --mode theta=impedance:0.5`` → {"h": "force", ...}."""
    out: dict[str, str] = {}
    for item in values or ():
        name, sep, mode = item.partition("=")
        if not sep or not name or not mode:
            raise SpecError(
                Location("<command line>"),
                f"--mode {item}",
                "expected OUTPUT=MODE",
                "e.g. h=force, cyl.theta=impedance:0.8, joint:lwr_joint_1=position",
            )
        out[name] = mode
    return out


def _load(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    from itasc_spec import load

    return load(args.spec, _modes(args.mode))


def cmd_compile(args: argparse.Namespace) -> int:
    from itasc_spec.backends.registry import TARGETS
    from itasc_spec.backends.staging import check_out

    if args.out:
        check_out(args.out)  # before the work: a bad --out is refused at once
    model = _load(args)
    _run_checks(model, args.strict)
    out = Path(args.out) if args.out else Path("generated") / model.spec.name
    files = TARGETS[args.target](model, out, args)
    for f in files:
        print(f"wrote {f}")
    return 0


def _run_checks(model, strict: bool) -> None:  # type: ignore[no-untyped-def]
    """Well-posedness checks before emitting: warnings to stderr, errors (``--strict``: also
    warnings) stop with the usual one-line SpecError."""
    from itasc_spec.diagnostics import check_model, print_findings

    report = check_model(model)
    failing = report.failures(strict)
    print_findings([f for f in report.warnings if f not in failing], sys.stderr, ("warning",))
    raise_errors(f.as_error() for f in failing)


def cmd_check(args: argparse.Namespace) -> int:
    from itasc_spec.diagnostics import check_model, format_report, parse_q

    model = _load(args)
    if args.q_csv is not None:
        from itasc_spec.diagnostics import path

        along = path.check_path(model, path.read_q_csv(model, args.q_csv))
        print(path.format_path_report(model, along))
        sys.stdout.flush()
        raise_errors(f.as_error() for f in along.failures(args.strict))
        return 0
    report = check_model(model, parse_q(model, args.q))
    print(format_report(report))
    sys.stdout.flush()
    raise_errors(f.as_error() for f in report.failures(args.strict))
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    from itasc_spec.diagnostics import parse_q
    from itasc_spec.diagnostics.report import analysis_table
    from itasc_spec.model.analysis import analyse_rows

    model = _load(args)
    if args.q_csv is not None:
        from itasc_spec.diagnostics import path

        print("\n".join(path.inspect_path(model, path.read_q_csv(model, args.q_csv))))
        return 0
    inputs = model.default_inputs(parse_q(model, args.q))
    out = model.analysis_function()(**inputs)
    c_y = np.asarray(out["C_y"])
    rows = analyse_rows(model.rows, c_y, inputs["w"], inputs["kp"])
    spec = model.spec
    print(f"spec {spec.name} ({spec.source}), sha256 {spec.sha256[:12]}")
    q_text = np.round(inputs["q"], 4).tolist()
    print(f"robot {spec.robot.urdf_name}, tip {spec.robot.tip}, q = {q_text}")
    chi = np.asarray(out["chi_f"]).ravel()
    for ti, task in enumerate(spec.loop_tasks):
        vals = ", ".join(f"{c} = {chi[6 * ti + k]:.4f}" for k, c in enumerate(task.coords))
        print(f"task {task.name}: {task.o1} → {task.o2}; {vals}")
    for line in analysis_table(rows, equations=True):
        print(line)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    try:
        bench = importlib.import_module("benchmarks.step_latency")
    except ImportError:
        print(
            "error: bench needs the repository's benchmarks/ (run from its root)", file=sys.stderr
        )
        return 2
    return int(bench.run_from_args(args, _modes(args.mode)))


def _piece_size(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got '{text}'")
    return value


def _spec_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("spec", help="path to the YAML task spec")
    p.add_argument(
        "--mode",
        action="append",
        metavar="OUTPUT=MODE",
        help="override an output's mode without editing the spec: position, force or "
        "impedance:W (OUTPUT is a coordinate, task.coordinate or joint:NAME); repeatable",
    )


def _q_args(p: argparse.ArgumentParser) -> None:
    where = p.add_mutually_exclusive_group()
    where.add_argument("--q", type=float, nargs="+", help="joint configuration (default nominal_q)")
    where.add_argument(
        "--q-csv",
        metavar="FILE",
        help="along the configurations of a CSV, one per line (n joint values [rad|m], in "
        "the robot's order or that of a header line of joint names): every finding with the "
        "lines it occurs at, and the range of eqs. 27/28",
    )


def build_parser() -> argparse.ArgumentParser:
    from itasc_spec.backends.registry import TARGETS

    parser = argparse.ArgumentParser(prog="itasc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("compile", help="compile a spec into a controller")
    _spec_args(p)
    p.add_argument("--target", choices=sorted(TARGETS), default="casadi")
    p.add_argument("--out", help="output folder (default generated/NAME)")
    p.add_argument("--no-build", action="store_true", help="emit sources only (c, fmu)")
    p.add_argument("--strict", action="store_true", help="fail on well-posedness warnings too")
    p.add_argument(
        "--piece-size",
        type=_piece_size,
        metavar="N",
        help="c, fmu: cut the kernel into pieces of about N instructions that compile in "
        "parallel (default 1000; 0: one function)",
    )
    p.add_argument(
        "--precision",
        choices=("double", "float"),
        help="c: the C type of the controller's numbers (default double; float for an FPU "
        "without double precision, e.g. a Cortex-M4F)",
    )
    p.add_argument(
        "--footprint",
        action="store_true",
        help="c: also compile the library for the host, a Cortex-M7 and a Cortex-M4F (these "
        "two when arm-none-eabi-gcc is installed) and record each build's text/data/bss, "
        "worst stack path and struct sizes in manifest.json",
    )
    p.set_defaults(func=cmd_compile)
    p = sub.add_parser(
        "check",
        help="well-posedness at nominal_q: J_f, A, C_y, unconstrained directions, eqs. 27-28",
    )
    _spec_args(p)
    _q_args(p)
    p.add_argument("--strict", action="store_true", help="exit 2 on warnings too")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("inspect", help="print each output's mode, compliance, stiffness, damping")
    _spec_args(p)
    _q_args(p)
    p.set_defaults(func=cmd_inspect)
    p = sub.add_parser(
        "bench", help="step latency: generated C vs Python loader, CasADi, reference"
    )
    _spec_args(p)
    p.add_argument("--steps", type=int, default=100_000, help="C-loop steps (default 100000)")
    p.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    p.set_defaults(func=cmd_bench)
    for register in _extensions():
        register(sub)
    return parser


def _extensions() -> list[Callable[[argparse._SubParsersAction], None]]:  # type: ignore[type-arg]
    """Subcommands contributed by other stages (runtime, benchmarks) when they are importable."""
    found: list[Callable[[argparse._SubParsersAction], None]] = []  # type: ignore[type-arg]
    try:
        from runtime.cli import register as runtime_register
    except ImportError:
        pass
    else:
        found.append(runtime_register)
    return found


@contextlib.contextmanager
def _terminate_raises() -> Iterator[None]:
    """SIGTERM raises SystemExit(143) in the main thread, as SIGINT raises KeyboardInterrupt, so
    that a compile cleans up its staging folder (and its compiler processes) before it ends."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def terminate(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with _terminate_raises():
            return int(args.func(args))
    except SpecError as exc:
        for line in exc.lines():  # every independent error, one line each
            print(f"error: {line}", file=sys.stderr)
        return 2
    except BuildFailure as exc:  # the compiler refused generated code: our bug, not the user's
        print(f"error: build failed: {' '.join(str(exc).splitlines())}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
