"""Spec stage: YAML → validated, frozen :class:`Spec` that remembers file:line."""

from itasc_spec.spec.load import load_spec
from itasc_spec.spec.modes import parse_mode
from itasc_spec.spec.schema import (
    Mode,
    ObjectSpec,
    OutputSpec,
    Pose,
    Primitive,
    PrimitiveType,
    RobotSpec,
    Spec,
    TaskSpec,
)

__all__ = [
    "Mode",
    "ObjectSpec",
    "OutputSpec",
    "Pose",
    "Primitive",
    "PrimitiveType",
    "RobotSpec",
    "Spec",
    "TaskSpec",
    "load_spec",
    "parse_mode",
]
