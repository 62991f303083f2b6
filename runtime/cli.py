"""The runtime's subcommands of ``itasc``, registered on the compiler's parser through its hook
(:func:`itasc_spec.cli.main`) without importing MuJoCo or matplotlib: the heavy modules load
only when a runtime command actually runs. :func:`main` is the ``itasc`` script."""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Callable, Sequence

from itasc_spec import cli
from itasc_spec.backends.registry import BACKENDS
from runtime.scenario import EXAMPLE_SCENARIOS, SENSING


def _lazy(name: str, module: str = "commands") -> Callable[[argparse.Namespace], int]:
    def run(args: argparse.Namespace) -> int:
        import importlib

        with warnings.catch_warnings():
            warnings.showwarning = _one_line  # the plant's warnings: "warning: ...", stderr
            return int(getattr(importlib.import_module(f"runtime.{module}"), name)(args))

    return run


def _quiet(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--quiet",
        action="store_true",
        help="no progress on stderr (also when stderr is not a terminal)",
    )


def _one_line(message: Warning | str, category: type[Warning], *args: object, **kw: object) -> None:
    print(f"warning: {message}", file=sys.stderr)


def register(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "simulate",
        help="run a scenario on a spec's controller in simulation: "
        "log, figures, summary.md with each metric and its bound",
    )
    p.add_argument("spec", nargs="?", help="the task spec (default: the one the scenario names)")
    p.add_argument(
        "--mode",
        action="append",
        metavar="OUTPUT=MODE",
        help="override an output's mode (after the scenario's modes); repeatable",
    )
    p.add_argument("--scenario", metavar="FILE", help="the scenario file (docs/scenarios.md)")
    p.add_argument(
        "--experiment", metavar="N", help="Table I's experiment N (specs/experiments/expN.yaml)"
    )
    p.add_argument("--backend", choices=BACKENDS, default="casadi")
    p.add_argument("--out", help="output folder (default runs/NAME)")
    p.add_argument("--sensing", choices=SENSING, help="override the scenario's τ_ext sensing")
    p.add_argument("--duration", type=float, help="cut the scenario at this time [s]")
    p.add_argument(
        "--limits",
        choices=("on", "off"),
        help="override the spec's solver.limits (off: eq. 8 without the joint limit handling)",
    )
    p.add_argument("--render", action="store_true", help="also write a few rendered frames")
    p.add_argument(
        "--animate", action="store_true", help="also write animation.gif of the run (slow)"
    )
    _quiet(p)
    p.set_defaults(func=_lazy("cmd_simulate"))
    p = sub.add_parser(
        "plant", help="what the simulator makes of a spec's robot (joints, limits, warnings)"
    )
    p.add_argument("spec", help="path to the YAML task spec")
    p.add_argument("--mjcf", help="an MJCF of the robot instead of the spec's runtime.mjcf")
    p.add_argument("--render", metavar="FILE.png", help="draw the robot at nominal_q")
    p.set_defaults(func=_lazy("cmd_plant", "plant_info"))
    p = sub.add_parser(
        "reproduce", help="run Table I's experiments and the safety studies, write REPORT.md"
    )
    p.add_argument("--out", default="runs")
    p.add_argument("--backend", choices=BACKENDS, default="casadi")
    _quiet(p)
    p.set_defaults(func=_lazy("cmd_reproduce"))
    p = sub.add_parser("examples", help="run every example scenario, write EXAMPLES.md")
    p.add_argument(
        "--scenarios",
        default=str(EXAMPLE_SCENARIOS),
        metavar="DIR",
        help="a folder of scenario files (default specs/examples/scenarios)",
    )
    p.add_argument("--out", default="runs/examples")
    p.add_argument("--backend", choices=BACKENDS, default="c")
    p.add_argument("--duration", type=float, help="cut every scenario at this time [s]")
    _quiet(p)
    p.set_defaults(func=_lazy("cmd_examples"))


def main(argv: Sequence[str] | None = None) -> int:
    """``itasc``: the compiler's commands and the runtime's."""
    return cli.main(argv, commands=(register,))
