"""The closed loop at 1 kHz: plant → sensing → generated controller → joint command → plant."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from itasc_spec.backends.base import Batch, Controller, make_batch
from itasc_spec.errors import ClosureError, Location
from itasc_spec.model import Model
from itasc_spec.model.status import Status
from runtime.faults import FaultInjector
from runtime.plant import Plant
from runtime.plant_model import TOOL_SITE
from runtime.profiles import Series, Step, Trapezoid
from runtime.scenario import Profile, Ref, Scenario, output_index

if TYPE_CHECKING:
    from runtime.metrics import Figure

JOINT_DAMPING_RATIO = 0.7  # ζ of the LWR-like joint impedance: D = 2 ζ sqrt(K_q M_ii)


@dataclass
class RunLog:
    """Everything a run records, one row per control period: the controller's inputs and
    outputs (``q`` is what it was given, ``q_true`` the plant's joints: they differ under a
    measurement fault), the tool, the forces at it. ``log["y"]`` is ``log.y``;
    :meth:`output` one output's column by its label; :meth:`arrays` every array by name."""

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
    f_applied: np.ndarray  # push + hand + pad force at the tool, world [N]
    f_feature: np.ndarray  # that force as generalised forces J_vkcᵀ w on the robot, per output
    f_contact: np.ndarray  # contact force on the arm, world [N]
    C_y: np.ndarray
    row_names: tuple[str, ...]
    chi_f: np.ndarray | None = None
    q_true: np.ndarray | None = None
    f_contact_feature: np.ndarray | None = None  # the contact force as f_feature, at the tool
    labels: tuple[str, ...] = ()  # task.name of each output: the signal table's labels
    # filled by runtime.simulate: the scenario's figures, and what the run was
    figures: list[Figure] = field(default_factory=list)
    baseline: RunLog | None = None  # the scenario without its faults, for the kinds comparing
    model: Model | None = None
    scenario: Scenario | None = None
    backend: str = ""
    wall_time: float = 0.0  # [s]

    def arrays(self) -> dict[str, np.ndarray]:
        out = {k: v for k, v in self.__dict__.items() if isinstance(v, np.ndarray)}
        out["row_names"] = np.array(self.row_names)
        if self.labels:
            out["labels"] = np.array(self.labels)
        return out

    def __getitem__(self, name: str) -> np.ndarray:
        return self.arrays()[name]

    def output(self, name: str, signal: str = "y") -> np.ndarray:
        """One output's column of ``signal`` (y, y_d, tau_y, tau_y_d, w, ...), by its label
        (``cyl.h``) or unique short name (``h``)."""
        names = list(self.labels or self.row_names)
        short = list(self.row_names)
        if name in names:
            i = names.index(name)
        elif short.count(name) == 1:
            i = short.index(name)
        else:
            raise KeyError(f"no output {name!r}; the outputs are {', '.join(names)}")
        return np.asarray(getattr(self, signal))[:, i]

    @property
    def passed(self) -> bool:
        """Every figure with a bound met it."""
        return all(f.passed is not False for f in self.figures)

    def plot(self, folder: str | Path) -> list[Path]:
        """The run's figures as PNGs in ``folder`` (outputs, forces, tool path)."""
        from runtime.plots import plot_run

        assert self.model is not None and self.scenario is not None, "a log of runtime.simulate"
        return plot_run(self, self.model, self.scenario, Path(folder))

    def save(self, path: str | Path) -> Path:
        """Every array into one ``.npz`` (``numpy.load`` reads it back by name)."""
        np.savez_compressed(Path(path), allow_pickle=False, **self.arrays())
        return Path(path)

    @property
    def f_external(self) -> np.ndarray:
        """Applied and contact forces together, as generalised forces on the robot."""
        if self.f_contact_feature is None:
            return self.f_feature
        return self.f_feature + self.f_contact_feature


def row_index(model: Model, name: str) -> int:
    """An output by label (``cyl.h``), unique short name (``h``) or ``joint:NAME``."""
    return output_index(model.spec, Ref(name, Location(model.spec.source)))


def joint_damping(plant: Plant, q0: np.ndarray, stiffness: np.ndarray) -> np.ndarray:
    """D_ii = 2 ζ sqrt(K_ii M_ii) with M the joint-space inertia (rotor included) at q0."""
    d = mujoco.MjData(plant.model)
    d.qpos[: plant.n] = q0
    mujoco.mj_forward(plant.model, d)
    full = np.zeros((plant.model.nv, plant.model.nv))
    mujoco.mj_fullM(plant.model, d, full)
    return 2.0 * JOINT_DAMPING_RATIO * np.sqrt(stiffness * np.diag(full)[: plant.n])


