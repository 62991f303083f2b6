"""The environment of the simulated plant: spec objects that are contact surfaces.

A :class:`Surface` makes one of the spec's objects something the robot touches: a plane, box,
cylinder or sphere at the object's pose. Which objects are surfaces, their shapes and their
friction are the scenario's (a spec names objects and their compliance, not their geometry).

**Its compliance is the spec's**, times ``compliance_scale`` (the true environment may differ
from the modelled one: the paper's Sec. V). The object's 6×6 compliance, in its frame at its
origin (what eqs. 15–18 take), is built as a mount: the surface's body sits at the object's pose
on one spring per compliant direction, a slide along each eigenvector of the translational
block (stiffness 1/λ [N/m]) and a hinge about each eigenvector of the rotational block
(1/λ [N·m/rad]), critically damped; a rigid direction has no joint. A compliance that couples
translations with rotations cannot be built this way and is refused. The contact between the
robot and the surface is made much stiffer than any mount (``SURFACE_SOLREF``,
``SURFACE_SOLIMP``), so the static stiffness the robot feels along a compliant direction is the
spring's (``tests/runtime/test_environment.py`` measures it). The mount's mass is chosen for a
stable explicit spring (ω·dt ≤ 0.3) and compensated against gravity, so the surface rests at
the object's pose.

A rigid object (zero compliance) is a static geometry: only the contact's own stiffness.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.spec.reader import Mapping, as_float, as_list, as_pose, as_str
from itasc_spec.spec.schema import ObjectSpec, Pose, Spec
from itasc_spec.spec.yaml_source import Node

SHAPES = ("plane", "box", "cylinder", "sphere")
SIZES = {"plane": 2, "box": 3, "cylinder": 2, "sphere": 1}
DEFAULT_SIZE = {
    "plane": (0.5, 0.5),
    "box": (0.5, 0.5, 0.05),
    "cylinder": (0.05, 0.5),
    "sphere": (0.1,),
}
SIZE_MEANING = {
    "plane": "[half x, half y] drawn, in m",
    "box": "[half x, half y, half z] in m",
    "cylinder": "[radius, half length] in m",
    "sphere": "[radius] in m",
}
PLANE_SLAB = 0.01  # [m] half thickness of a compliant plane (a plane geom cannot move)
# the contact of the robot with a surface: a time constant of 3 physics steps (2 is MuJoCo's
# least, where a pressed contact drops out for a step every ~0.1 s) and an impedance of 0.9999
# (MuJoCo's most) from the first 0.1 mm: stiffer than the mounts, so that their springs are
# what the robot feels. In series with a mount the contact's own compliance costs 0.04 % of a
# 5 kN/m table and 0.5 % of a 100 kN/m pipe (measured: tests/runtime/test_environment.py);
# ~5 % at 1 MN/m, beyond which an object is better rigid (zero compliance)
SURFACE_TIMECONST_STEPS = 3.0
SURFACE_SOLIMP = (0.99, 0.9999, 0.0001, 0.5, 2.0)
SURFACE_DAMPING_RATIO = 1.0
MOUNT_OMEGA_DT = 0.3  # ω·dt of the mount's stiffest spring (explicit in MuJoCo's Euler step)
# MuJoCo's friction is soft: under a steady tangential load a contact creeps (0.13 mm/s at 6 N
# on the Panda's table); a few noslip iterations make it stick, so the tangential springs are
# what the robot feels until the load exceeds friction × normal force (then it slides)
NOSLIP = 10
TORSION, ROLLING = 0.005, 0.0001  # friction coefficients besides the sliding one
SURFACE_RGBA = (0.45, 0.55, 0.7, 1.0)

Editor = Callable[[mujoco.MjSpec], None]


@dataclass(frozen=True)
class Surface:
    """A spec object as a contact surface.

    - ``object``: the spec object's name; the surface is at its pose and takes its compliance.
    - ``shape``: ``plane`` (the object's xy plane, normal +z), ``box`` (its top face on the
      object's xy plane), ``cylinder`` (axis along the object's z, centred on it), ``sphere``
      (centred on it).
    - ``size``: see ``SIZE_MEANING`` (default ``DEFAULT_SIZE``); a rigid plane is infinite to
      contacts, a compliant one is a slab of that extent.
    - ``offset``: the geometry's pose in the object frame, applied after the placement above
      (a cylinder along the object's x: ``Pose(rpy=(0, pi/2, 0))``).
    - ``friction``: Coulomb's sliding coefficient (≥ 0).
    - ``compliance_scale``: the true compliance is this times the spec's (one number or six,
      per direction of the object frame: C_true,ij = sqrt(s_i s_j) C_ij).
    - ``loc``, ``key``, ``locs``: where the surface was written (a scenario's line, its key,
      and where each of its keys was written), for the errors :func:`mount` raises.
    """

    object: str
    shape: str = "plane"
    size: tuple[float, ...] = ()
    offset: Pose = field(default_factory=Pose)
    friction: float = 1.0
    compliance_scale: float | tuple[float, ...] = 1.0
    loc: Location = field(default_factory=lambda: Location("<environment>"), compare=False)
    key: str = field(default="surface", compare=False)
    locs: dict[str, Location] = field(default_factory=dict, compare=False)


@dataclass(frozen=True)
class Mount:
    """A surface ready to build: world pose, springs (unit axis in the object frame, hinge?,
    stiffness), geometry."""

    surface: Surface
    pose: np.ndarray  # 4×4, the object's, in the world
    springs: tuple[tuple[np.ndarray, bool, float], ...]
    size: tuple[float, ...]
    geom_pose: np.ndarray  # 4×4 in the object frame

    @property
    def name(self) -> str:
        return f"surface_{self.surface.object}"


SURFACE_KEYS = ("object", "shape", "size", "offset", "friction", "compliance_scale")


def read_surface(node: Node, key: str) -> Surface:
    """A surface as a scenario writes it (a YAML mapping; ``key`` names it in errors)::

        {object: table, shape: box, size: [0.3, 0.3, 0.05], offset: {xyz: [...], rpy: [...]},
         friction: 0.5, compliance_scale: 3}

    Only ``object`` is required. Its types are checked here (one located error each); what it
    means against a spec (the object, the size of the shape, ...) is checked by :func:`mount`,
    located at the key that was written."""
    m = Mapping(node, key, SURFACE_KEYS)
    obj = as_str(m.require("object", "the name of one of the spec's objects"), m.sub("object"))
    kw: dict[str, object] = {}
    if (n := m.get("shape")) is not None:
        kw["shape"] = as_str(n, m.sub("shape"), ", ".join(SHAPES))
    if (n := m.get("size")) is not None:
        items = as_list(n, m.sub("size"), "a list of sizes in m")
        kw["size"] = tuple(as_float(v, f"{m.sub('size')}[{i}]") for i, v in enumerate(items))
    if (n := m.get("offset")) is not None:
        kw["offset"] = as_pose(n, m.sub("offset"))
    if (n := m.get("friction")) is not None:
        kw["friction"] = as_float(n, m.sub("friction"), "a number >= 0")
    if (n := m.get("compliance_scale")) is not None:
        sub = m.sub("compliance_scale")
        if isinstance(n.value, list):
            items = as_list(n, sub, "one number > 0 or six")
            kw["compliance_scale"] = tuple(as_float(v, f"{sub}[{i}]") for i, v in enumerate(items))
        else:
            kw["compliance_scale"] = as_float(n, sub, "one number > 0 or six")
    locs = {k: m.get(k).loc for k in SURFACE_KEYS if m.get(k) is not None}  # type: ignore[union-attr]
    return Surface(obj, loc=node.loc, key=key, locs=locs, **kw)  # type: ignore[arg-type]


def true_compliance(obj: ObjectSpec, scale: float | tuple[float, ...]) -> np.ndarray:
    """The object's 6×6 compliance times ``scale`` (one number, or six per direction)."""
    c = np.array(obj.compliance, dtype=float)
    s = np.broadcast_to(np.asarray(scale, dtype=float), (6,))
    root = np.sqrt(s)
    return c * np.outer(root, root)


