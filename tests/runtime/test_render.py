"""Pictures for any robot (issue 13, item 6): ``--render`` frames and the ``--animate`` GIF,
headless (MUJOCO_GL=egl)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import itasc_spec
from runtime.commands import simulate
from runtime.plant import make_plant
from runtime.plant_build import PlantWarning
from runtime.render import Animation, FrameRecorder
from runtime.scenario import load_scenario, scenario_path
from tests.conftest import ROOT
from tests.runtime import capsule_arm

ORANGE = np.array([255, 125, 0])  # the capsules' colour


def _orange_pixels(rgb: np.ndarray) -> int:
    return int((np.abs(rgb[..., :3].astype(int) - ORANGE).max(axis=-1) < 60).sum())


@pytest.fixture
def capsule_plant(tmp_path: Path):  # type: ignore[no-untyped-def]
    model = itasc_spec.load(capsule_arm.write_spec(tmp_path))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlantWarning)
        plant = make_plant(model)
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    plant.set_joint_impedance(np.array(model.spec.robot.joint_stiffness), 20.0)
    return plant, q0


def test_frames_of_a_new_robot_show_it(capsule_plant, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plant, _ = capsule_plant
    rec = FrameRecorder(plant, [0.0], tmp_path / "frames", size=(120, 160))
    rec(0.0, plant)
    rec.close()
    (path,) = rec.paths
    rgb = np.asarray(Image.open(path).convert("RGB"))
    assert rgb.shape == (120, 160, 3)
    assert _orange_pixels(rgb) > 100  # the arm is in the picture, not off-camera


def test_an_animation_of_a_run(capsule_plant, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    plant, q0 = capsule_plant
    anim = Animation(plant, tmp_path / "run.gif", duration=0.2, size=(90, 120))
    q_cmd = q0.copy()
    for k in range(round(0.2 / plant.dt)):
        q_cmd[0] = q0[0] + 2.0 * k * plant.dt  # turn about the base: the frames differ
        plant.advance(q_cmd)
        anim(k * plant.dt, plant)
    path = anim.close()
    assert path == tmp_path / "run.gif"
    with Image.open(path) as gif:
        assert gif.n_frames == 5  # 25 frames per simulated second
        assert gif.info["duration"] == 40  # played in real time
        frames = []
        for i in range(gif.n_frames):
            gif.seek(i)
            frames.append(np.asarray(gif.convert("RGB")))
    assert _orange_pixels(frames[0]) > 100
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).max() > 0


def test_simulate_animates_and_renders(tmp_path: Path) -> None:
    sc = load_scenario(scenario_path(1)).shortened(0.3)
    summary = simulate(None, replace(sc), "casadi", tmp_path, render=True, animate=True, quiet=True)
    gif = tmp_path / "animation.gif"
    assert gif in summary.images and gif.stat().st_size > 0
    assert len(list((tmp_path / "frames").glob("*.png"))) == 4
    assert "animation.gif" in (tmp_path / "summary.md").read_text()


def test_the_plant_command_draws_any_robot(tmp_path: Path) -> None:
    out = tmp_path / "ur5.png"
    spec = ROOT / "specs" / "examples" / "ur5_surface.yaml"
    res = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "plant", str(spec), "--render", str(out)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    assert "wrist_3_joint | 1000 |" in res.stdout and "tip frame vs the URDF" in res.stdout
    assert np.asarray(Image.open(out)).std() > 10


def test_the_plant_command_warns_in_one_line(tmp_path: Path) -> None:
    spec = capsule_arm.write_spec(tmp_path, meshes=True)
    res = subprocess.run(
        [sys.executable, str(ROOT / "cli.py"), "plant", str(spec)],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert res.returncode == 0, res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("warning: ") and "capsules along the link" in line
