"""PNG figures of a run, in the spirit of the paper's Figs. 4-8, for any spec: every output
against its set-point, the generalised forces of the outputs that exert or feel one, and the
tool's path with where the set-points put it."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from itasc_spec.model import Model
from runtime.loop import RunLog
from runtime.scenario import Scenario

MAX_PANELS = 9


def plot_run(log: RunLog, model: Model, sc: Scenario, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    return [_outputs(log, model, sc, out), _forces(log, model, sc, out), _path(log, model, sc, out)]


def _save(fig: Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _grid(count: int, height: float) -> tuple[Figure, list]:  # type: ignore[type-arg]
    cols = 1 if count <= 3 else 2
    rows = -(-count // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(8 if cols == 1 else 11, height * rows + 1), sharex=True, squeeze=False
    )
    flat = list(axes.ravel())
    for ax in flat[count:]:
        ax.set_visible(False)
    for ax in flat[max(0, count - cols) : count]:
        ax.set_xlabel("t [s]")
    return fig, flat[:count]


def _outputs(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    rows = model.rows[:MAX_PANELS]
    fig, axes = _grid(len(rows), 2.0)
    for ax, r in zip(axes, rows, strict=True):
        ax.plot(log.t, log.y[:, r.index], label=r.label)
        ax.plot(log.t, log.y_d[:, r.index], "--", label="set-point")
        ax.set_ylabel(f"{r.name} [{r.y_unit}]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{sc.title} — outputs")
    return _save(fig, out / "outputs.png")


def _force_rows(log: RunLog, model: Model) -> list[int]:
    """Outputs in force or impedance at some time, or with a force set-point or felt force."""
    ext = log.f_external
    rows = [
        r.index
        for r in model.rows
        if (log.w[:, r.index] > 0).any()
        or np.any(log.tau_y_d[:, r.index])
        or np.any(ext[:, r.index])
    ]
    return (rows or [r.index for r in model.rows[:2]])[:MAX_PANELS]


def _forces(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    rows = _force_rows(log, model)
    fig, axes = _grid(len(rows), 2.4)
    for ax, i in zip(axes, rows, strict=True):
        r = model.rows[i]
        ax.plot(log.t, log.tau_y[:, i], label=f"τ of {r.label} (controller)")
        ax.plot(log.t, log.tau_y_d[:, i], "--", label="set-point τ_d")
        if np.any(log.f_feature[:, i]):
            ax.plot(log.t, -log.f_feature[:, i], ":", label="applied (on the env.)")
        if log.f_contact_feature is not None and np.any(log.f_contact_feature[:, i]):
            ax.plot(log.t, -log.f_contact_feature[:, i], "-.", label="true contact")
        ax.set_ylabel(r.tau_unit)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(f"{sc.title} — generalised forces exerted by the robot")
    return _save(fig, out / "forces.png")


def _path(log: RunLog, model: Model, sc: Scenario, out: Path) -> Path:
    from runtime.metrics import RunView, tool_points

    fig = plt.figure(figsize=(10, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    task = model.spec.loop_tasks[0]
    obj = model.spec.object(task.o1)
    world_o1 = np.eye(4) if obj is None else obj.pose.matrix()
    everything = np.ones(log.t.size, dtype=bool)
    _, wanted = tool_points(RunView(log, model, sc), task.name, everything)
    wanted_world = wanted @ world_o1[:3, :3].T + world_o1[:3, 3]
    ax.plot(log.tool[:, 0], log.tool[:, 1], log.tool[:, 2], lw=1.5, label="tool")
    ax.plot(
        wanted_world[:, 0], wanted_world[:, 1], wanted_world[:, 2], "--", lw=1.0, label="set-points"
    )
    both = np.vstack([log.tool, wanted_world])
    centre = 0.5 * (both.max(0) + both.min(0))
    half = max(0.01, 0.5 * float((both.max(0) - both.min(0)).max()))  # equal axes, >= 2 cm
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)  # type: ignore[attr-defined]
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")  # type: ignore[attr-defined]
    ax.legend(fontsize=8)
    ax.set_title(f"tool path, world ({task.name}: {task.o1} → {task.o2})")
    ax2 = fig.add_subplot(1, 2, 2)
    first = [r for r in model.rows if r.task == task.name][:2]
    if len(first) == 2:
        a, b = first
        ax2.plot(log.y[:, b.index], log.y[:, a.index], label=f"({b.name}, {a.name})")
        ax2.plot(log.y_d[:, b.index], log.y_d[:, a.index], "--", label="set-point")
        ax2.set_xlabel(f"{b.name} [{b.y_unit}]")
        ax2.set_ylabel(f"{a.name} [{a.y_unit}]")
        ax2.legend(fontsize=8)
    ax2.grid(True, alpha=0.3)
    ax2.set_title(f"path in {task.name}'s first outputs")
    return _save(fig, out / "path.png")
