"""Robot descriptions: built-in URDFs and the kinematic chain read from any URDF."""

from itasc_spec.robots.urdf_chain import (
    BUILTIN_ROBOTS,
    EXAMPLE_ROBOT_DATA,
    ChainJoint,
    UrdfNotFound,
    UrdfRobot,
    read_urdf,
    resolve_urdf,
)

__all__ = [
    "BUILTIN_ROBOTS",
    "EXAMPLE_ROBOT_DATA",
    "ChainJoint",
    "UrdfNotFound",
    "UrdfRobot",
    "read_urdf",
    "resolve_urdf",
]