def mount(spec: Spec, surface: Surface) -> Mount:
    """Check ``surface`` against ``spec`` (one located error each) and resolve its springs."""

    def error(key: str, what: str, valid: str) -> SpecError:
        where = surface.locs.get(key, surface.loc)
        return SpecError(where, f"{surface.key}.{key}", what, valid)

    obj = spec.object(surface.object)
    if obj is None:
        names = ", ".join(o.name for o in spec.objects) or "none (the spec has no objects)"
        raise error("object", f"the spec has no object '{surface.object}'", names)
    if surface.shape not in SHAPES:
        raise error("shape", f"unknown shape '{surface.shape}'", ", ".join(SHAPES))
    size = surface.size or DEFAULT_SIZE[surface.shape]
    if len(size) != SIZES[surface.shape] or not all(math.isfinite(v) and v > 0 for v in size):
        raise error(
            "size", f"{list(size)} is not a size of a {surface.shape}", SIZE_MEANING[surface.shape]
        )
    if not (math.isfinite(surface.friction) and surface.friction >= 0):
        raise error(
            "friction", f"{surface.friction} is not a friction coefficient", "a number >= 0"
        )
    scale = np.asarray(surface.compliance_scale, dtype=float)
    if scale.shape not in ((), (6,)) or not np.all(np.isfinite(scale) & (scale > 0)):
        raise error(
            "compliance_scale",
            f"{surface.compliance_scale} is not a scale",
            "one number > 0 or six",
        )
    c = true_compliance(obj, surface.compliance_scale)
    if np.abs(c[:3, 3:]).max() > 1e-12 * max(np.abs(c).max(), 1e-300):
        raise error(
            "object",
            f"the compliance of '{obj.name}' couples translations and rotations",
            "a surface's compliance without translation-rotation terms (zero off-diagonal blocks)",
        )
    springs: list[tuple[np.ndarray, bool, float]] = []
    for block, hinge in ((c[:3, :3], False), (c[3:, 3:], True)):
        values, vectors = np.linalg.eigh(0.5 * (block + block.T))
        tiny = 1e-12 * max(float(values.max()), 0.0)
        for value, vector in zip(values, vectors.T, strict=True):
            if value > tiny and value > 0:
                springs.append((vector, hinge, 1.0 / float(value)))
    placement = np.eye(4)
    if surface.shape == "box":
        placement[2, 3] = -size[2]
    elif surface.shape == "plane" and springs:
        placement[2, 3] = -PLANE_SLAB
    return Mount(
        surface, obj.pose.matrix(), tuple(springs), tuple(size), surface.offset.matrix() @ placement
    )


