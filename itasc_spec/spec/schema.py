"""The validated spec: frozen dataclasses, the IR between the loader and the model."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

from itasc_spec.errors import Location
from itasc_spec.geometry import pose_matrix


class Mode(enum.Enum):
    """Output mode; its weight w of eq. 24 is 0, in (0, 1) or 1."""

    POSITION = "position"
    IMPEDANCE = "impedance"
    FORCE = "force"


class PrimitiveType(enum.Enum):
    """A one-DOF VKC transform, applied in the local frame of the previous one."""

    TRANS_X = "trans_x"
    TRANS_Y = "trans_y"
    TRANS_Z = "trans_z"
    ROT_X = "rot_x"
    ROT_Y = "rot_y"
    ROT_Z = "rot_z"

    @property
    def is_rotation(self) -> bool:
        return self.value.startswith("rot")

    @property
    def axis(self) -> int:
        """0, 1, 2 for x, y, z."""
        return "xyz".index(self.value[-1])


@dataclass(frozen=True)
class Pose:
    """``{xyz, rpy}`` as in URDF: R = Rz(yaw) Ry(pitch) Rx(roll)."""

    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The 4×4 homogeneous transform, with near-exact 0/±1 entries snapped."""
        return pose_matrix(self.xyz, self.rpy)


@dataclass(frozen=True)
class JointInfo:
    """A movable joint on the robot chain, as read from the URDF."""

    name: str
    kind: str  # "revolute" or "prismatic" (continuous is revolute without limits)
    lower: float
    upper: float
    effort: float
    velocity: float = float("inf")  # [rad/s|m/s] the URDF's or robot.velocity_limits; inf: none
    acceleration: float = float("inf")  # [rad/s²|m/s²] robot.acceleration_limits; inf: none
    margin: float = 0.0  # [rad|m] robot.position_margins: kept from each position limit


@dataclass(frozen=True)
class RobotSpec:
    urdf: str  # resolved path of the URDF file
    urdf_name: str  # as written in the spec (e.g. "lwr")
    tip: str
    tool: Pose | None
    base: Pose
    joints: tuple[JointInfo, ...]
    joint_stiffness: tuple[float, ...]  # K_q [N·m/rad] (eq. 12)
    nominal_q: tuple[float, ...]
    links: tuple[str, ...]  # every link of the URDF
    loc: Location


@dataclass(frozen=True)
class ObjectSpec:
    name: str
    pose: Pose
    compliance: tuple[tuple[float, ...], ...]  # 6×6, wrench → twist, in the object frame
    loc: Location


@dataclass(frozen=True)
class Primitive:
    type: PrimitiveType
    coord: str
    loc: Location


def output_name(coord: str | None, joint: str | None) -> str:
    """An output's own name: its coordinate, or ``joint:NAME`` (as ``--mode`` and experiments
    name it; ``task.NAME`` when a coordinate name is not unique)."""
    return coord if coord is not None else f"joint:{joint}"


@dataclass(frozen=True)
class OutputSpec:
    """One output row: a feature coordinate (``coord``) or a robot joint (``joint``)."""

    task: str
    coord: str | None
    joint: str | None
    mode: Mode
    weight: float  # w of eq. 24
    kp: float  # [1/s]
    conflict_weight: float
    loc: Location
    # the search distance of a force-controlled approach [m|rad]: the force branch of eq. 25
    # moves y at most this far from y_d (None: no bound; docs/spec.md, CONTACT_LOST)
    travel: float | None = None
    # where the set-point y_d may lie [m|rad] (None: the range derived from the robot); a step
    # whose y_d is outside is held (IMPLAUSIBLE_SETPOINT)
    range: tuple[float, float] | None = None

    @property
    def name(self) -> str:
        return output_name(self.coord, self.joint)

    @property
    def label(self) -> str:
        return f"{self.task}.{self.name}"


@dataclass(frozen=True)
class TaskSpec:
    """A task: a loop o1 → o2 closed by a VKC of six primitives, with outputs on its
    coordinates (and joints); or a joint-space task (no o1, o2 or VKC), joint outputs only."""

    name: str
    o1: str  # object name or "world"; "" for a joint-space task
    o2: str  # robot link name or "tool"; "" for a joint-space task
    vkc: tuple[Primitive, ...]  # () for a joint-space task
    outputs: tuple[OutputSpec, ...]
    warm_start: tuple[float, ...]  # χ_f guess at nominal_q; () for a joint-space task
    loc: Location

    @property
    def coords(self) -> tuple[str, ...]:
        return tuple(p.coord for p in self.vkc)

    @property
    def joint_space(self) -> bool:
        """No loop to close: a posture task on named joints."""
        return not self.vkc


# solver.motion_ratio's default κ: a limited step moves the joints at most κ times as much as
# eq. 8 would for the task velocity it achieves (docs/math.md, "A blocked task")
DEFAULT_MOTION_RATIO = 10.0


@dataclass(frozen=True)
class SolverSpec:
    joint_weights: tuple[float, ...]
    damping: float  # λ
    closure_iterations: int
    limits: bool = True  # solver.limits: the joint limits held by SNS (on) or only reported (off)
    motion_ratio: float = DEFAULT_MOTION_RATIO  # solver.motion_ratio κ ≥ 1 (with limits on)


@dataclass(frozen=True)
class ControlSpec:
    period: float  # [s]


@dataclass(frozen=True)
class RuntimeSpec:
    """What only the simulator reads: ``mjcf``, the resolved path of an MJCF model of the robot
    to simulate instead of one built from the URDF (None: build it from the URDF)."""

    mjcf: str | None = None


@dataclass(frozen=True)
class Spec:
    name: str
    source: str
    sha256: str
    robot: RobotSpec
    objects: tuple[ObjectSpec, ...]
    tasks: tuple[TaskSpec, ...]
    solver: SolverSpec
    control: ControlSpec
    overrides: tuple[str, ...] = field(default=())
    runtime: RuntimeSpec = field(default_factory=RuntimeSpec)
    # where each key was written (robot.tool.rpy[0] → file:line:col), for later checks
    locations: dict[str, Location] = field(default_factory=dict, compare=False, repr=False)

    def where(self, key: str) -> Location:
        """The location of ``key``, else of the nearest enclosing key that was written, else
        the file (a default value was not written anywhere)."""
        while key:
            if key in self.locations:
                return self.locations[key]
            cut = max(key.rfind("."), key.rfind("["))
            key = key[:cut] if cut > 0 else ""
        return Location(self.source)

    @property
    def outputs(self) -> tuple[OutputSpec, ...]:
        return tuple(o for t in self.tasks for o in t.outputs)

    @property
    def loop_tasks(self) -> tuple[TaskSpec, ...]:
        """The tasks with a VKC, in file order: the loops the controller closes. Every
        per-task signal (χ_f, J_vkc, closure_residual, jf_ratio) is over these; joint-space
        tasks only add output rows."""
        return tuple(t for t in self.tasks if not t.joint_space)

    def object(self, name: str) -> ObjectSpec | None:
        for obj in self.objects:
            if obj.name == name:
                return obj
        return None
