"""A small URDF reader: the kinematic tree only (links, joints), parsed with ``lxml.etree``.

It reads what yourdfpy reads for these elements, with the same defaults, without importing
yourdfpy (which pulls in trimesh, scipy and networkx: 0.6 s):

* ``<robot name>``; its direct ``<link name>`` and ``<joint name type>`` children, in file order.
* ``<parent link>``, ``<child link>`` (required; the first one counts, as in yourdfpy).
* ``<origin xyz rpy>``: each attribute defaults to ``0 0 0``, a missing element to the identity;
  rpy is fixed-axis roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll), computed with the same
  floating-point operations as ``trimesh.transformations.euler_matrix(r, p, y, "sxyz")``.
* ``<axis xyz>``: defaults to ``1 0 0`` (element or attribute missing); not normalised here.
* ``<limit lower upper effort velocity>``: a missing element is ``None``, a missing attribute is
  ``None`` (yourdfpy's reading; the URDF spec's own default for lower/upper is 0).

Stricter than yourdfpy, which accepts these silently or fails with a bare Python exception:
malformed XML (yourdfpy retries in lxml's recover mode), a root element other than ``<robot>``,
missing or empty names, a missing ``<parent>``/``<child>`` or ``link``/``type`` attribute,
vectors with other than 3 numbers (yourdfpy drops extra numbers of xyz/rpy), NaN anywhere,
infinities in origin/axis, a zero axis on a moving joint, duplicate link or joint names, and
joints naming a link that is not declared. The joint ``type`` is not checked against the URDF's
list here; :mod:`itasc_spec.robots.urdf_chain` decides which types it supports.

Every error is a one-line ``ValueError`` ``FILE:LINE: element: what is wrong; expected ...``.
External entities and network access are never resolved.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

#: Joint types whose axis is used (the axis must not be zero).
_AXIS_TYPES = ("revolute", "continuous", "prismatic", "planar")


@dataclass(frozen=True)
class UrdfLimit:
    """``<limit>``; an attribute that is not written is ``None`` (as yourdfpy reads it)."""

    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None


@dataclass(frozen=True)
class UrdfLink:
    name: str
    line: int


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # 4×4 T_parent_joint
    axis: np.ndarray  # 3-vector in the joint frame, as written
    limit: UrdfLimit | None
    line: int


@dataclass(frozen=True)
class UrdfTree:
    path: Path
    name: str
    line: int  # of <robot>
    links: tuple[UrdfLink, ...]
    joints: tuple[UrdfJoint, ...]

    def where(self, line: int) -> str:
        """``FILE:LINE`` prefix for messages about this file."""
        return f"{self.path.name}:{line}"


def rpy_origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    """4×4 transform; the operations of trimesh's ``compose_matrix`` (bit-identical results)."""
    si, sj, sk = np.sin(rpy[0]), np.sin(rpy[1]), np.sin(rpy[2])
    ci, cj, ck = np.cos(rpy[0]), np.cos(rpy[1]), np.cos(rpy[2])
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    out = np.eye(4)
    out[0, :3] = (cj * ck, sj * sc - cs, sj * cc + ss)
    out[1, :3] = (cj * sk, sj * ss + cc, sj * cs - sc)
    out[2, :3] = (-sj, cj * si, cj * ci)
    out[:3, 3] = xyz
    return out


_LXML_POSITION = re.compile(r",? line \d+, column \d+$")


def urdf_error(where: str, message: str) -> ValueError:
    """``ValueError("WHERE: MESSAGE")`` on one line, even if a name in it holds a line break."""
    return ValueError(" ".join(f"{where}: {message}".splitlines()))


