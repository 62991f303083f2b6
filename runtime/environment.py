"""The environment of the simulated plant: spec objects that are contact surfaces.

A :class:`Surface` makes one of the spec's objects something the robot touches: a plane, box,
cylinder or sphere at the object's pose, mounted on springs along the object's compliant
directions with the stiffness the spec states (the object's ``compliance``, times the surface's
``compliance_scale``: the true environment may differ from the modelled one, the paper's Sec.
V), with its friction. Which objects are surfaces, their shapes and frictions are the
scenario's (a spec names the objects and their compliance, not their geometry).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco

from itasc_spec.errors import Location
from itasc_spec.spec.schema import Pose, Spec

SHAPES = ("plane", "box", "cylinder", "sphere")


@dataclass(frozen=True)
class Surface:
    """A spec object as a contact surface.

    - ``object``: the spec object's name; the surface is at its pose and takes its compliance.
    - ``shape``: ``plane`` (the object's xy plane, normal +z), ``box`` (its top face on the
      object's xy plane), ``cylinder`` (axis along the object's z, centred), ``sphere``.
    - ``size``: plane: half extents drawn (x, y) [m] (it is infinite to contacts); box: half
      sizes (x, y, z); cylinder: radius, half length; sphere: radius.
    - ``offset``: the geometry's pose in the object frame, applied after the placement above.
    - ``friction``: Coulomb's sliding coefficient.
    - ``compliance_scale``: the true compliance is this times the spec's (one number or six).
    """

    object: str
    shape: str = "plane"
    size: tuple[float, ...] = ()
    offset: Pose = field(default_factory=Pose)
    friction: float = 1.0
    compliance_scale: float | tuple[float, ...] = 1.0
    loc: Location = field(default_factory=lambda: Location("<environment>"), compare=False)


def surface_editor(
    spec: Spec, surfaces: Sequence[Surface], period: float
) -> Callable[[mujoco.MjSpec], None]:
    """An editor that adds ``surfaces`` to a plant's MjSpec."""
    raise NotImplementedError("surfaces: next commit")
