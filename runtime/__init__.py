"""Runtime: the spec's robot simulated in MuJoCo, driven by its generated controller through a
scenario (docs/scenarios.md). ``runtime.simulate(spec_or_model, scenario, backend="c")`` runs
one and returns its :class:`~runtime.loop.RunLog`; ``runtime.load_scenario(path)`` reads one.
Both load MuJoCo only when first used."""

from __future__ import annotations

import os
from typing import Any

# headless rendering; must be chosen before mujoco is first imported
os.environ.setdefault("MUJOCO_GL", "egl")

__all__ = ["load_scenario", "simulate"]


def __getattr__(name: str) -> Any:
    if name == "simulate":
        from runtime.api import simulate

        return simulate
    if name == "load_scenario":
        from runtime.scenario_read import load_scenario

        return load_scenario
    raise AttributeError(f"module 'runtime' has no attribute {name!r}")