def _float(token: str, finite: bool) -> float | None:
    """``token`` as Python's ``float`` reads it (as yourdfpy does), or None: not a number, NaN,
    or (if ``finite``) an infinity."""
    try:
        value = float(token)
    except ValueError:
        return None
    if math.isnan(value) or (finite and math.isinf(value)):
        return None
    return value


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, el: etree._Element, what: str, message: str) -> ValueError:
        return urdf_error(f"{self.path.name}:{el.sourceline}", f"{what}: {message}")

    def text(self, el: etree._Element, what: str, attr: str, valid: str) -> str:
        value = el.get(attr)
        if value is None:
            raise self.error(el, what, f"missing attribute {attr}; expected {valid}")
        if not value.strip():
            raise self.error(el, what, f'{attr}="{value}" is empty; expected {valid}')
        return value

    def vector3(
        self, el: etree._Element | None, what: str, attr: str, default: str
    ) -> tuple[float, float, float]:
        text = default if el is None else el.get(attr, default)
        tokens = text.split()
        values = [_float(token, finite=True) for token in tokens]
        if len(values) == 3 and None not in values:
            return values[0], values[1], values[2]  # type: ignore[return-value]
        assert el is not None  # the defaults are valid
        bad = [t for t, v in zip(tokens, values, strict=True) if v is None]
        problem = f"'{bad[0]}' is not a finite number" if bad else f"got {len(tokens)} numbers"
        raise self.error(el, f'{what} <{el.tag} {attr}="{text}">', f"{problem}; expected 3 numbers")

    def limit(self, el: etree._Element | None, what: str) -> UrdfLimit | None:
        if el is None:
            return None
        values: dict[str, float | None] = {}
        for attr in ("lower", "upper", "effort", "velocity"):
            text = el.get(attr)
            if text is None:
                values[attr] = None
                continue
            value = _float(text, finite=False)
            if value is None:
                raise self.error(
                    el, f'{what} <limit {attr}="{text}">', "expected a number (not NaN)"
                )
            values[attr] = value
        return UrdfLimit(values["lower"], values["upper"], values["effort"], values["velocity"])

    def link(self, el: etree._Element) -> UrdfLink:
        name = self.text(el, "<link>", "name", "the link's name")
        return UrdfLink(name, el.sourceline or 0)

    def joint(self, el: etree._Element, links: dict[str, int]) -> UrdfJoint:
        name = self.text(el, "<joint>", "name", "the joint's name")
        what = f"joint '{name}'"
        kind = self.text(
            el,
            what,
            "type",
            "revolute, continuous, prismatic, fixed, floating or planar",
        )
        ends: list[str] = []
        for tag in ("parent", "child"):
            sub = el.find(tag)
            if sub is None:
                raise self.error(el, what, f'missing <{tag}>; expected <{tag} link="LINK"/>')
            link = self.text(sub, f"{what} <{tag}>", "link", "a link name")
            if link not in links:
                valid = ", ".join(links) or "(the file has no <link>)"
                raise self.error(
                    sub, f'{what} <{tag} link="{link}">', f"no such <link>; expected one of {valid}"
                )
            ends.append(link)
        origin_el = el.find("origin")
        if origin_el is None:
            origin = np.eye(4)
        else:
            xyz = self.vector3(origin_el, what, "xyz", "0 0 0")
            rpy = self.vector3(origin_el, what, "rpy", "0 0 0")
            origin = rpy_origin(xyz, rpy)
        axis_el = el.find("axis")
        axis = np.array(self.vector3(axis_el, what, "xyz", "1 0 0"))
        if kind in _AXIS_TYPES and not axis.any():
            assert axis_el is not None  # the default axis is not zero
            raise self.error(
                axis_el,
                f'{what} <axis xyz="{axis_el.get("xyz")}">',
                f"a {kind} joint needs a nonzero axis",
            )
        limit = self.limit(el.find("limit"), what)
        return UrdfJoint(name, kind, ends[0], ends[1], origin, axis, limit, el.sourceline or 0)

    def robot(self, root: etree._Element) -> UrdfTree:
        if root.tag != "robot":
            raise self.error(root, f"<{root.tag}>", "the root element must be <robot>")
        name = self.text(root, "<robot>", "name", "the robot's name")
        links: dict[str, int] = {}  # name -> line
        for el in root.findall("link"):
            link = self.link(el)
            if link.name in links:
                raise self.error(
                    el,
                    f"link '{link.name}'",
                    f"defined twice (first at line {links[link.name]}); expected unique names",
                )
            links[link.name] = link.line
        joints: dict[str, UrdfJoint] = {}
        for el in root.findall("joint"):
            joint = self.joint(el, links)
            if joint.name in joints:
                raise self.error(
                    el,
                    f"joint '{joint.name}'",
                    f"defined twice (first at line {joints[joint.name].line}); "
                    "expected unique names",
                )
            joints[joint.name] = joint
        return UrdfTree(
            self.path,
            name,
            root.sourceline or 0,
            tuple(UrdfLink(n, line) for n, line in links.items()),
            tuple(joints.values()),
        )


def read_urdf_tree(path: Path) -> UrdfTree:
    """Links and joints of the URDF at ``path``; ``ValueError`` if it is not a valid one."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise urdf_error(path.name, f"cannot read the file: {exc.strerror or exc}") from None
    parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        line, col = exc.position
        msg = _LXML_POSITION.sub("", str(exc.msg))
        raise urdf_error(f"{path.name}:{line}:{col}", f"malformed XML: {msg}") from None
    return _Reader(path).robot(root)
