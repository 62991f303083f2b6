"""The lxml URDF reader against yourdfpy (the independent reference), and its error messages."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

from itasc_spec.errors import SpecError
from itasc_spec.robots import BUILTIN_ROBOTS, ChainJoint, read_urdf
from itasc_spec.robots.urdf_xml import read_urdf_tree
from itasc_spec.spec import load_spec
from tests.conftest import CYLINDER_SPEC, ROOT, panda_urdf


def _yourdfpy(path: Path) -> yourdfpy.URDF:
    logging.getLogger("yourdfpy").setLevel(logging.ERROR)
    return yourdfpy.URDF.load(
        str(path),
        build_scene_graph=False,
        load_meshes=False,
        build_collision_scene_graph=False,
        load_collision_meshes=False,
    )


def _reference_chain_joint(j: yourdfpy.Joint) -> ChainJoint:
    """What read_urdf made of a yourdfpy joint before it had its own reader."""
    kind = "revolute" if j.type == "continuous" else j.type
    origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
    axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
    if kind != "fixed":
        axis = axis / np.linalg.norm(axis)
    lim = j.limit
    lower = -np.inf if lim is None or lim.lower is None or j.type == "continuous" else lim.lower
    upper = np.inf if lim is None or lim.upper is None or j.type == "continuous" else lim.upper
    effort = np.inf if lim is None or lim.effort is None else float(lim.effort)
    return ChainJoint(
        j.name, kind, origin, axis, float(lower), float(upper), effort, j.parent, j.child
    )


def _assert_same_as_yourdfpy(path: Path) -> None:
    ours, ref = read_urdf_tree(path), _yourdfpy(path).robot
    assert ours.name == ref.name
    assert [link.name for link in ours.links] == [link.name for link in ref.links]
    assert [j.name for j in ours.joints] == [j.name for j in ref.joints]
    for a, b in zip(ours.joints, ref.joints, strict=True):
        assert (a.type, a.parent, a.child) == (b.type, b.parent, b.child), a.name
        ref_origin = np.eye(4) if b.origin is None else b.origin
        np.testing.assert_allclose(a.origin, ref_origin, rtol=0, atol=1e-15, err_msg=a.name)
        np.testing.assert_array_equal(a.axis, b.axis, err_msg=a.name)
        if b.limit is None:
            assert a.limit is None, a.name
        else:
            assert a.limit is not None, a.name
            for attr in ("lower", "upper", "effort", "velocity"):
                assert getattr(a.limit, attr) == getattr(b.limit, attr), (a.name, attr)

    robot = read_urdf(path)
    assert robot.links == tuple(link.name for link in ref.links)
    assert list(robot.joints) == [j.name for j in ref.joints]
    for b in ref.joints:
        got, want = robot.joints[b.name], _reference_chain_joint(b)
        assert (got.kind, got.parent, got.child) == (want.kind, want.parent, want.child)
        np.testing.assert_allclose(got.origin, want.origin, rtol=0, atol=1e-15)
        np.testing.assert_allclose(got.axis, want.axis, rtol=0, atol=1e-15)
        assert (got.lower, got.upper, got.effort) == (want.lower, want.upper, want.effort)


# ------------------------------------------------------------------------- real robot files
def test_lwr_matches_yourdfpy() -> None:
    _assert_same_as_yourdfpy(BUILTIN_ROBOTS["lwr"])


def test_panda_matches_yourdfpy() -> None:
    _assert_same_as_yourdfpy(panda_urdf())


# --------------------------------------------------------------------------- synthetic files
def _write(tmp_path: Path, body: str, links: tuple[str, ...] = ("base", "a")) -> Path:
    text = '<?xml version="1.0"?>\n<robot name="synthetic">\n'
    text += "".join(f'  <link name="{name}"/>\n' for name in links)
    text += body + "</robot>\n"
    path = tmp_path / "synthetic.urdf"
    path.write_text(text, encoding="utf-8")
    return path


def _joint(kind: str, inner: str, parent: str = "base", child: str = "a", name: str = "j") -> str:
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f"{inner}  </joint>\n"
    )


LIMIT = '    <limit lower="-1.5" upper="2.25" effort="40" velocity="1.1"/>\n'
ROTATED = '    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -1.2 2.5"/>\n'
SYNTHETIC = {
    "missing_origin": _joint("revolute", '    <axis xyz="0 0 1"/>\n' + LIMIT),
    "missing_rpy": _joint("revolute", '    <origin xyz="1 2 3"/>\n' + LIMIT),
    "missing_xyz": _joint("revolute", '    <origin rpy="0.3 -1.2 2.5"/>\n' + LIMIT),
    "empty_origin": _joint("revolute", "    <origin/>\n" + LIMIT),
    "rotated_origin": _joint("revolute", ROTATED + '    <axis xyz="0 1 0"/>\n' + LIMIT),
    "missing_axis": _joint("revolute", ROTATED + LIMIT),
    "axis_without_xyz": _joint("revolute", ROTATED + "    <axis/>\n" + LIMIT),
    "axis_not_unit": _joint("revolute", '    <axis xyz="0 3 4"/>\n' + LIMIT),
    "continuous": _joint(
        "continuous",
        ROTATED + '    <axis xyz="0 0 -1"/>\n    <limit effort="12" velocity="3"/>\n',
    ),
    "continuous_with_limits": _joint("continuous", ROTATED + LIMIT),
    "prismatic": _joint(
        "prismatic",
        ROTATED + '    <axis xyz="0 1 0"/>\n    <limit lower="0" upper="0.04" effort="20"'
        ' velocity="0.2"/>\n',
    ),
    "fixed": _joint("fixed", ROTATED),
    "fixed_bare": _joint("fixed", ""),
    "fixed_zero_axis": _joint("fixed", '    <axis xyz="0 0 0"/>\n'),
    "limits_missing": _joint("revolute", ROTATED + '    <axis xyz="1 0 0"/>\n'),
    "limit_without_lower_upper": _joint("revolute", '    <limit effort="5" velocity="1"/>\n'),
    "limit_without_effort": _joint("prismatic", '    <limit lower="-1" upper="1"/>\n'),
    "whitespace_and_exponents": _joint(
        "revolute",
        '    <origin xyz="  1e-1\t-2.5E0\n 3 " rpy="+0.5 -0 1.5707963267948966"/>\n' + LIMIT,
    ),
}


@pytest.mark.parametrize("body", SYNTHETIC.values(), ids=SYNTHETIC.keys())
def test_synthetic_matches_yourdfpy(tmp_path: Path, body: str) -> None:
    _assert_same_as_yourdfpy(_write(tmp_path, body))


def test_tree_with_every_kind_matches_yourdfpy(tmp_path: Path) -> None:
    body = (
        _joint("revolute", ROTATED + LIMIT, "base", "a", "j1")
        + _joint("continuous", '    <axis xyz="0 0 1"/>\n', "a", "b", "j2")
        + _joint("prismatic", '    <origin xyz="0 0 0.2"/>\n' + LIMIT, "b", "c", "j3")
        + _joint("fixed", ROTATED, "c", "tip", "j4")
        + _joint("fixed", "", "a", "side", "j5")  # a branch off the chain
    )
    path = _write(tmp_path, body, ("base", "a", "b", "c", "tip", "side"))
    _assert_same_as_yourdfpy(path)
    robot = read_urdf(path)
    assert robot.root == "base"
    assert [j.name for j in robot.chain("tip")] == ["j1", "j2", "j3", "j4"]
    assert [j.name for j in robot.movable("tip")] == ["j1", "j2", "j3"]


def test_rpy_is_fixed_axis_roll_pitch_yaw(tmp_path: Path) -> None:
    """R = Rz(yaw) Ry(pitch) Rx(roll), written out here independently of both readers."""
    r, p, y = 0.3, -1.2, 2.5

    def rot(axis: int, a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        i, j = [k for k in range(3) if k != axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m if axis != 1 else m.T  # Ry's sine signs are the other way round

    joint = read_urdf_tree(_write(tmp_path, SYNTHETIC["rotated_origin"])).joints[0]
    want = rot(2, y) @ rot(1, p) @ rot(0, r)
    np.testing.assert_allclose(joint.origin[:3, :3], want, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(joint.origin[:3, 3], [0.1, -0.2, 0.3])
    np.testing.assert_array_equal(joint.origin[3], [0, 0, 0, 1])


# --------------------------------------------------------------------------------- errors
HERE = "<!--here-->"
_OK = '    <limit lower="-1" upper="1" effort="1" velocity="1"/>\n'
ERRORS = {
    # id: (body, links, words in the message); the error is on the line marked HERE
    "malformed_xml": (
        '  <link name="b">\n  <joint name="j" type="fixed">\n  </joint>\n',
        ("base", "a"),
        "malformed XML",
    ),
    "non_numeric_xyz": (
        _joint("revolute", f'    <origin xyz="0 abc 0"/>{HERE}\n' + _OK),
        ("base", "a"),
        "<origin xyz=\"0 abc 0\">: 'abc' is not a finite number; expected 3 numbers",
    ),
    "rpy_two_numbers": (
        _joint("revolute", f'    <origin xyz="0 0 0" rpy="0 1"/>{HERE}\n' + _OK),
        ("base", "a"),
        '<origin rpy="0 1">: got 2 numbers; expected 3 numbers',
    ),
    "rpy_four_numbers": (
        _joint("revolute", f'    <origin rpy="0 1 2 3"/>{HERE}\n' + _OK),
        ("base", "a"),
        "got 4 numbers; expected 3 numbers",
    ),
    "axis_two_numbers": (
        _joint("revolute", f'    <axis xyz="0 1"/>{HERE}\n' + _OK),
        ("base", "a"),
        '<axis xyz="0 1">: got 2 numbers',
    ),
    "nan_xyz": (
        _joint("revolute", f'    <origin xyz="0 nan 0"/>{HERE}\n' + _OK),
        ("base", "a"),
        "'nan' is not a finite number",
    ),
    "zero_axis": (
        _joint("revolute", f'    <axis xyz="0 0 0"/>{HERE}\n' + _OK),
        ("base", "a"),
        "a revolute joint needs a nonzero axis",
    ),
    "bad_limit": (
        _joint("revolute", f'    <limit lower="low" upper="1"/>{HERE}\n'),
        ("base", "a"),
        '<limit lower="low">: expected a number',
    ),
    "joint_without_parent": (
        f'  <joint name="j" type="fixed">{HERE}\n    <child link="a"/>\n  </joint>\n',
        ("base", "a"),
        "joint 'j': missing <parent>; expected <parent link=\"LINK\"/>",
    ),
    "parent_without_link": (
        f'  <joint name="j" type="fixed">\n    <parent/>{HERE}\n    <child link="a"/>\n'
        "  </joint>\n",
        ("base", "a"),
        "joint 'j' <parent>: missing attribute link",
    ),
    "joint_without_type": (
        f'  <joint name="j">{HERE}\n    <parent link="base"/>\n    <child link="a"/>\n  </joint>\n',
        ("base", "a"),
        "missing attribute type; expected revolute, continuous, prismatic, fixed",
    ),
    "floating": (
        _joint("floating", "").replace(">\n", f">{HERE}\n", 1),
        ("base", "a"),
        "joint 'j' has unsupported type 'floating'; expected revolute, continuous",
    ),
    "unknown_link": (
        _joint("fixed", "", child="ghost").replace('"ghost"/>', f'"ghost"/>{HERE}'),
        ("base", "a"),
        "joint 'j' <child link=\"ghost\">: no such <link>",
    ),
    "two_parents": (
        _joint("fixed", "", "base", "b", "j1")
        + _joint("fixed", "", "base", "a", "j2")
        + _joint("fixed", "", "b", "a", "j3").replace(">\n", f">{HERE}\n", 1),
        ("base", "a", "b"),
        "link 'a' has two parent joints ('j2' at line 10 and 'j3')",
    ),
    "two_roots": (
        "",
        ("base", f'a"/>{HERE}<link name="b'),
        "URDF must be one tree with one root link, found roots ['base', 'a', 'b']",
    ),
    "cycle": (
        _joint("fixed", "", "a", "b", "j1")
        + _joint("fixed", "", "b", "a", "j2").replace(">\n", f">{HERE}\n", 1),
        ("base", "a", "b"),
        "joint 'j2' closes a cycle of joints through link 'a'",
    ),
    "duplicate_joint": (
        _joint("fixed", "", "base", "a", "j")
        + _joint("fixed", "", "a", "b", "j").replace(">\n", f">{HERE}\n", 1),
        ("base", "a", "b"),
        "joint 'j': defined twice (first at line 6)",
    ),
    "duplicate_link": (
        "",
        ("base", f'a"/>{HERE}<link name="base'),
        "link 'base': defined twice (first at line 3)",
    ),
    "parent_link_undeclared": (
        _joint("fixed", '    <axis xyz="0 0 0"/>\n', parent="nowhere").replace(
            '<parent link="nowhere"/>', f'<parent link="nowhere"/>{HERE}'
        ),
        ("base", "a"),
        "joint 'j' <parent link=\"nowhere\">: no such <link>; expected one of base, a",
    ),
    "name_with_line_break": (
        _joint("floating", "", name="j&#10;k").replace(">\n", f">{HERE}\n", 1),
        ("base", "a"),
        "joint 'j k' has unsupported type",
    ),
    "link_without_name": (
        "",
        ("base", f'a"/>{HERE}<link nam="b'),
        "<link>: missing attribute name",
    ),
}


def _line_of_marker(path: Path) -> int:
    lines = path.read_text(encoding="utf-8").splitlines()
    return next(i for i, line in enumerate(lines, 1) if HERE in line)


@pytest.mark.parametrize(("body", "links", "words"), ERRORS.values(), ids=ERRORS.keys())
def test_error_names_file_and_line(
    tmp_path: Path, body: str, links: tuple[str, ...], words: str
) -> None:
    path = _write(tmp_path, body, links)
    if HERE not in body + "".join(links):  # malformed_xml: lxml reports the </robot> line
        text = path.read_text(encoding="utf-8").replace("</robot>", f"</robot>{HERE}")
        path.write_text(text, encoding="utf-8")
    line = _line_of_marker(path)
    with pytest.raises(ValueError) as info:
        read_urdf(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"synthetic.urdf:{line}:"), message
    assert words in message, message


def test_root_element_must_be_robot(tmp_path: Path) -> None:
    path = tmp_path / "x.urdf"
    path.write_text('<?xml version="1.0"?>\n\n<sdf name="r"/>\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"^x\.urdf:3: <sdf>: the root element must be <robot>"):
        read_urdf(path)


def test_malformed_xml_has_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "m.urdf"
    path.write_text('<robot name="r">\n  <link name="a"\n</robot>\n', encoding="utf-8")
    with pytest.raises(ValueError, match=r"^m\.urdf:3:1: malformed XML: "):
        read_urdf(path)


def test_external_entities_are_not_resolved(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("leaked", encoding="utf-8")
    path = tmp_path / "e.urdf"
    path.write_text(
        f'<?xml version="1.0"?>\n<!DOCTYPE robot [<!ENTITY x SYSTEM "{secret.as_uri()}">]>\n'
        '<robot name="r">\n  <link name="&x;"/>\n</robot>\n',
        encoding="utf-8",
    )
    with pytest.raises(ValueError, match=r"^e\.urdf:4:\d+: malformed XML: .*external entity"):
        read_urdf(path)


def test_spec_error_is_one_located_line(tmp_path: Path) -> None:
    urdf = _write(tmp_path, _joint("floating", ""))
    spec = tmp_path / "spec.yaml"
    text = CYLINDER_SPEC.read_text(encoding="utf-8").replace("urdf: lwr", f"urdf: {urdf.name}")
    spec.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_spec(spec)
    message = str(info.value)
    assert "\n" not in message
    assert "robot.urdf: synthetic.urdf:5: joint 'j' has unsupported type 'floating'" in message


# ------------------------------------------------------------------------------ import cost
def test_robots_package_does_not_import_yourdfpy() -> None:
    code = (
        "import sys\n"
        "import itasc_spec.robots as robots\n"
        "loaded = sorted({'yourdfpy', 'trimesh', 'scipy', 'networkx'} & set(sys.modules))\n"
        "assert not loaded, ('after import', loaded)\n"
        "robots.read_urdf(robots.BUILTIN_ROBOTS['lwr'])\n"
        "loaded = sorted({'yourdfpy', 'trimesh', 'scipy', 'networkx'} & set(sys.modules))\n"
        "assert not loaded, ('after read_urdf', loaded)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
