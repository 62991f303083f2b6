"""Build the plant for a spec's robot (:func:`runtime.plant.make_plant` calls :func:`build_plant`).

The KUKA LWR 4+ with its tip at the flange is :class:`~runtime.plant.LwrPlant` (``models/lwr.xml``,
unchanged); every other robot is built from its URDF or the spec's ``runtime.mjcf``.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import mujoco

from itasc_spec.errors import SpecError
from itasc_spec.model import Model
from itasc_spec.spec.schema import Spec
from runtime.environment import Surface, surface_editor
from runtime.models.build_lwr_mjcf import TIMESTEP as LWR_TIMESTEP
from runtime.plant import SENSING, LwrPlant, Plant
from runtime.plant_model import FLANGE_BODY


class PlantWarning(UserWarning):
    """Something the plant had to make up (a mesh that cannot be found, ...): one line."""


def build_plant(
    model: Model | Spec,
    environment: tuple[Surface, ...],
    sensing: str,
    mjcf: Path | str | None,
) -> Plant:
    """See :func:`runtime.plant.make_plant`."""
    spec = model.spec if isinstance(model, Model) else model
    if sensing not in SENSING:
        raise SpecError(
            spec.where("runtime"), "sensing", f"unknown sensing '{sensing}'", ", ".join(SENSING)
        )
    robot = spec.robot
    period = spec.control.period
    edit_env = surface_editor(spec, environment, period) if environment else None
    if robot.urdf_name == "lwr" and robot.tip == FLANGE_BODY and mjcf is None:

        def extra(s: mujoco.MjSpec) -> None:
            if period != LWR_TIMESTEP:
                s.option.timestep = period
            if edit_env is not None:
                edit_env(s)

        needed = period != LWR_TIMESTEP or edit_env is not None
        tool = None if robot.tool is None else robot.tool.matrix()
        plant: Plant = LwrPlant(tool=tool, sensing=sensing, extra=extra if needed else None)
    else:
        raise SpecError(
            robot.loc,
            "robot",
            "the simulated plant is the KUKA LWR 4+ (other robots: not yet)",
            "urdf: lwr, tip: lwr_link_ee",
        )
    for line in plant.warnings:
        warnings.warn(PlantWarning(line), stacklevel=3)
    return plant
