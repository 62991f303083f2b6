"""Pictures of a run, headless (``MUJOCO_GL=egl``), for any robot: a few PNG frames
(:class:`FrameRecorder`, ``simulate --render``) and a short animation (:class:`Animation`,
``simulate --animate``: a GIF written with Pillow, real-time playback).

Both are observers of :func:`runtime.loop.run` (called after every control step with the time
and the plant); :func:`recorders` makes the ones a command asked for as one observer. The
camera frames the arm from the side of its reach (:func:`default_camera`); the LWR keeps the
view of the paper's set-up.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from runtime.plant import LwrPlant, Plant

Observer = Callable[[float, Plant], None]

ANIMATION_FPS = 25.0  # frames per simulated second, at most
ANIMATION_MAX_FRAMES = 400  # a longer run is sampled more sparsely (and plays faster)


def default_camera(plant: Plant) -> object:
    """A free camera that frames the arm at its current pose: looking at the middle of the
    base and the tool, from 45° beside the direction of the reach, 20° from above; the LWR's
    is the view of the paper's table."""
    import mujoco

    cam = mujoco.MjvCamera()
    if isinstance(plant, LwrPlant):
        cam.lookat[:] = (-0.6, 0.0, 0.45)
        cam.distance, cam.azimuth, cam.elevation = 2.2, 135.0, -20.0
        return cam
    m, d = plant.model, plant.data
    base = d.xpos[m.jnt_bodyid[m.joint(plant.joint_names[0]).id]]
    tool = plant.tool_position()
    points = np.vstack([d.xpos[1:], tool])
    reach = tool[:2] - base[:2]
    size = float(np.ptp(points, axis=0).max())
    cam.lookat[:] = 0.5 * (base + tool) + np.array([0.0, 0.0, 0.1 * size])
    cam.distance = max(1.2, 2.2 * size)
    direction = math.degrees(math.atan2(reach[1], reach[0])) if np.any(reach) else 0.0
    cam.azimuth, cam.elevation = direction - 45.0, -20.0
    return cam


class _Renderer:
    def __init__(self, plant: Plant, size: tuple[int, int]) -> None:
        os.environ.setdefault("MUJOCO_GL", "egl")
        import mujoco

        self.renderer = mujoco.Renderer(plant.model, height=size[0], width=size[1])
        self.camera = default_camera(plant)

    def frame(self, plant: Plant) -> np.ndarray:
        self.renderer.update_scene(plant.data, self.camera)
        return np.asarray(self.renderer.render())

    def close(self) -> None:
        self.renderer.close()


class FrameRecorder:
    """Called every step by the loop; saves a PNG at each of ``times``."""

    def __init__(
        self, plant: Plant, times: list[float], out: Path, size: tuple[int, int] = (480, 640)
    ):
        self._renderer = _Renderer(plant, size)
        self.times = sorted(times)
        self.out = out
        self.paths: list[Path] = []
        out.mkdir(parents=True, exist_ok=True)

    def __call__(self, t: float, plant: Plant) -> None:
        if not self.times or t + 1e-9 < self.times[0]:
            return
        self.times.pop(0)
        path = self.out / f"frame_{t:06.2f}s.png"
        _write_png(path, self._renderer.frame(plant))
        self.paths.append(path)

    def close(self) -> None:
        self._renderer.close()


class Animation:
    """Called every step by the loop; keeps a frame every ``1 / fps`` simulated seconds and
    writes them as a looping GIF at :meth:`close` (played in real time, or faster when the run
    is longer than ``max_frames / fps`` s)."""

    def __init__(
        self,
        plant: Plant,
        path: Path,
        duration: float,
        fps: float = ANIMATION_FPS,
        size: tuple[int, int] = (360, 480),
        max_frames: int = ANIMATION_MAX_FRAMES,
    ) -> None:
        self._renderer = _Renderer(plant, size)
        self.path = path
        frames = min(max_frames, max(1, math.ceil(duration * fps)))
        self.every = max(1, round(duration / frames / plant.dt))  # steps between frames
        self.frame_ms = max(20, round(1000.0 / fps))  # GIF delays are in 10 ms
        self.frames: list[object] = []
        self._k = 0

    def __call__(self, t: float, plant: Plant) -> None:
        if self._k % self.every == 0:
            from PIL import Image

            rgb = Image.fromarray(self._renderer.frame(plant))
            self.frames.append(rgb.quantize(colors=128, method=Image.Quantize.MEDIANCUT))
        self._k += 1

    def close(self) -> Path | None:
        """Write the GIF (if any frame was taken); returns its path."""
        self._renderer.close()
        if not self.frames:
            return None
        self.path.parent.mkdir(parents=True, exist_ok=True)
        first, *rest = self.frames
        first.save(  # type: ignore[attr-defined]
            self.path, save_all=True, append_images=rest, duration=self.frame_ms, loop=0
        )
        return self.path


class Recorders:
    """The frames and animation a command asked for, as one observer of the loop."""

    def __init__(
        self, plant: Plant, out: Path, duration: float, render: bool, animate: bool
    ) -> None:
        self.frames = None
        self.animation = None
        if render:
            times = list(np.linspace(0.0, duration - 0.01, 4))
            self.frames = FrameRecorder(plant, times, out / "frames")
        if animate:
            self.animation = Animation(plant, out / "animation.gif", duration)

    def __call__(self, t: float, plant: Plant) -> None:
        if self.frames is not None:
            self.frames(t, plant)
        if self.animation is not None:
            self.animation(t, plant)

    def close(self) -> list[Path]:
        """Finish; the files written (frames, then the animation)."""
        paths: list[Path] = []
        if self.frames is not None:
            self.frames.close()
            paths += self.frames.paths
        if self.animation is not None and (gif := self.animation.close()) is not None:
            paths.append(gif)
        return paths


def recorders(
    plant: Plant, out: Path, duration: float, render: bool = False, animate: bool = False
) -> Recorders | None:
    """One observer for ``--render`` (4 PNG frames in ``out/frames``) and ``--animate``
    (``out/animation.gif``), or None if neither was asked for."""
    if not render and not animate:
        return None
    return Recorders(plant, out, duration, render, animate)


def render_still(plant: Plant, path: Path, size: tuple[int, int] = (480, 640)) -> Path:
    """One PNG of the plant as it is."""
    renderer = _Renderer(plant, size)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _write_png(path, renderer.frame(plant))
    finally:
        renderer.close()
    return path


def _write_png(path: Path, rgb: np.ndarray) -> None:
    import matplotlib.image

    matplotlib.image.imsave(path, rgb)
