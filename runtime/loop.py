"""The closed loop at 1 kHz: plant → sensing → generated controller → joint command → plant."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from itasc_spec.backends.base import Batch, Controller, make_batch
from itasc_spec.errors import ClosureError, Location, SpecError
from itasc_spec.model import Model
from itasc_spec.model.status import Status
from runtime.plant import Plant
from runtime.profiles import Trapezoid
from runtime.scenario import Scenario

JOINT_DAMPING_RATIO = 0.7  # ζ of the LWR-like joint impedance: D = 2 ζ sqrt(K_q M_ii)


@dataclass
class RunLog:
    """Everything a run records, one row per control period."""

    t: np.ndarray
    q: np.ndarray
    q_cmd: np.ndarray
    y: np.ndarray
    y_d: np.ndarray
    ydot_d: np.ndarray  # ẏ_d° of eq. 25
    tau_y: np.ndarray
    tau_y_d: np.ndarray
    w: np.ndarray
    status: np.ndarray
    closure_residual: np.ndarray
    tool: np.ndarray  # tool point, world [m]
    f_applied: np.ndarray  # push + hand force at the tool, world [N]
    f_feature: np.ndarray  # that force as feature forces J_vkcᵀ w on the robot (task 0)
    f_contact: np.ndarray  # contact force on the arm, world [N]
    C_y: np.ndarray
    row_names: tuple[str, ...]

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        out["row_names"] = np.array(self.row_names)
        return out


def row_index(model: Model, name: str) -> int:
    """An output by coordinate (``h``), ``task.coord`` or ``joint:NAME``."""
    for r in model.rows:
        if name in (r.name, f"{r.task}.{r.name}"):
            return r.index
    raise SpecError(
        Location(model.spec.source),
        f"output '{name}'",
        "the experiment needs this output and the spec has none",
        ", ".join(r.name for r in model.rows),
    )


def joint_damping(plant: Plant, q0: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """D_ii = 2 ζ sqrt(K_ii M_ii) with M the joint-space inertia (rotor included) at q0."""
    d = mujoco.MjData(plant.model)
    d.qpos[: plant.n] = q0
    mujoco.mj_forward(plant.model, d)
    full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, d, full)
    return 2.0 * JOINT_DAMPING_RATIO * np.sqrt(stiffness * np.diag(full)[: plant.n])


class Setpoints:
    """y_d, ẏ_d, τ_y,d, τ̇_y,d at any time, from the scenario's chained trapezoidal moves."""

    def __init__(self, model: Model, scenario: Scenario, y0: np.ndarray) -> None:
        m = model.m
        tau0 = np.zeros(m)
        for name, value in scenario.initial_force.items():
            tau0[row_index(model, name)] = value
        self.y0, self.tau0 = y0.copy(), tau0
        self.position: list[list[Trapezoid]] = [[] for _ in range(m)]
        self.force: list[list[Trapezoid]] = [[] for _ in range(m)]
        last_y, last_tau = y0.copy(), tau0.copy()
        for mv in sorted(scenario.moves, key=lambda x: x.start):
            i = row_index(model, mv.output)
            if mv.kind == "position":
                self.position[i].append(Trapezoid(mv.start, mv.duration, last_y[i], mv.to))
                last_y[i] = mv.to
            else:
                self.force[i].append(Trapezoid(mv.start, mv.duration, last_tau[i], mv.to))
                last_tau[i] = mv.to

    @staticmethod
    def _eval(moves: list[Trapezoid], initial: float, t: float) -> tuple[float, float]:
        value, rate = initial, 0.0
        for mv in moves:
            if t < mv.t0:
                break
            value, rate = mv(t)
        return value, rate

    @staticmethod
    def _sample(
        moves: list[Trapezoid], initial: float, t: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        value, rate = np.full(t.shape, initial), np.zeros(t.shape)
        started = np.ones(t.shape, dtype=bool)
        for mv in moves:  # as _eval: the last move that has started (moves sorted by start)
            started &= t >= mv.t0
            v, r = mv.sample(t)
            value, rate = np.where(started, v, value), np.where(started, r, rate)
        return value, rate

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        m = self.y0.size
        y_d, y_dd, tau_d, tau_dd = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        for i in range(m):
            y_d[i], y_dd[i] = self._eval(self.position[i], self.y0[i], t)
            tau_d[i], tau_dd[i] = self._eval(self.force[i], self.tau0[i], t)
        return y_d, y_dd, tau_d, tau_dd

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`__call__` at every time of ``t``: four arrays (len(t), m), the same numbers."""
        t = np.asarray(t, dtype=float)
        out = [np.empty((t.size, self.y0.size)) for _ in range(4)]
        for i in range(self.y0.size):
            out[0][:, i], out[1][:, i] = self._sample(self.position[i], self.y0[i], t)
            out[2][:, i], out[3][:, i] = self._sample(self.force[i], self.tau0[i], t)
        return out[0], out[1], out[2], out[3]


def run(
    model: Model,
    scenario: Scenario,
    controller: Controller,
    plant: Plant,
    progress: Callable[[int, int], None] | None = None,
    observer: Callable[[float, Plant], None] | None = None,
) -> RunLog:
    """Simulate ``scenario`` with ``controller`` on ``plant``; returns the log.

    Everything that does not depend on the robot's motion is computed for the whole run before
    the loop (set-points, pushes, weight switches); the controller's inputs and outputs of every
    step are rows of a preallocated batch (:func:`itasc_spec.backends.base.make_batch`), which is
    also the log; the feature projection of the applied force is computed after the loop, for
    the steps with a force. Per step the loop itself only copies q, τ_ext and the tool point.
    The controller's ``reset`` closes the loop at the start (its backend's start-up closure).
    """
    n, m = model.n, model.m
    params = model.default_parameters()
    q0 = np.array(model.spec.robot.nominal_q)
    plant.reset(q0)
    start = controller.reset(q0)  # q_cmd = q0, the loop closed at q0 by the backend
    if int(start["status"]) & Status.CLOSURE_NOT_CONVERGED:
        model.closed_chi(q0)  # the spec's error: which task's warm start does not close
        raise ClosureError(f"{model.spec.name}: the controller's loop does not close at q0")
    y0 = np.asarray(start["y"], dtype=float).ravel()
    setpoints = Setpoints(model, scenario, y0)
    stiffness = np.asarray(params["joint_stiffness"], dtype=float)
    damping = joint_damping(plant, q0, stiffness)
    plant.set_joint_impedance(stiffness, damping)
    dt = plant.dt
    steps = round(scenario.duration / dt)
    t = np.arange(steps) * dt  # = k * dt, as a Python float

    batch = make_batch(controller, steps, n, m)
    inputs = batch.inputs
    inputs["y_d"], inputs["y_d_dot"], inputs["tau_y_d"], inputs["tau_y_d_dot"] = setpoints.sample(t)
    q_in, tau_in = inputs["q"], inputs["tau_ext"]

    # weight switches: the step at which each applies, and w of every step; the run starts
    # from the spec's weights even if an earlier run on this controller switched them
    w = np.asarray(params["w"], dtype=float).copy()
    controller.set_parameters({"w": w})
    w_log = np.empty((steps, m))
    w_log[:] = w
    switch_at: list[tuple[int, np.ndarray]] = []
    for sw in sorted(scenario.switches, key=lambda s: s.t):
        reached = np.flatnonzero(t >= sw.t)
        if reached.size == 0:
            break
        w = w.copy()
        w[row_index(model, sw.output)] = sw.weight
        switch_at.append((int(reached[0]), w))
        w_log[reached[0] :] = w

    # the applied force: pushes for the whole run; the hands add theirs in the loop
    force = np.zeros((steps, 3))
    for push in scenario.pushes:
        force += push.sample(t)
    hands = list(enumerate(scenario.hands))
    hand_from = min((h.start for _, h in hands), default=np.inf)
    hand_to = max((h.stop for _, h in hands), default=-np.inf)
    if scenario.pads:  # state-dependent forces all along
        hand_from, hand_to = -np.inf, np.inf
    anchors: dict[int, np.ndarray] = {}

    tool = np.zeros((steps, 3))
    rot = np.zeros((steps, 3, 3))  # tool rotation, at the steps with a force
    f_contact = np.zeros((steps, 3))
    tau_ext = np.zeros(n)
    sense = plant.tau_ext_estimated if scenario.sensing == "estimated" else plant.tau_ext_true
    q_now, tool_pos, tool_rot = plant.qpos_view, plant.tool_position(), plant.tool_rotation()
    advance, step, set_force = plant.advance, batch.step, plant.set_external_force
    times: list[float] = t.tolist()  # Python scalars: cheap per step
    pushed: list[bool] = np.asarray(force.any(axis=1), dtype=bool).tolist()
    q_next: np.ndarray | None = None
    next_switch = switch_at[0][0] if switch_at else steps
    wrench_on = False
    for k in range(steps):
        if k == next_switch:
            while switch_at and switch_at[0][0] == k:
                controller.set_parameters({"w": switch_at.pop(0)[1]})
            next_switch = switch_at[0][0] if switch_at else steps
        tool[k] = tool_pos
        tk = times[k]
        on = pushed[k]
        if hand_from <= tk < hand_to:
            f = force[k]
            vel = (tool[k] - tool[k - 1]) / dt if k > 0 else np.zeros(3)
            for h, hand in hands:
                if tk >= hand.start and h not in anchors:
                    anchors[h] = tool[k].copy()  # the hand grabs the tool where it is
                if h in anchors:
                    f += hand.force(tk, anchors[h], tool[k], vel)
            for pad in scenario.pads:
                f += pad.force(tool[k], vel)
            on = bool(f[0] or f[1] or f[2])
        if on:
            set_force(force[k])
            rot[k] = tool_rot
            wrench_on = True
        elif wrench_on:
            plant.clear_external_wrench()
            wrench_on = False
        q_in[k] = q_now
        tau_in[k] = tau_ext
        step(k)
        if q_next is None:
            q_next = batch.outputs["q_cmd_next"]
        advance(q_next[k])
        sense(tau_ext)
        if plant.contact_active:
            plant.contact_force_world(f_contact[k])
        if observer is not None:
            observer(tk, plant)
        if progress is not None and k % 500 == 0:
            progress(k, steps)
    if progress is not None:
        progress(steps, steps)
    return _log(model, batch, t, w_log, tool, force, rot, f_contact)


def _columns(batch: Batch, name: str) -> np.ndarray:
    """A logged output, one row per step, in the step Function's shape (matrices 2-D)."""
    raw = batch.outputs[name]
    rows, cols = batch.shapes[name]
    if cols == 1:
        return np.array(raw, dtype=float)
    return np.ascontiguousarray(raw.reshape(-1, cols, rows).transpose(0, 2, 1), dtype=float)


