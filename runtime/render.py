"""Headless frames of the robot on its cylinder (MUJOCO_GL=egl)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from runtime.plant import Plant


class FrameRecorder:
    """Called every step by the loop; saves a PNG at each of ``times``."""

    def __init__(
        self, plant: Plant, times: list[float], out: Path, size: tuple[int, int] = (480, 640)
    ):
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        self._mujoco = mujoco
        self.renderer = mujoco.Renderer(plant.model, height=size[0], width=size[1])
        self.camera = mujoco.MjvCamera()
        self.camera.lookat[:] = (-0.6, 0.0, 0.45)
        self.camera.distance, self.camera.azimuth, self.camera.elevation = 2.2, 135.0, -20.0
        self.times = sorted(times)
        self.out = out
        self.paths: list[Path] = []
        out.mkdir(parents=True, exist_ok=True)

    def __call__(self, t: float, plant: Plant) -> None:
        if not self.times or t + 1e-9 < self.times[0]:
            return
        self.times.pop(0)
        self.renderer.update_scene(plant.data, self.camera)
        pixels = self.renderer.render()
        path = self.out / f"frame_{t:06.2f}s.png"
        _write_png(path, pixels)
        self.paths.append(path)

    def close(self) -> None:
        self.renderer.close()


def _write_png(path: Path, rgb: np.ndarray) -> None:
    import matplotlib.image

    matplotlib.image.imsave(path, rgb)
