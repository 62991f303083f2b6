"""A URDF's kinematic tree (read by :mod:`itasc_spec.robots.urdf_xml`) and its serial chains.

:func:`read_urdf` checks that the file is one tree of revolute, continuous, prismatic and fixed
joints; :meth:`UrdfRobot.chain` gives the joints from the root link to a chosen link. yourdfpy is
not used here (it imports trimesh, scipy and networkx); the tests compare against it.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from itasc_spec.robots.urdf_xml import read_urdf_tree, urdf_error

_HERE = Path(__file__).resolve().parent
BUILTIN_ROBOTS: dict[str, Path] = {"lwr": _HERE / "lwr.urdf"}


@dataclass(frozen=True)
class ChainJoint:
    """One URDF joint on the chain: T_parent_child(q) = origin · motion(axis, q)."""

    name: str
    kind: str  # "revolute", "prismatic" or "fixed" ("continuous" is read as revolute)
    origin: np.ndarray  # 4×4
    axis: np.ndarray  # unit 3-vector in the joint frame
    lower: float
    upper: float
    effort: float
    parent: str
    child: str
    velocity: float = np.inf  # [rad/s|m/s] <limit velocity>; inf when not given (or <= 0)


@dataclass(frozen=True)
class UrdfRobot:
    path: Path
    root: str
    links: tuple[str, ...]
    joints: dict[str, ChainJoint]  # every joint by name
    parent_joint: dict[str, str]  # child link -> joint name

    def chain(self, tip: str) -> list[ChainJoint]:
        """Joints from the root to ``tip`` (fixed ones included), in order."""
        out: list[ChainJoint] = []
        link = tip
        while link in self.parent_joint:
            joint = self.joints[self.parent_joint[link]]
            out.append(joint)
            link = joint.parent
        return out[::-1]

    def movable(self, tip: str) -> list[ChainJoint]:
        return [j for j in self.chain(tip) if j.kind != "fixed"]

    def links_on(self, tip: str) -> dict[str, int]:
        """The links the joints of ``tip``'s chain move, each with how many of them (the first k
        movable joints from the root), in URDF order: the links on the chain and those fixed to
        them. Links whose chain holds another movable joint (a gripper finger) or none (the
        base) are not among them."""
        names = [j.name for j in self.movable(tip)]
        out: dict[str, int] = {}
        for link in self.links:
            mine = [j.name for j in self.movable(link)]
            if mine and mine == names[: len(mine)]:
                out[link] = len(mine)
        return out


EXAMPLE_ROBOT_DATA = "example-robot-data:"


class UrdfNotFound(ValueError):
    """A URDF reference that names no file: the message says why, in one line."""


def example_robot_data_root() -> Path:
    """The ``robots`` folder of the installed example-robot-data package (a dependency)."""
    import importlib.metadata

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        raise UrdfNotFound(
            "the package example-robot-data is not installed (pip install example-robot-data)"
        ) from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))).resolve()
    if not root.is_dir():  # another layout: the folder that holds its URDFs' */urdf/ folders
        for f in dist.files or ():
            parts = Path(str(f)).parts
            if str(f).endswith(".urdf") and "robots" in parts:
                at = parts.index("robots")
                return Path(str(dist.locate_file(Path(*parts[: at + 1])))).resolve()
    return root


def resolve_urdf(name: str, relative_to: Path) -> Path:
    """A built-in robot name; ``example-robot-data:PATH``, a file of the example-robot-data
    package's ``robots`` folder (``example-robot-data:panda_description/urdf/panda.urdf``); or a
    path relative to the spec's folder. Raises :class:`UrdfNotFound` for a reference into
    example-robot-data that names no file there."""
    if name in BUILTIN_ROBOTS:
        return BUILTIN_ROBOTS[name]
    if name.startswith(EXAMPLE_ROBOT_DATA):
        root = example_robot_data_root()
        path = (root / name[len(EXAMPLE_ROBOT_DATA) :]).resolve()
        if not path.is_relative_to(root) or not path.is_file():
            rel = name[len(EXAMPLE_ROBOT_DATA) :]
            raise UrdfNotFound(f"example-robot-data has no file '{rel}' (in {root})")
        return path
    path = Path(name)
    return path if path.is_absolute() else (relative_to / path).resolve()


_SUPPORTED = "revolute, continuous, prismatic or fixed"


@functools.lru_cache(maxsize=16)
def read_urdf(path: Path) -> UrdfRobot:
    """Parse ``path``; raises ``ValueError`` (``FILE:LINE: ...``) if it is not a usable URDF."""
    tree = read_urdf_tree(path)
    joints: dict[str, ChainJoint] = {}
    parent_joint: dict[str, str] = {}
    line_of: dict[str, int] = {}  # joint name -> line
    for j in tree.joints:
        where = tree.where(j.line)
        kind = "revolute" if j.type == "continuous" else j.type
        if kind not in ("revolute", "prismatic", "fixed"):
            raise urdf_error(
                where, f"joint '{j.name}' has unsupported type '{j.type}'; expected {_SUPPORTED}"
            )
        axis = j.axis if kind == "fixed" else j.axis / np.linalg.norm(j.axis)
        lim = j.limit
        lower = -np.inf if lim is None or lim.lower is None or j.type == "continuous" else lim.lower
        upper = np.inf if lim is None or lim.upper is None or j.type == "continuous" else lim.upper
        effort = np.inf if lim is None or lim.effort is None else lim.effort
        # velocity="0" is a common placeholder in URDFs: read as "no limit given"
        velocity = np.inf if lim is None or lim.velocity is None else lim.velocity
        velocity = velocity if velocity > 0 else np.inf
        joints[j.name] = ChainJoint(
            j.name,
            kind,
            j.origin,
            axis,
            float(lower),
            float(upper),
            float(effort),
            j.parent,
            j.child,
            float(velocity),
        )
        line_of[j.name] = j.line
        if j.child in parent_joint:
            first = parent_joint[j.child]
            raise urdf_error(
                where,
                f"link '{j.child}' has two parent joints ('{first}' at line {line_of[first]} "
                f"and '{j.name}'); expected one parent joint per link",
            )
        parent_joint[j.child] = j.name
    links = tuple(link.name for link in tree.links)
    roots = [link for link in tree.links if link.name not in parent_joint]
    if len(roots) != 1:
        line = tree.line if not roots else roots[1].line
        raise urdf_error(
            tree.where(line),
            "URDF must be one tree with one root link, found roots "
            f"{[link.name for link in roots]}; expected every other link to be a joint's child",
        )
    reaches_root = {roots[0].name}
    for link in links:  # with one root, a link that does not reach it hangs off a cycle
        path_up: dict[str, None] = {}
        at = link
        while at not in reaches_root:
            if at in path_up:
                joint = parent_joint[at]
                raise urdf_error(
                    tree.where(line_of[joint]),
                    f"joint '{joint}' closes a cycle of joints through link '{at}'; "
                    "expected a tree",
                )
            path_up[at] = None
            at = joints[parent_joint[at]].parent
        reaches_root.update(path_up)
    return UrdfRobot(path, roots[0].name, links, joints, parent_joint)