def _log(
    model: Model,
    batch: Batch,
    t: np.ndarray,
    w: np.ndarray,
    tool: np.ndarray,
    force: np.ndarray,
    rot: np.ndarray,
    f_contact: np.ndarray,
) -> RunLog:
    steps, m = t.size, model.m
    out, inputs = batch.outputs, batch.inputs
    names = out.dtype.names or ()
    # the applied force as generalised forces on the robot along task 0's coordinates:
    # J_vkcᵀ [R_toolᵀ f; 0] (zero where no force is applied)
    task0 = model.spec.loop_tasks[0]
    coord_rows = [
        (list(task0.coords).index(r.coord), r.index)
        for r in model.rows
        if r.task == task0.name and r.coord
    ]
    f_feature = np.zeros((steps, m))
    on = np.flatnonzero(force.any(axis=1))
    if on.size:
        j_vkc = _columns(batch, "J_vkc")[on, :6, :]
        wrench = np.zeros((on.size, 6))
        wrench[:, :3] = np.einsum("kji,kj->ki", rot[on], force[on])
        f_feat = np.einsum("kij,ki->kj", j_vkc, wrench)
        for c, r in coord_rows:
            f_feature[on, r] = f_feat[:, c]
    status = (
        np.array(out["status"], dtype=np.int32)
        if "status" in names
        else np.zeros(steps, dtype=np.int32)
    )
    return RunLog(
        t=t,
        q=np.array(inputs["q"]),
        q_cmd=_columns(batch, "q_cmd_next"),
        y=_columns(batch, "y"),
        y_d=np.array(inputs["y_d"]),
        ydot_d=_columns(batch, "ydot_d"),
        tau_y=_columns(batch, "tau_y"),
        tau_y_d=np.array(inputs["tau_y_d"]),
        w=w,
        status=status,
        closure_residual=np.max(out["closure_residual"], axis=1),
        tool=tool,
        f_applied=force,
        f_feature=f_feature,
        f_contact=f_contact,
        C_y=_columns(batch, "C_y"),
        row_names=tuple(r.name for r in model.rows),
    )