def surface_editor(spec: Spec, surfaces: Sequence[Surface]) -> Editor:
    """Check ``surfaces`` now and return the editor that adds them to a plant's MjSpec (after
    the robot: their dofs follow the arm's)."""
    mounts = [mount(spec, s) for s in surfaces]
    names = [m.name for m in mounts]
    for i, name in enumerate(names):
        if name in names[:i]:
            s = surfaces[i]
            raise SpecError(
                s.loc,
                f"{s.key}.object",
                f"object '{s.object}' is already a surface",
                "each object once",
            )

    def edit(model: mujoco.MjSpec) -> None:
        static = _static_bodies(model.worldbody)
        model.option.noslip_iterations = NOSLIP
        for m in mounts:
            add_mount(model, m, float(model.option.timestep))
            for body in static:  # a robot's base standing on (or in) a table is not a contact
                exclude = model.add_exclude()
                exclude.bodyname1, exclude.bodyname2 = m.name, body

    return edit


def _static_bodies(world: mujoco.MjsBody) -> list[str]:
    """The bodies welded to the world (no joint between them and it): a robot's base."""
    out = []
    for body in world.bodies:
        if not body.joints:
            out.append(body.name)
            out += _static_bodies(body)
    return out


def _quat(rot: np.ndarray) -> list[float]:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).ravel())
    return list(quat)


def add_mount(model: mujoco.MjSpec, m: Mount, timestep: float) -> None:
    """The surface's body at the object's pose, its springs and its geometry."""
    body = model.worldbody.add_body()
    body.name = m.name
    body.pos, body.quat = list(m.pose[:3, 3]), _quat(m.pose[:3, :3])
    if m.springs:
        k_lin = max((k for _, h, k in m.springs if not h), default=0.0)
        k_rot = max((k for _, h, k in m.springs if h), default=0.0)
        factor = (timestep / MOUNT_OMEGA_DT) ** 2
        mass, inertia = max(0.5, k_lin * factor), max(1e-3, k_rot * factor)
        body.explicitinertial = True
        body.mass, body.ipos, body.inertia = mass, [0.0, 0.0, 0.0], [inertia] * 3
        body.gravcomp = 1.0  # the surface rests at the object's pose
        for i, (axis, hinge, k) in enumerate(m.springs):
            joint = body.add_joint()
            joint.name = f"{m.name}_{'rot' if hinge else 'trans'}{i}"
            joint.type = mujoco.mjtJoint.mjJNT_HINGE if hinge else mujoco.mjtJoint.mjJNT_SLIDE
            joint.axis = list(axis)
            joint.stiffness = [k, 0.0, 0.0]
            inertial = inertia if hinge else mass
            joint.damping = [2.0 * SURFACE_DAMPING_RATIO * math.sqrt(k * inertial), 0.0, 0.0]
            joint.armature = 0.0
    geom = body.add_geom()
    geom.name = f"{m.name}_geom"
    shape = m.surface.shape
    if shape == "plane" and m.springs:
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = [m.size[0], m.size[1], PLANE_SLAB]
    else:
        geom.type = {
            "plane": mujoco.mjtGeom.mjGEOM_PLANE,
            "box": mujoco.mjtGeom.mjGEOM_BOX,
            "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER,
            "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
        }[shape]
        size = list(m.size) + [0.05] * (3 - len(m.size))
        geom.size = size
    geom.pos, geom.quat = list(m.geom_pose[:3, 3]), _quat(m.geom_pose[:3, :3])
    geom.rgba = list(SURFACE_RGBA)
    geom.contype, geom.conaffinity, geom.group = 0, 1, 0
    geom.priority = 2  # its contact parameters win over the robot's and the floor's
    geom.solref = [SURFACE_TIMECONST_STEPS * timestep, SURFACE_DAMPING_RATIO]
    geom.solimp = list(SURFACE_SOLIMP)
    geom.friction = [m.surface.friction, TORSION, ROLLING]
    # frictionless: normal forces only (condim 3 with μ = 0 is a degenerate pyramid, whose
    # solution drops the contact for a step every ~0.15 s)
    geom.condim = 3 if m.surface.friction > 0 else 1
