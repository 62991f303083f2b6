"""The MuJoCo model of a simulated arm: a model of the robot (the LWR's ``models/lwr.xml``, one
built from a URDF by :mod:`runtime.models.urdf_mjcf`, or a user's MJCF) compiled with the joint
impedance of eq. 12 built into its motors, a net contact-force sensor, the massless body where
external wrenches act, a stylus to the spec's tool point and the environment's surfaces (see
:mod:`runtime.plant` and :mod:`runtime.environment`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

MODEL_PATH = Path(__file__).resolve().parent / "models" / "lwr.xml"
JOINT_NAMES: tuple[str, ...] = tuple(f"lwr_joint_{i}" for i in range(1, 8))
FLANGE_BODY = "lwr_link_ee"
FLANGE_SITE = "ee_site"
TABLE_GEOM = "table"
TOOL_SITE = "tool_site"
TOOL_RADIUS = 0.01  # [m], the stylus added for a spec's tool
WRENCH_BODY = "wrench_point"  # massless, welded to the flange at the tool point (or flange)
CONTACT_SENSOR = "arm_contact_force"  # net contact force the arm exerts, world axes
_NETFORCE = 3  # contact sensor reduction: all matching contacts as one net force


@dataclass(frozen=True)
class Arm:
    """The parts of a MuJoCo model that are the controlled arm: its joints in chain order (the
    spec's, each a hinge or slide with one motor; MuJoCo dofs 0..n-1), the body of the spec's
    tip (the flange) and a site at the tip frame."""

    joints: tuple[str, ...]
    flange_body: str
    flange_site: str


LWR_ARM = Arm(JOINT_NAMES, FLANGE_BODY, FLANGE_SITE)

Editor = Callable[[mujoco.MjSpec], None]


def compile_plant(
    source: Path | mujoco.MjSpec,
    tool: FloatArray | None,
    arm: Arm = LWR_ARM,
    extra: Editor | None = None,
) -> mujoco.MjModel:
    """The MJCF at ``source`` (a file or an MjSpec) with eq. 12 built into the motors of
    ``arm``'s joints, and a stylus to ``tool`` (4×4 in the flange frame) if given; ``extra``
    edits the spec last (the environment's surfaces), before it is compiled."""
    spec = mujoco.MjSpec.from_file(str(source)) if isinstance(source, Path) else source
    arm_joints = set(arm.joints)
    # eq. 12's g(q), computed by MuJoCo: gravity compensation of every body the arm moves, added
    # to the actuator torque (actuatorgravcomp) so that the torque limits clip τ including g(q)
    for b in subtree(spec.joint(arm.joints[0]).parent):
        b.gravcomp = 1.0
    for a in spec.actuators:
        if a.trntype != mujoco.mjtTrn.mjTRN_JOINT or a.target not in arm_joints:
            continue  # Plant checks that the arm's joints have one motor each
        joint = spec.joint(a.target)
        lo, hi = float(a.ctrlrange[0]), float(a.ctrlrange[1])
        limited = a.ctrllimited != mujoco.mjtLimited.mjLIMITED_FALSE and lo < hi
        joint.actgravcomp = True
        joint.actfrclimited = (
            mujoco.mjtLimited.mjLIMITED_TRUE if limited else mujoco.mjtLimited.mjLIMITED_FALSE
        )
        joint.actfrcrange = [lo, hi] if limited else [0.0, 0.0]
        # the motor becomes a joint impedance servo; gains are set at run time
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE
        a.dyntype = mujoco.mjtDyn.mjDYN_NONE
        a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        a.gainprm = [0.0] * len(a.gainprm)
        a.biasprm = [0.0] * len(a.biasprm)
    # the net contact force between the arm and everything else, computed by MuJoCo in mj_step
    # (world axes; the force the arm exerts, so the force on the arm is its negative)
    sensor = spec.add_sensor()
    sensor.name = CONTACT_SENSOR
    sensor.type = mujoco.mjtSensor.mjSENS_CONTACT
    sensor.objtype = mujoco.mjtObj.mjOBJ_XBODY  # the subtree of the arm's first moving body
    sensor.objname = spec.joint(arm.joints[0]).parent.name
    sensor.intprm = [1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), _NETFORCE, 1]
    # a massless body at the point where external wrenches act (xfrc_applied acts at a body's
    # centre of mass): MuJoCo maps the wrench to joint torques itself, in mj_step
    body = spec.body(arm.flange_body)
    point = body.add_body()
    point.name = WRENCH_BODY
    point.pos = list(tool[:3, 3]) if tool is not None else list(spec.site(arm.flange_site).pos)
    point.explicitinertial = True
    point.mass, point.ipos, point.inertia = 0.0, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    if tool is not None:
        _add_tool(body, tool)
    if extra is not None:
        extra(spec)
    return spec.compile()


def _add_tool(body: mujoco.MjsBody, tool: FloatArray) -> None:
    """A stylus from the flange to the tool point (its rounded end touching the point, so
    contacts act there) and the site ``tool_site`` at the tool pose."""
    tip = tool[:3, 3]
    length = float(np.linalg.norm(tip))
    if length > 2 * TOOL_RADIUS:
        geom = body.add_geom()
        geom.name = "tool_geom"
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [TOOL_RADIUS, 0.0, 0.0]
        geom.fromto = [0.0, 0.0, 0.0, *(tip * (1.0 - TOOL_RADIUS / length))]
        geom.contype, geom.conaffinity, geom.group = 1, 0, 1  # as class "robot"
        geom.rgba = [0.2, 0.2, 0.2, 1.0]
    site = body.add_site()
    site.name = TOOL_SITE
    site.pos = list(tip)
    if not np.array_equal(tool[:3, :3], np.eye(3)):  # the tool's axes (tool_rotation())
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, np.ascontiguousarray(tool[:3, :3]).ravel())
        site.quat = list(quat)
    site.size = [0.008, 0.0, 0.0]


def subtree(body: mujoco.MjsBody) -> list[mujoco.MjsBody]:
    """``body`` and every body below it."""
    out = [body]
    for child in body.bodies:
        out += subtree(child)
    return out
