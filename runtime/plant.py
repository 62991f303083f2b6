"""The simulated plant the runtime drives: :func:`make_plant` builds it for any serial arm a
spec names, :class:`LwrPlant` is the KUKA LWR 4+ of the paper (``models/lwr.xml``, its table).

The plant itself (eq. 12 inside MuJoCo, the LWR-like sensing, applied wrenches, contacts) is
:class:`runtime.plant_arm.Plant`; the models are built by :mod:`runtime.plant_build`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from itasc_spec.spec.schema import RobotSpec
from runtime.plant_arm import SENSING, Plant
from runtime.plant_model import (
    FLANGE_BODY,
    FLANGE_SITE,
    JOINT_NAMES,
    LWR_ARM,
    MODEL_PATH,
    TABLE_GEOM,
    compile_plant,
)

if TYPE_CHECKING:
    from itasc_spec.model import Model
    from itasc_spec.spec.schema import Spec
    from runtime.environment import Surface

__all__ = [
    "FLANGE_BODY",
    "FLANGE_SITE",
    "JOINT_NAMES",
    "MODEL_PATH",
    "SENSING",
    "LwrPlant",
    "Plant",
    "make_plant",
]


class LwrPlant(Plant):
    """The KUKA LWR 4+ of ``models/lwr.xml`` (the paper's set-up: the table, the floor) under
    joint impedance control. Its joints are ``JOINT_NAMES``, the flange is the site ``ee_site``
    on body ``lwr_link_ee`` (the URDF's tip link). Its table is a surface a scenario can take
    away (``{surface: table, kind: remove}``)."""

    OWN_SURFACES: ClassVar[dict[str, str]] = {"table": TABLE_GEOM}

    @classmethod
    def for_robot(cls, robot: RobotSpec) -> LwrPlant:
        """The plant for a spec's robot: its ``tool`` pose (if any) becomes the stylus."""
        return cls(tool=None if robot.tool is None else robot.tool.matrix())

    def __init__(
        self,
        model_path: Path | str = MODEL_PATH,
        tool: npt.ArrayLike | None = None,
        sensing: str = "estimated",
        extra: Callable[[mujoco.MjSpec], None] | None = None,
    ) -> None:
        """``tool``: optional 4×4 pose of a tool point in the flange frame (the spec's
        ``robot.tool``). A stylus is then added from the flange to that point (its rounded end
        touching the point, so contacts act there), with a site ``tool_site``; external wrenches
        are applied at the tool point. ``extra`` edits the model before it is compiled (the
        environment's surfaces)."""
        tool_pose = None if tool is None else np.asarray(tool, float)
        model = compile_plant(Path(model_path), tool_pose, LWR_ARM, extra)
        super().__init__(model, LWR_ARM, tool is not None, sensing, 1, str(model_path))

    @property
    def table_top_z(self) -> float:
        """World height [m] of the table's top face."""
        g = self.model.geom(TABLE_GEOM)
        return float(g.pos[2] + g.size[2])


def make_plant(
    model: Model | Spec,
    environment: Sequence[Surface] = (),
    sensing: str = "estimated",
    mjcf: Path | str | None = None,
) -> Plant:
    """The simulated plant for a spec's robot, in an environment: what the runtime drives.

    - ``model``: the :class:`~itasc_spec.model.Model` (or its ``Spec``) whose robot to simulate.
      The KUKA LWR 4+ (``urdf: lwr``) is the generated ``models/lwr.xml`` with the paper's table
      (:class:`LwrPlant`, the same numbers as always); any other serial arm is built from the
      spec's URDF (:mod:`runtime.models.urdf_mjcf`: collision meshes, or primitives or capsules
      along the links where meshes cannot be found, with a warning), or from the MJCF the spec
      names in ``runtime.mjcf`` (joints matched by name). Either way: one motor per joint of
      the spec's chain running eq. 12 with the spec's ``joint_stiffness`` (set by
      :meth:`Plant.set_joint_impedance`), gravity compensation, torque limits from the URDF's
      ``effort``, the spec's ``tool`` as a stylus with the site where applied wrenches act,
      the base at ``robot.base``, the physics step the spec's ``control.period`` (``dt``).
    - ``environment``: :class:`~runtime.environment.Surface` objects: spec objects that are
      contact surfaces (a plane, box, cylinder or sphere at the object's pose), compliant along
      the object's compliant directions with the stiffness the spec states, times the
      surface's ``compliance_scale`` (the true environment vs the modelled one), with its
      friction.
    - ``sensing``: what :meth:`Plant.sense` reports, ``"estimated"`` (the LWR-like estimate
      g − τ_measured) or ``"true"`` (the true external torques); both are always available as
      :meth:`Plant.tau_ext_estimated` and :meth:`Plant.tau_ext_true`.
    - ``mjcf``: an MJCF file to use instead of the spec's ``runtime.mjcf`` (or its URDF).

    Bad input (an unknown object, an MJCF that does not load or lacks a joint of the spec's
    chain, frames that do not match the URDF's) raises a :class:`~itasc_spec.errors.SpecError`
    located at the key that names it. What had to be made up is in :attr:`Plant.warnings` (and
    issued as :class:`~runtime.plant_build.PlantWarning`).
    """
    from runtime.plant_build import build_plant

    return build_plant(model, tuple(environment), sensing, mjcf)
