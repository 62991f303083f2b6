"""PNG figures of a run, in the spirit of the paper's Figs. 4-8."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from itasc_spec.model import Model
from runtime.loop import RunLog, row_index
from runtime.scenario import Scenario

_UNITS = {"h": "m", "theta": "rad", "r": "m"}
_FORCE_UNITS = {"h": "N", "theta": "N·m", "r": "N"}


def plot_run(log: RunLog, model: Model, sc: Scenario, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    return [_outputs(log, model, sc, out), _forces(log, model, sc, out), _path(log, model, sc, out)]


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _outputs(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, name in zip(axes, ("h", "theta", "r"), strict=True):
        i = row_index(model, name)
        ax.plot(log.t, log.y[:, i], label=f"{name}")
        ax.plot(log.t, log.y_d[:, i], "--", label=f"{name}$_d$")
        ax.set_ylabel(f"{name} [{_UNITS[name]}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Experiment {sc.number}: {sc.title} — outputs")
    return _save(fig, out / "outputs.png")


def _forces(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for ax, name in zip(axes, ("h", "theta"), strict=True):
        i = row_index(model, name)
        ax.plot(log.t, log.tau_y[:, i], label=rf"$\tau_{{{name}}}$ (controller)")
        ax.plot(log.t, log.tau_y_d[:, i], "--", label=rf"$\tau_{{{name},d}}$")
        ax.plot(log.t, -log.f_feature[:, i], ":", label="applied push (on the env.)")
        if name == "h" and np.any(log.f_contact):
            ax.plot(log.t, -log.f_contact[:, 2], "-.", label="true contact (robot on table)")
        ax.set_ylabel(f"{_FORCE_UNITS[name]}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(f"Experiment {sc.number}: generalised forces exerted by the robot")
    return _save(fig, out / "forces.png")


def _path(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    fig = plt.figure(figsize=(9, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    h, th, r = (row_index(model, c) for c in ("h", "theta", "r"))
    radius = float(np.abs(log.y[0, r]))
    obj = model.spec.object(model.spec.loop_tasks[0].o1)
    origin = np.zeros(3) if obj is None else np.array(obj.pose.xyz)
    ang = np.linspace(0, 2 * np.pi, 60)
    zs = np.linspace(log.tool[:, 2].min() - 0.05, log.tool[:, 2].max() + 0.05, 2)
    aa, zz = np.meshgrid(ang, zs)
    ax.plot_surface(
        origin[0] + radius * np.cos(aa),
        origin[1] + radius * np.sin(aa),
        zz,  # type: ignore[attr-defined]
        alpha=0.15,
        color="gray",
    )
    ax.plot(log.tool[:, 0], log.tool[:, 1], log.tool[:, 2], lw=1.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")  # type: ignore[attr-defined]
    ax.set_title("tool path and the cylinder")
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.plot(log.y[:, th], log.y[:, h], label="(θ, h)")
    ax2.plot(log.y_d[:, th], log.y_d[:, h], "--", label="set-point")
    ax2.set_xlabel("θ [rad]")
    ax2.set_ylabel("h [m]")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=8)
    ax2.set_title("path on the unrolled cylinder")
    return _save(fig, out / "path.png")
