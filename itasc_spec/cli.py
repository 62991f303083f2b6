"""``itasc`` command line: compile, check, inspect; the stages above add their own commands.

The compiler's commands are built here. A higher stage registers its commands on the same
parser through the public hook: ``main(argv, commands=(register, ...))`` (or
:func:`build_parser`), where ``register(subparsers)`` adds subcommands. The runtime's
``simulate`` and ``reproduce`` come so (``runtime.cli``), and the benchmarks' ``bench``
(``benchmarks.step_latency``); the repository's ``cli.py`` registers both, the installed
``itasc`` script the runtime's. Nothing here imports a stage above the compiler.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path

import numpy as np

from itasc_spec.errors import BuildFailure, ItascError, SpecError, raise_errors
from itasc_spec.spec.overrides import mode_overrides

Command = Callable[[argparse.Namespace], int]
Register = Callable[[argparse._SubParsersAction], None]  # type: ignore[type-arg]


def load_model(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """The model of ``args.spec`` with the overrides of ``args.mode`` (see
    :func:`spec_arguments`)."""
    from itasc_spec import load

    return load(args.spec, mode_overrides(args.mode))


def cmd_compile(args: argparse.Namespace) -> int:
    from itasc_spec.backends.registry import backend
    from itasc_spec.backends.staging import check_out

    if args.out:
        check_out(args.out)  # before the work: a bad --out is refused at once
    model = load_model(args)
    _run_checks(model, args.strict)
    out = Path(args.out) if args.out else Path("generated") / model.spec.name
    target = backend(args.target)
    files = target.emit(model, out, target.config(args), build_library=not args.no_build)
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

    model = load_model(args)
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

    model = load_model(args)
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


def spec_arguments(p: argparse.ArgumentParser) -> None:
    """The spec and its ``--mode`` overrides, as every command that loads a spec takes them."""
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


def _target_arguments(p: argparse.ArgumentParser) -> None:
    """``--target`` and the options the backends read, each once, naming its backends."""
    from itasc_spec.backends.registry import BACKENDS, backend

    backends = [b for b in (backend(name) for name in BACKENDS) if b.target]
    p.add_argument("--target", choices=sorted(b.name for b in backends), default="casadi")
    p.add_argument("--out", help="output folder (default generated/NAME)")
    building = ", ".join(b.name for b in backends if b.builds)
    p.add_argument("--no-build", action="store_true", help=f"emit sources only ({building})")
    p.add_argument("--strict", action="store_true", help="fail on well-posedness warnings too")
    added: list[tuple[str, ...]] = []
    for b in backends:
        for option in b.options:
            if option.flags not in added:
                added.append(option.flags)
                users = ", ".join(x.name for x in backends if option in x.options)
                p.add_argument(*option.flags, help=f"{users}: {option.help}", **option.kwargs)


def build_parser(commands: Iterable[Register] = ()) -> argparse.ArgumentParser:
    """The ``itasc`` parser: the compiler's commands, then those each of ``commands`` adds."""
    parser = argparse.ArgumentParser(prog="itasc", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("compile", help="compile a spec into a controller")
    spec_arguments(p)
    _target_arguments(p)
    p.set_defaults(func=cmd_compile)
    p = sub.add_parser(
        "check",
        help="well-posedness at nominal_q: J_f, A, C_y, unconstrained directions, eqs. 27-28",
    )
    spec_arguments(p)
    _q_args(p)
    p.add_argument("--strict", action="store_true", help="exit 2 on warnings too")
    p.set_defaults(func=cmd_check)
    p = sub.add_parser("inspect", help="print each output's mode, compliance, stiffness, damping")
    spec_arguments(p)
    _q_args(p)
    p.set_defaults(func=cmd_inspect)
    for register in commands:
        register(sub)
    return parser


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


def main(argv: Sequence[str] | None = None, commands: Iterable[Register] = ()) -> int:
    """Run the command line ``argv`` with the compiler's commands and ``commands``' (the hook):
    0 on success; 2 for bad input, as one line ``error: file:line:col: key: ...``; 1 for a
    failed build, generator or controller, also one line."""
    args = build_parser(commands).parse_args(argv)
    try:
        with _terminate_raises():
            return int(args.func(args))
    except SpecError as exc:
        for line in exc.lines():  # every independent error, one line each
            print(f"error: {line}", file=sys.stderr)
        return 2
    except BuildFailure as exc:  # the compiler refused generated code: our bug, not the user's
        print(f"error: build failed: {exc.one_line()}", file=sys.stderr)
        return 1
    except ItascError as exc:
        print(f"error: {exc.one_line()}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader went away (`check ... | head`): quietly, as `cat` does
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error at exit either
        return 141
