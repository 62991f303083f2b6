"""The plausibility thresholds: where they start, that their derivations hold for the real step
Function, and that the structural rank of a VKC agrees with a reference sharing no code."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.diagnostics.plausibility import check_plausibility
from itasc_spec.model.vkc_structure import generic_rank
from itasc_spec.spec.schema import PrimitiveType
from tests.conftest import CYLINDER_SPEC, ROOT, SPECS

GOOD = CYLINDER_SPEC.read_text(encoding="utf-8")


def _codes(tmp_path: Path, *pairs: tuple[str, str]) -> list[tuple[str, str, str]]:
    text = GOOD
    for old, new in pairs:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "spec.yaml"
    path.write_text(text, encoding="utf-8")
    return [(f.severity, f.code, f.key) for f in check_plausibility(itasc_spec.load_spec(path))]


def test_the_shipped_specs_are_plausible() -> None:
    for path in sorted(SPECS.glob("*.yaml")):
        assert check_plausibility(itasc_spec.load_spec(path)) == [], path


KP = "  kp: 5.0 "
PERIOD = "  period: 0.001 "


@pytest.mark.parametrize(
    ("kp", "want"),
    [
        (250, []),  # K_p T = 1/4: real double pole 1/2 with one period of lag
        (251, [("warning", "kp-period", "control.kp")]),
        (1000, [("warning", "kp-period", "control.kp")]),  # deadbeat; on the edge with lag
    ],
)
def test_kp_period_thresholds(tmp_path: Path, kp: float, want: list[tuple[str, str, str]]) -> None:
    assert _codes(tmp_path, (KP, f"  kp: {kp} ")) == want


@pytest.mark.parametrize(
    ("period", "want"),
    [
        ("1.0e-4", []),
        ("0.1", [("warning", "kp-period", "control.kp")]),  # in range, but K_p T = 0.5
        ("9.0e-5", [("warning", "period-range", "control.period")]),
        # 0.11 s is outside and, with kp 5 /s, K_p T = 0.55 > 1/4
        (
            "0.11",
            [("warning", "kp-period", "control.kp"), ("warning", "period-range", "control.period")],
        ),
    ],
)
def test_period_thresholds(tmp_path: Path, period: str, want: list[tuple[str, str, str]]) -> None:
    assert sorted(_codes(tmp_path, (PERIOD, f"  period: {period} "))) == sorted(want)


def test_angle_threshold_is_a_full_turn(tmp_path: Path) -> None:
    tool = "tool: {xyz: [0, 0, 0.1], rpy: [0, 0, 0]}"
    assert (
        _codes(tmp_path, (tool, f"tool: {{xyz: [0, 0, 0.1], rpy: [{2 * math.pi!r}, 0, 0]}}")) == []
    )
    assert _codes(tmp_path, (tool, "tool: {xyz: [0, 0, 0.1], rpy: [0, -6.3, 0]}")) == [
        ("warning", "angle-degrees", "robot.tool.rpy[1]")
    ]


def test_compliance_thresholds(tmp_path: Path) -> None:
    comp = "compliance: [0, 0, 0, 0, 0, 0]"
    assert _codes(tmp_path, (comp, "compliance: [0.01, 0.01, 0, 0, 0, 0.1]")) == []
    assert _codes(tmp_path, (comp, "compliance: [0.0101, 0, 0, 0, 0.101, 0]")) == [
        ("warning", "compliance-soft", "objects[0].compliance[0]"),
        ("warning", "compliance-soft", "objects[0].compliance[4]"),
    ]
    with pytest.raises(itasc_spec.SpecError, match="out of the controller's range"):
        _codes(tmp_path, (comp, "compliance: [1.01, 0, 0, 0, 0, 0]"))  # the loader's range
    with pytest.raises(itasc_spec.SpecError, match="looks like a stiffness"):
        _codes(tmp_path, (comp, "compliance: [0, 0, 100, 0, 0, 0]"))


def test_reach_thresholds(tmp_path: Path) -> None:
    # the LWR reaches R = 1.1785 m; the tool is flagged beyond 2 R
    tool = "tool: {xyz: [0, 0, 0.1]"
    assert _codes(tmp_path, (tool, "tool: {xyz: [0, 0, 2.35]")) == []
    assert _codes(tmp_path, (tool, "tool: {xyz: [0, 0, 2.36]")) == [
        ("warning", "length-reach", "robot.tool.xyz")
    ]
    # an object beyond 2 (R + L) = 2.557 m from the base
    pose = "pose: {xyz: [-1, 0, 0.5]"
    assert _codes(tmp_path, (pose, "pose: {xyz: [-2.5, 0, 0.5]")) == []
    assert _codes(tmp_path, (pose, "pose: {xyz: [-2.6, 0, 0.5]")) == [
        ("warning", "length-reach", "objects[0].pose.xyz")
    ]


def _error_per_step(kp_period: float, steps: int = 4) -> np.ndarray:
    """e_{k+1}/e_k of a position output in the step Function's own loop, with a robot that
    follows q_cmd exactly (q ← q_cmd_next) and a small set-point step on h."""
    model = itasc_spec.load(CYLINDER_SPEC, {"h": "position", "theta": "position"})
    step = model.step_function()
    inputs = model.default_inputs()
    inputs["kp"] = np.full(model.m, kp_period / float(inputs["period"]))
    inputs["damping"] = np.array([0.0])
    y_d = inputs["y_d"].copy()
    y_d[0] += 1e-5  # h
    inputs["y_d"] = y_d
    errors = []
    for _ in range(steps + 1):
        out = step(**inputs)
        y = np.asarray(out["y"]).ravel()
        errors.append(y[0] - y_d[0])
        q = np.asarray(out["q_cmd_next"]).ravel()
        inputs.update(q=q, q_cmd=q, chi_f_guess=np.asarray(out["chi_f"]).ravel())
    e = np.array(errors)
    return e[1:] / e[:-1]


@pytest.mark.parametrize("kp_period", [0.2, 0.5, 1.5, 2.5])
def test_the_error_is_multiplied_by_one_minus_kp_period(kp_period: float) -> None:
    """The derivation in docs/spec.md, against the generated controller: monotone below 1,
    sign flips between 1 and 2, growth from 2 on (the recursion is linear for small errors)."""
    ratios = _error_per_step(kp_period)
    np.testing.assert_allclose(ratios, 1.0 - kp_period, atol=2e-3)


def test_the_thresholds_are_written_in_the_docs() -> None:
    text = (ROOT / "docs" / "spec.md").read_text(encoding="utf-8")
    for phrase in (
        "## Plausibility checks",
        "\\|value\\| > 2π = 6.2832",
        "a tool longer than 2 R",
        "farther than 2 (R + L)",
        "above 1e-2 m/N (linear) or 0.1 rad/(N·m) (angular)",
        "1/4 < K_p·T ≤ 1",
        "the loader refuses K_p·T > 1",
        "[1e-4 s, 0.1 s]",
        "e_{k+1} = (1 − K_p T) e_k",
        "z² − z + K_p T = 0",
    ):
        assert phrase in text, phrase


# --- the structural rank of a VKC, against finite differences of a plain NumPy pose -------------


def _pose(types: tuple[PrimitiveType, ...], chi: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    for p, v in zip(types, chi, strict=True):
        axis = "xyz".index(p.value[-1])
        step = np.eye(4)
        if p.value.startswith("rot"):
            c, s = math.cos(v), math.sin(v)
            i, j = [k for k in range(3) if k != axis]
            step[i, i], step[i, j], step[j, i], step[j, j] = c, -s, s, c
        else:
            step[axis, 3] = v
        t = t @ step
    return t


def _reference_rank(types: tuple[PrimitiveType, ...], rng: np.random.Generator) -> int:
    """Rank of d(p, R)/dχ (12×6, central differences) at random χ, the largest of three: the
    map from the twist to (ṗ, Ṙ) is injective, so it is the rank of J_vkc."""
    best = 0
    for _ in range(3):
        chi = rng.uniform(-math.pi, math.pi, 6)
        cols = []
        for k in range(6):
            d = np.zeros(6)
            d[k] = 1e-6
            diff = _pose(types, chi + d)[:3, :] - _pose(types, chi - d)[:3, :]
            cols.append(diff.ravel() / 2e-6)
        s = np.linalg.svd(np.array(cols).T, compute_uv=False)
        best = max(best, int(np.sum(s > 1e-6 * s[0])))
    return best


def test_generic_rank_agrees_with_the_reference() -> None:
    rng = np.random.default_rng(7)
    all_types = list(PrimitiveType)
    sample = [tuple(rng.choice(all_types, 6)) for _ in range(150)]
    sample += [
        tuple(PrimitiveType(t) for t in seq)
        for seq in (
            ("trans_x", "trans_x", "trans_z", "rot_z", "rot_y", "rot_x"),
            ("trans_z", "rot_z", "trans_z", "rot_x", "rot_y", "rot_z"),
            ("trans_x", "trans_y", "trans_z", "rot_z", "rot_z", "rot_x"),
            ("trans_x", "trans_y", "trans_z", "rot_z", "rot_x", "rot_z"),
            ("trans_z", "rot_z", "trans_y", "rot_x", "rot_y", "rot_z"),
        )
    ]
    ranks = [(generic_rank(s)[0], _reference_rank(s, rng)) for s in sample]
    assert all(a == b for a, b in ranks), [
        (s, r) for s, r in zip(sample, ranks, strict=True) if r[0] != r[1]
    ]
    assert {a for a, _ in ranks} >= {4, 5, 6}  # the sample holds regular and singular chains


def test_every_order_of_three_translations_and_three_rotations_is_regular() -> None:
    for seq in itertools.permutations(PrimitiveType):
        assert generic_rank(seq)[0] == 6, seq
