"""A user's MJCF of the robot (``runtime.mjcf: PATH`` in the spec): for models with meshes,
visuals and tuned contacts that a URDF cannot carry.

The spec's chain joints are matched by name (each a hinge for a revolute joint, a slide for a
prismatic one) and must be the MJCF's first joints, in chain order (dofs 0..n-1: a robot's
MJCF, the scene around it after). What is kept: every body, geometry, contact and joint
parameter of the file (armature, damping, friction loss), its other joints and their actuators
(a gripper). What is replaced: the actuators on the chain joints (by one motor each, limited to
the URDF's ``effort``, with eq. 12 built in by :func:`runtime.plant_model.compile_plant`), the
keyframes (their ``ctrl`` no longer fits), the physics step (the spec's control period). The
spec's ``tip`` is the MJCF's body of that name, or a body the URDF's fixed joints place from the
last chain joint's link; the plant's tip is then checked against the
URDF's forward kinematics (:func:`runtime.plant_build.build_plant`).
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.robots import read_urdf
from itasc_spec.spec.schema import Spec
from runtime.models.urdf_mjcf import FLANGE_SITE, BuiltArm, one_line
from runtime.plant_model import Arm

KEY = "runtime.mjcf"
VALID = "an MJCF file of the spec's robot that MuJoCo loads"
_KINDS = {"revolute": mujoco.mjtJoint.mjJNT_HINGE, "prismatic": mujoco.mjtJoint.mjJNT_SLIDE}


def load_user_mjcf(spec: Spec, override: Path | None, timestep: float) -> BuiltArm:
    """The MjSpec of the spec's ``runtime.mjcf`` (or ``override``) made into the robot's
    plant model; a :class:`SpecError` located at ``runtime.mjcf`` for a file that does not
    load or does not fit the spec's chain."""
    path = override if override is not None else Path(str(spec.runtime.mjcf))
    where = spec.where(KEY) if override is None else Location(str(path))

    def error(what: str, valid: str = VALID) -> SpecError:
        return SpecError(where, KEY, what, valid)

    try:
        model = mujoco.MjSpec.from_file(str(path))
        probe = model.copy().compile()
    except ValueError as exc:
        raise error(f"{path}: MuJoCo cannot load it: {one_line(exc)}") from None
    robot = spec.robot
    chain = [j.name for j in robot.joints]
    names = [probe.joint(i).name for i in range(probe.njnt)]
    missing = [j for j in chain if j not in names]
    if missing:
        raise error(
            f"{path.name} has no joint {', '.join(repr(j) for j in missing)} of the spec's chain",
            f"joints named as the URDF's; the MJCF's: {', '.join(names) or 'none'}",
        )
    for i, info in enumerate(robot.joints):
        jnt = probe.joint(info.name)
        if jnt.type[0] != _KINDS[info.kind]:
            kind = "hinge" if info.kind == "revolute" else "slide"
            raise error(f"joint '{info.name}' of {path.name} is not a {kind}", f"a {kind} joint")
        if int(jnt.dofadr[0]) != i:
            raise error(
                f"the spec's joints are not the first joints of {path.name} in chain order "
                f"('{info.name}' is dof {int(jnt.dofadr[0])}, not {i})",
                f"the robot's joints first, in the order {', '.join(chain)}",
            )
    for actuator in list(model.actuators):
        if actuator.trntype == mujoco.mjtTrn.mjTRN_JOINT and actuator.target in chain:
            model.delete(actuator)
    for key in list(model.keys):
        model.delete(key)
    model.option.timestep = timestep
    for info in robot.joints:
        motor = model.add_actuator()
        motor.name = f"motor_{info.name}"
        motor.target = info.name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear = [1.0, 0, 0, 0, 0, 0]
        if math.isfinite(info.effort) and info.effort > 0:
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = [-info.effort, info.effort]
        else:
            motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
    site = _tip_body(model, spec).add_site()
    site.name = FLANGE_SITE
    site.size = [0.01, 0.0, 0.0]
    site.rgba = [0.0, 0.6, 1.0, 1.0]
    return BuiltArm(model, Arm(tuple(chain), robot.tip, FLANGE_SITE))


def _tip_body(model: mujoco.MjSpec, spec: Spec) -> mujoco.MjsBody:
    """The body of the spec's tip: the MJCF's of that name, else a new massless body on the
    body of the last chain joint, at the URDF's fixed transform from that joint's link."""
    robot = spec.robot
    if robot.tip in {b.name for b in model.bodies}:
        return model.body(robot.tip)
    urdf = read_urdf(Path(robot.urdf))
    offset = np.eye(4)
    for joint in reversed(urdf.chain(robot.tip)):
        if joint.kind != "fixed":
            break
        offset = joint.origin @ offset
    body = model.joint(robot.joints[-1].name).parent.add_body()
    body.name = robot.tip
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(offset[:3, :3]).ravel())
    body.pos, body.quat = list(offset[:3, 3]), list(quat)
    return body
