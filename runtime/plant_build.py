"""Build the plant for a spec's robot (:func:`runtime.plant.make_plant` calls :func:`build_plant`).

The KUKA LWR 4+ with its tip at the flange is :class:`~runtime.plant.LwrPlant` (``models/lwr.xml``,
unchanged); every other robot is built from its URDF or the spec's ``runtime.mjcf``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import mujoco
import numpy as np

from itasc_spec.errors import SpecError
from itasc_spec.model import Model
from itasc_spec.spec.schema import Spec
from runtime.environment import Surface, surface_editor
from runtime.models.build_lwr_mjcf import TIMESTEP as LWR_TIMESTEP
from runtime.models.urdf_mjcf import ModelError, build_arm
from runtime.plant import SENSING, LwrPlant, Plant
from runtime.plant_model import FLANGE_BODY, Editor, compile_plant

MAX_PHYSICS_STEP = 0.002  # [s]: a longer control period is cut into substeps of at most this
# the plant's tip against the URDF's forward kinematics: beyond these it is another robot
FRAME_ERROR = (0.01, 0.05)  # [m], [rad]
FRAME_WARNING = (1e-4, 1e-3)  # [m], [rad]: beyond these, a model error the run includes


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
    if sensing not in SENSING:  # a scenario checks its own, located
        raise ValueError(f"sensing must be one of {', '.join(SENSING)}; got {sensing!r}")
    robot = spec.robot
    period = spec.control.period
    edit_env = surface_editor(spec, environment) if environment else None
    if is_lwr(spec, mjcf):

        def extra(s: mujoco.MjSpec) -> None:
            if period != LWR_TIMESTEP:
                s.option.timestep = period
            if edit_env is not None:
                edit_env(s)

        needed = period != LWR_TIMESTEP or edit_env is not None
        tool = None if robot.tool is None else robot.tool.matrix()
        plant: Plant = LwrPlant(tool=tool, sensing=sensing, extra=extra if needed else None)
    else:
        plant = _generic(spec, edit_env, sensing, mjcf)
    for line in plant.warnings:
        warnings.warn(PlantWarning(line), stacklevel=3)
    return plant


def is_lwr(spec: Spec, mjcf: Path | str | None = None) -> bool:
    """The spec's robot is the paper's KUKA LWR 4+ (:class:`LwrPlant`, its own table)."""
    return spec.robot.urdf_name == "lwr" and spec.robot.tip == FLANGE_BODY and mjcf is None


def own_surfaces(spec: Spec) -> tuple[str, ...]:
    """The surfaces of the plant's own model a scenario can name (a fault can take them away),
    besides its ``environment.surfaces``: the LWR's table."""
    return tuple(LwrPlant.OWN_SURFACES) if is_lwr(spec) else ()


def _generic(
    spec: Spec,
    edit_env: Editor | None,
    sensing: str,
    mjcf: Path | str | None,
) -> Plant:
    """A robot from its URDF (or the MJCF of ``runtime.mjcf`` / ``mjcf``)."""
    robot = spec.robot
    period = spec.control.period
    substeps = max(1, math.ceil(period / MAX_PHYSICS_STEP - 1e-9))
    timestep = period / substeps
    if mjcf is None and spec.runtime.mjcf is None:
        try:
            built = build_arm(robot, timestep)
        except ModelError as exc:
            raise SpecError(
                spec.where("robot.urdf"), "robot.urdf", str(exc), "a URDF MuJoCo reads"
            ) from None
        where = "robot.urdf"
    else:
        from runtime.models.user_mjcf import load_user_mjcf

        built = load_user_mjcf(spec, Path(mjcf) if mjcf is not None else None, timestep)
        where = "runtime.mjcf"
    tool = None if robot.tool is None else robot.tool.matrix()
    model = compile_plant(built.spec, tool, built.arm, edit_env)
    plant = Plant(model, built.arm, tool is not None, sensing, substeps, robot.urdf)
    plant.warnings += built.warnings
    _check_frames(spec, plant, where)
    return plant


def urdf_tip_pose(spec: Spec, q: np.ndarray) -> np.ndarray:
    """The world pose (4×4) of the spec's tip at ``q`` by the URDF's forward kinematics."""
    from itasc_spec.robots import read_urdf

    urdf = read_urdf(Path(spec.robot.urdf))
    T = spec.robot.base.matrix()
    k = 0
    for joint in urdf.chain(spec.robot.tip):
        motion = np.eye(4)
        if joint.kind == "revolute":
            rot = np.zeros(9)
            quat = np.zeros(4)
            mujoco.mju_axisAngle2Quat(quat, joint.axis, float(q[k]))
            mujoco.mju_quat2Mat(rot, quat)
            motion[:3, :3] = rot.reshape(3, 3)
        elif joint.kind == "prismatic":
            motion[:3, 3] = joint.axis * q[k]
        k += joint.kind != "fixed"
        T = T @ joint.origin @ motion
    return T


def _frame_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Position [m] and rotation [rad] between two poses."""
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1.0) / 2.0
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), float(np.arccos(np.clip(cos, -1.0, 1.0)))


def check_configurations(spec: Spec, count: int = 4) -> list[np.ndarray]:
    """``nominal_q`` and ``count - 1`` pseudo-random configurations within the joint limits."""
    joints = spec.robot.joints
    lo = np.array([max(j.lower, -math.pi) for j in joints])
    hi = np.array([min(j.upper, math.pi) for j in joints])
    rng = np.random.default_rng(1)
    return [np.array(spec.robot.nominal_q)] + [rng.uniform(lo, hi) for _ in range(count - 1)]


def _check_frames(spec: Spec, plant: Plant, where: str) -> None:
    """The plant's tip frame is the URDF's (the controller's) at a few configurations: an error
    beyond ``FRAME_ERROR``, a warning beyond ``FRAME_WARNING``."""
    found = [
        (_frame_error(plant.tip_pose(q), urdf_tip_pose(spec, q)), q)
        for q in check_configurations(spec)
    ]
    _, q_worst = max(found, key=lambda e: e[0][0] / FRAME_ERROR[0] + e[0][1] / FRAME_ERROR[1])
    worst = (max(e[0][0] for e in found), max(e[0][1] for e in found))
    what = (
        f"the simulated tip '{spec.robot.tip}' is {1000 * worst[0]:.3g} mm and "
        f"{math.degrees(worst[1]):.3g}° from the URDF's"
        f" (at q = {np.array2string(q_worst, precision=3, separator=', ')})"
    )
    if worst[0] > FRAME_ERROR[0] or worst[1] > FRAME_ERROR[1]:
        raise SpecError(
            spec.where(where), where, what, "a model of the same robot, the same frames"
        )
    if worst[0] > FRAME_WARNING[0] or worst[1] > FRAME_WARNING[1]:
        plant.warnings.append(f"{spec.where(where)}: {what}: the run includes this model error")