Piece = Trapezoid | Step | Series


def _chain(profile: Profile, initial: float) -> list[Piece]:
    pieces: list[Piece] = []
    previous = initial
    for seg in profile.segments:
        pieces.append(seg.piece(previous))
        previous = seg.last
    return pieces


class Setpoints:
    """y_d, ẏ_d, τ_y,d, τ̇_y,d at any time, from the scenario's profiles: per output, its
    pieces in time order, each starting from where the previous one ended (y_d from the outputs
    at the start, τ_y,d from 0); the last piece that has started gives the value."""

    def __init__(self, model: Model, scenario: Scenario, y0: np.ndarray) -> None:
        m = model.m
        self.y0, self.tau0 = y0.copy(), np.zeros(m)
        self.position: list[list[Piece]] = [[] for _ in range(m)]
        self.force: list[list[Piece]] = [[] for _ in range(m)]
        for p in scenario.setpoints:
            i = output_index(model.spec, p.output)
            self.position[i] = _chain(p, float(self.y0[i]))
        for p in scenario.forces:
            i = output_index(model.spec, p.output)
            self.force[i] = _chain(p, 0.0)

    @staticmethod
    def _eval(moves: list[Piece], initial: float, t: float) -> tuple[float, float]:
        value, rate = initial, 0.0
        for mv in moves:
            if t < mv.t0:
                break
            value, rate = mv(t)
        return value, rate

    @staticmethod
    def _sample(moves: list[Piece], initial: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        value, rate = np.full(t.shape, initial), np.zeros(t.shape)
        started = np.ones(t.shape, dtype=bool)
        for mv in moves:  # as _eval: the last piece that has started (pieces in time order)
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
    the loop (set-points, pushes, weight switches, when faults act); the controller's inputs and
    outputs of every step are rows of a preallocated batch
    (:func:`itasc_spec.backends.base.make_batch`), which is also the log; the feature projections
    of the applied and contact forces are computed after the loop, for the steps with a force.
    Per step the loop itself only copies q, τ_ext and the tool point. The controller's ``reset``
    closes the loop at the start (its backend's start-up closure).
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
    faults = FaultInjector(model, scenario, t, plant)
    given = {"q": q_in, "tau_ext": tau_in}
    faulty = faults.active

    # weight switches: the step at which each applies, and w of every step; the run starts
    # from the spec's weights even if an earlier run on this controller switched them
    w = np.asarray(params["w"], dtype=float).copy()
    controller.set_parameters({"w": w})
    w_log = np.empty((steps, m))
    w_log[:] = w
    switch_at: list[tuple[int, np.ndarray]] = []
    for sw in sorted(scenario.switches, key=lambda s: s.at):
        reached = np.flatnonzero(t >= sw.at)
        if reached.size == 0:
            break
        w = w.copy()
        w[output_index(model.spec, sw.output)] = sw.weight
        switch_at.append((int(reached[0]), w))
        w_log[reached[0] :] = w

    # the applied force: pushes for the whole run; the hands and pads add theirs in the loop
    force = np.zeros((steps, 3))
    for push in scenario.pushes:
        force += push.sample(t)
    hands = list(enumerate(scenario.hands))
    pads = scenario.environment.pads
    hand_from = min((h.start for _, h in hands), default=np.inf)
    hand_to = max((h.stop for _, h in hands), default=-np.inf)
    if pads:  # state-dependent forces all along
        hand_from, hand_to = -np.inf, np.inf
    anchors: dict[int, np.ndarray] = {}

    tool = np.zeros((steps, 3))
    rot = np.zeros((steps, 3, 3))  # tool rotation, at the steps with a force
    rot_c = np.zeros((steps, 3, 3))  # and at the steps that start in contact
    data = plant.data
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
            for pad in pads:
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
        if faults.any:
            faults.record(k, q_now, tau_ext)
            if faulty[k]:
                faults.apply(k, given)
        step(k)
        if q_next is None:
            q_next = batch.outputs["q_cmd_next"]
        if data.ncon:  # the contacts of the state the step starts from (those it will act on)
            rot_c[k] = tool_rot
        advance(q_next[k])
        sense(tau_ext)
        if plant.contact_active:
            plant.contact_force_world(f_contact[k])
        if observer is not None:
            observer(tk, plant)
        if progress is not None and k % 500 == 0:
            progress(k, steps)
    faults.restore()
    if progress is not None:
        progress(steps, steps)
    q_true = faults.raw["q"] if faults.faults else None
    log = _log(model, batch, t, w_log, tool, force, rot, f_contact, q_true)
    log.f_contact_feature = _contact_features(model, batch, plant, log, rot_c)
    joints = JointProjection(model, plant, log)
    joints.add(log.f_feature, log.f_applied)
    joints.add(log.f_contact_feature, log.f_contact)
    return log


class JointProjection:
    """A world force at the tool point as the generalised forces on the robot along the joint
    outputs: J_pᵀ f at the joint (the tool point's translational Jacobian of the plant, at the
    joints of the step's start)."""

    def __init__(self, model: Model, plant: Plant, log: RunLog) -> None:
        joints = [j.name for j in model.spec.robot.joints]
        self.rows = [(joints.index(r.joint), r.index) for r in model.rows if r.joint is not None]
        self.plant, self.q = plant, (log.q if log.q_true is None else log.q_true)

    def add(self, features: np.ndarray, force: np.ndarray) -> None:
        if not self.rows:
            return
        m, n = self.plant.model, self.plant.n
        names = [m.site(i).name for i in range(m.nsite)]
        site = (
            names.index(TOOL_SITE)
            if TOOL_SITE in names
            else names.index(self.plant.arm.flange_site)
        )
        data = mujoco.MjData(m)
        jacp = np.zeros((3, m.nv))
        for k in np.flatnonzero(force.any(axis=1)).tolist():
            data.qpos[:n] = self.q[k]
            mujoco.mj_kinematics(m, data)
            mujoco.mj_comPos(m, data)
            mujoco.mj_jacSite(m, data, jacp, None, site)
            tau = jacp[:, :n].T @ force[k]
            for j, r in self.rows:
                features[k, r] = tau[j]


def _feature_rows(model: Model) -> list[tuple[int, int]]:
    """(VKC coordinate, output row) of the first loop task's coordinate outputs."""
    task0 = model.spec.loop_tasks[0]
    return [
        (list(task0.coords).index(r.coord), r.index)
        for r in model.rows
        if r.task == task0.name and r.coord
    ]


def _features(
    model: Model, batch: Batch, on: np.ndarray, rot: np.ndarray, force: np.ndarray, steps: int
) -> np.ndarray:
    """World forces at the tool (``force``, rotations ``rot``, at the steps ``on``) as
    generalised forces on the robot along the first loop task's outputs: J_vkcᵀ [Rᵀ f; 0]."""
    out = np.zeros((steps, model.m))
    if on.size:
        j_vkc = _held_filled(_columns(batch, "J_vkc"))[on, :6, :]
        wrench = np.zeros((on.size, 6))
        wrench[:, :3] = np.einsum("kji,kj->ki", rot, force)
        f_feat = np.einsum("kij,ki->kj", j_vkc, wrench)
        for c, r in _feature_rows(model):
            out[on, r] = f_feat[:, c]
    return out


def _held_filled(x: np.ndarray) -> np.ndarray:
    """``x`` (one row per step) with the rows of held steps (not finite: nothing computed) the
    last computed one before them (the first computed one at the start): what a force at a
    held step projects through, the pose having moved by a held command's worth at most."""
    good = np.isfinite(x).reshape(x.shape[0], -1).all(axis=1)
    if good.all() or not good.any():
        return x
    last = np.maximum.accumulate(np.where(good, np.arange(good.size), -1))
    last[last < 0] = int(np.argmax(good))
    return x[last]


def _contact_features(
    model: Model, batch: Batch, plant: Plant, log: RunLog, rot: np.ndarray
) -> np.ndarray:
    """The contact force on the arm as if it acted at the tool point (it does when the tool
    touches a surface), projected like the applied force, with the tool's rotation at the
    start of each step with a contact (recorded in the loop; by forward kinematics of the
    plant's joints then for a step the loop did not see start in contact)."""
    on = np.flatnonzero(log.f_contact.any(axis=1))
    rot = rot[on]
    missing = np.flatnonzero(~rot.any(axis=(1, 2)))
    q = log.q if log.q_true is None else log.q_true
    for i in missing.tolist():
        rot[i] = plant.tool_pose(q[on[i]])[:3, :3]
    return _features(model, batch, on, rot, log.f_contact[on], log.t.size)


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
    q_true: np.ndarray | None = None,
) -> RunLog:
    steps = t.size
    out, inputs = batch.outputs, batch.inputs
    names = out.dtype.names or ()
    on = np.flatnonzero(force.any(axis=1))
    f_feature = _features(model, batch, on, rot[on], force[on], steps)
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
        chi_f=_columns(batch, "chi_f"),
        q_true=None if q_true is None else q_true.copy(),
        labels=tuple(r.label for r in model.rows),
    )
