"""Assemble the whole controller of one spec into the named CasADi step Function."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from itasc_spec.errors import Location, SpecError, raise_errors
from itasc_spec.model import numeric, se3
from itasc_spec.model.closure import close_loop
from itasc_spec.model.compliance import feature_compliance, joint_compliance, output_compliance
from itasc_spec.model.control import bounded_control_law, solve_joint_velocity
from itasc_spec.model.forces import feature_forces, wrench_from_torques
from itasc_spec.model.layout import Row, compliance_input, compliant_objects, rows_of
from itasc_spec.model.limits import ROUNDING_GUARDS, joint_limits, joint_velocity_bounds
from itasc_spec.model.linalg import column_ratio, hadamard_ratio, solve
from itasc_spec.model.robot import RobotKinematics, robot_kinematics
from itasc_spec.model.signals import Signal, signals
from itasc_spec.model.sns import SNS_TOLERANCES, null_space_joints, sns_joint_velocity
from itasc_spec.model.startup import (
    Startup,
    function_step,
    search,
    seed_count,
    startup_function,
)
from itasc_spec.model.vkc import vkc_spatial_jacobian
from itasc_spec.model.vkc_structure import VkcDefect, vkc_defects
from itasc_spec.robots import read_urdf
from itasc_spec.spec.schema import Spec, TaskSpec


class Model:
    """A validated spec and its symbolic controller."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.rows: tuple[Row, ...] = rows_of(spec)
        self.inputs: tuple[Signal, ...]
        self.outputs: tuple[Signal, ...]
        self.inputs, self.outputs = signals(spec)
        self.n = len(spec.robot.joints)
        self.m = len(self.rows)
        self.n_tasks = len(spec.loop_tasks)  # the loops closed: χ_f has 6 entries per loop

    # --- symbolic ------------------------------------------------------------------------------

    @functools.cached_property
    def _symbols(self) -> dict[str, ca.SX]:
        return {s.name: ca.SX.sym(s.name, *s.shape) for s in self.inputs}

    def moving_joints(self, o2: str) -> int:
        """How many of the robot's joints (the first k, from the root) move ``o2``."""
        robot = self.spec.robot
        if o2 == "tool":
            return self.n
        return read_urdf(Path(robot.urdf)).links_on(robot.tip)[o2]

    def kinematics(self, q: ca.SX, o2: str) -> RobotKinematics:
        """T_w_o2(q) and J_r (6×n) of ``o2``: the tool, the tip or any link the joints move
        (the columns of the joints beyond that link are zero)."""
        robot = self.spec.robot
        link = robot.tip if o2 == "tool" else o2
        chain = read_urdf(Path(robot.urdf)).chain(link)
        tool = robot.tool.matrix() if o2 == "tool" and robot.tool is not None else None
        kin = robot_kinematics(chain, q, robot.base.matrix(), tool)
        k = kin.jacobian.shape[1]
        if k == self.n:
            return kin
        jacobian = ca.horzcat(kin.jacobian, ca.SX.zeros(6, self.n - k))
        return RobotKinematics(kin.pose, jacobian)

    def _object_pose(self, task: TaskSpec) -> np.ndarray:
        obj = self.spec.object(task.o1)
        return np.eye(4) if obj is None else obj.pose.matrix()

    def _task_pose(self, task: TaskSpec, kin: RobotKinematics) -> ca.SX:
        """T_o1_o2(q) from the robot side: the object's pose inverted, then the robot's."""
        return se3.compose(se3.sx(np.linalg.inv(self._object_pose(task))), kin.pose)

    @functools.cached_property
    def _expressions(self) -> dict[str, ca.SX]:
        """Every output's expression (in double: the step Function's)."""
        return self._expressions_in("double")

    @functools.cache  # noqa: B019 (one Model, two precisions: kept as long as the model)
    def _expressions_in(self, real: str) -> dict[str, ca.SX]:
        """Every output's expression: the geometry and eq. 25 (:attr:`_core`), then the joint
        velocity: eq. 8 within the joint limits (SNS, with the rounding tolerances of the C type
        ``real`` the step is computed in) or, with ``solver.limits: off``, eq. 8."""
        s, e = self._symbols, dict(self._core)
        a, ydot = e.pop("_a"), e["ydot_d"]
        args = (s["joint_weights"], s["conflict_weights"], s["damping"])
        if self.spec.solver.limits:
            lb, ub = joint_velocity_bounds(
                joint_limits(self.spec.robot),
                s["q_cmd"],
                s["qdot_d_prev"],
                s["period"],
                ROUNDING_GUARDS[real],
            )
            tol = SNS_TOLERANCES[real]
            ratio = self.spec.solver.motion_ratio
            res = sns_joint_velocity(a, ydot, *args, lb, ub, self.null_space_joints, tol, ratio)
            qdot, scale, saturation = res.qdot, res.scale, res.saturation
        else:
            qdot, scale, saturation = solve_joint_velocity(a, ydot, *args), ca.SX(1.0), None
        return {
            **e,
            "qdot_d": qdot,
            "q_cmd_next": s["q_cmd"] + s["period"] * qdot,
            "task_scale": scale,
            "saturation": ca.SX.zeros(self.n, 1) if saturation is None else saturation,
        }

    @functools.cached_property
    def null_space_joints(self) -> tuple[int, ...]:
        """The joints that move most in the task's null space at the nominal pose (A there,
        :func:`~itasc_spec.model.sns.null_space_joints`): where the limit handling's last stage
        takes its null-space motion from. A at the warm start if the loop does not close at
        nominal_q; () if A is not finite there."""
        try:
            inputs = self.default_inputs()
        except SpecError:
            inputs = self.default_inputs(chi=self.warm_start())
        a = np.asarray(self._analysis(**inputs)["A"])
        return null_space_joints(a) if np.isfinite(a).all() else ()

    @functools.cached_property
    def _core(self) -> dict[str, ca.SX]:
        """The outputs but the joint velocity, and A as built (``_a``, for eq. 8)."""
        s = self._symbols
        q, tau_ext = s["q"], s["tau_ext"]
        kin = {o2: self.kinematics(q, o2) for o2 in sorted({t.o2 for t in self.spec.loop_tasks})}
        a_rows: list[ca.SX] = []
        y_rows: list[ca.SX] = []
        tau_rows: list[ca.SX] = []
        env_blocks: list[tuple[list[int], ca.SX]] = []
        chis, residuals, jacobians = [], [], []
        joint_index = {j.name: i for i, j in enumerate(self.spec.robot.joints)}
        row, ti = 0, -1  # ti: index of the task among the loop tasks
        for task in self.spec.tasks:
            if task.joint_space:
                for out in task.outputs:
                    j = joint_index[out.joint or ""]
                    a_rows.append(_unit_row(self.n, j))
                    y_rows.append(q[j])
                    tau_rows.append(-tau_ext[j])
                    row += 1
                continue
            ti += 1
            k = kin[task.o2]
            t_rob = self._task_pose(task, k)
            prims = [p.type for p in task.vkc]
            closure = close_loop(
                prims,
                t_rob,
                s["chi_f_guess"][6 * ti : 6 * ti + 6],
                self.spec.solver.closure_iterations,
            )
            chi, j_vkc, residual = closure.chi, closure.jac, closure.residual
            chis.append(chi)
            residuals.append(residual)
            jacobians.append(j_vkc)
            m_task = solve(j_vkc, k.jacobian)  # J_vkc⁻¹ J_r: χ̇ per q̇
            wrench = wrench_from_torques(k.jacobian, tau_ext, self.moving_joints(task.o2))
            tau_f = feature_forces(j_vkc, wrench)
            coords = list(task.coords)
            task_rows: list[int] = []
            task_coord_idx: list[int] = []
            for out in task.outputs:
                if out.coord is not None:
                    c = coords.index(out.coord)
                    a_rows.append(m_task[c, :])
                    y_rows.append(chi[c])
                    tau_rows.append(tau_f[c])
                    task_rows.append(row)
                    task_coord_idx.append(c)
                else:
                    j = joint_index[out.joint or ""]
                    a_rows.append(_unit_row(self.n, j))
                    y_rows.append(q[j])
                    tau_rows.append(-tau_ext[j])
                row += 1
            obj = self.spec.object(task.o1)
            if obj is not None and task_rows:
                j_s = vkc_spatial_jacobian(prims, chi, closure.trig)
                c_f = feature_compliance(j_s, s[compliance_input(obj.name)])
                env_blocks.append((task_rows, c_f[task_coord_idx, task_coord_idx]))
        a = ca.vertcat(*a_rows)
        c_y = output_compliance(a, joint_compliance(s["joint_stiffness"]))
        for rows, block in env_blocks:
            for bi, ri in enumerate(rows):
                for bj, rj in enumerate(rows):
                    c_y[ri, rj] = c_y[ri, rj] + block[bi, bj]
        y = ca.vertcat(*y_rows)
        tau_y = ca.vertcat(*tau_rows)
        ydot, cut = bounded_control_law(
            s["w"],
            s["kp"],
            y,
            s["y_d"],
            s["y_d_dot"],
            c_y,
            tau_y,
            s["tau_y_d"],
            s["tau_y_d_dot"],
            [r.travel for r in self.rows],
        )
        a_full = ca.densify(a)
        a_w = a_full / ca.repmat(s["joint_weights"].T, a_full.shape[0], 1)
        return {
            "_a": a,
            "chi_f": ca.vertcat(*chis),
            "closure_residual": ca.vertcat(*residuals),
            "y": y,
            "ydot_d": ydot,
            "tau_y": tau_y,
            "C_y": c_y,
            "J_vkc": ca.vertcat(*jacobians),
            "A": a,
            # how near singular J_f is, per task, and the rows of A (the status checks)
            "jf_ratio": ca.vertcat(*[column_ratio(j) for j in jacobians]),
            "a_ratio": hadamard_ratio(ca.mtimes(a_w, a_full.T)),
            # the velocity the travel bounds took from eq. 25's force branch (CONTACT_LOST)
            "ydot_cut": cut,
        }

    def step_function(self, real: str = "double") -> ca.Function:
        """The controller step as a ``casadi.Function`` named after the spec: inputs and
        outputs by name (``model.inputs``, ``model.outputs``: shapes and units), values
        CasADi ``DM`` (use :meth:`step` for NumPy). ``real="float"``: the same step with the
        limit handling's rounding tolerances of single precision, for a float C kernel."""
        return self._step if real == "double" else self._step_in(real)

    def step(self, **inputs: Any) -> dict[str, np.ndarray]:
        """One controller step in NumPy: the step Function on ``inputs`` (by name), every
        output a float64 array, vectors 1-D and matrices 2-D, no CasADi ``DM``.

        The signals are required: ``q``, ``q_cmd``, ``tau_ext`` (n) [rad|m, N·m|N],
        ``qdot_d_prev`` (n, the previous step's ``qdot_d``, 0 at the start) [rad/s|m/s],
        ``chi_f_guess`` (6 per loop task) [m|rad], ``y_d``, ``y_d_dot``, ``tau_y_d``,
        ``tau_y_d_dot`` (m) [m|rad, /s, N|N·m, /s]; the parameters (``w``, ``kp``, ...,
        ``period``, ``compliance_<object>``) default to :meth:`default_parameters`. Outputs:
        ``qdot_d``, ``q_cmd_next`` (n), ``chi_f`` (6T), ``closure_residual`` (T), ``y``,
        ``ydot_d``, ``tau_y`` (m), ``C_y`` (m×m), ``J_vkc`` (6T×6), ``A`` (m×n), ``jf_ratio``
        (T) and ``a_ratio`` (1), the status checks' ratios, ``task_scale`` (1) and
        ``saturation`` (n), what the joint limit handling did; units in ``model.outputs``. A
        wrong name or shape is a KeyError or ValueError naming it."""
        return numeric.call(
            self._step, self.inputs, self.outputs, inputs, self.default_parameters()
        )

    @functools.cached_property
    def _step(self) -> ca.Function:
        return self._step_in("double")

    @functools.cache  # noqa: B019
    def _step_in(self, real: str) -> ca.Function:
        if real not in SNS_TOLERANCES:
            raise ValueError(f"no step in {real!r}: double or float")
        s, e = self._symbols, self._expressions_in(real)
        ins = [s[x.name] for x in self.inputs]
        outs = [e[x.name] for x in self.outputs]
        return ca.Function(
            self.spec.name,
            ins,
            outs,
            [x.name for x in self.inputs],
            [x.name for x in self.outputs],
            {"cse": True},
        )

    def analysis_function(self) -> ca.Function:
        """The step's inputs → A (m×n), y, C_y, tau_y: for diagnostics and the inspect table."""
        return self._analysis

    @functools.cached_property
    def _analysis(self) -> ca.Function:
        s, e = self._symbols, self._core
        names = ["A", "y", "C_y", "tau_y", "chi_f", "closure_residual"]
        return ca.Function(
            f"{self.spec.name}_analysis",
            [s[x.name] for x in self.inputs],
            [e[k] for k in names],
            [x.name for x in self.inputs],
            names,
            {"cse": True},
        )

    # --- numeric defaults ----------------------------------------------------------------------

    def default_parameters(self) -> dict[str, np.ndarray]:
        """The spec's values of the run-time parameters, by input name: ``w`` (m, 1: the
        mode weights of eq. 24), ``kp`` (m, 1/s), ``conflict_weights`` (m, 1),
        ``joint_stiffness`` (n, N·m/rad|N/m), ``joint_weights`` (n, 1), ``damping`` (λ, 1)
        and ``period`` (s) as 0-d arrays (``float(params["period"])``), and
        ``compliance_<object>`` (6×6, m/N|rad/(N·m), in the object's frame)."""
        sp = self.spec
        params: dict[str, np.ndarray] = {
            "w": np.array([r.weight for r in self.rows]),
            "kp": np.array([r.kp for r in self.rows]),
            "conflict_weights": np.array([r.conflict_weight for r in self.rows]),
            "joint_stiffness": np.array(sp.robot.joint_stiffness),
            "joint_weights": np.array(sp.solver.joint_weights),
            "damping": np.array(sp.solver.damping),
            "period": np.array(sp.control.period),
        }
        for obj in compliant_objects(sp):
            o = sp.object(obj)
            assert o is not None
            params[compliance_input(obj)] = np.array(o.compliance)
        return params

    def default_inputs(
        self,
        q: np.ndarray | None = None,
        guess: np.ndarray | None = None,
        chi: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """A complete, consistent set of step inputs at ``q`` (n, rad|m; default nominal_q),
        by input name: ``q_cmd = q``, ``tau_ext = 0`` (n), ``chi_f_guess`` the loops closed at
        q (:meth:`closed_chi` from ``guess``, 6 per loop task, m|rad), ``y_d`` the outputs there
        (m, m|rad: holding still), ``y_d_dot = tau_y_d = tau_y_d_dot = 0`` (m), and
        :meth:`default_parameters`; ``qdot_d_prev = 0`` (n: from rest). A SpecError if a loop
        does not close at q. ``chi``: χ_f as given instead of the closed loop's."""
        q = np.array(self.spec.robot.nominal_q if q is None else q, dtype=float)
        chi = self.closed_chi(q, guess) if chi is None else np.asarray(chi, dtype=float)
        base = {
            "q": q,
            "q_cmd": q.copy(),
            "tau_ext": np.zeros(self.n),
            "chi_f_guess": chi,
            "qdot_d_prev": np.zeros(self.n),
            "y_d": np.zeros(self.m),
            "y_d_dot": np.zeros(self.m),
            "tau_y_d": np.zeros(self.m),
            "tau_y_d_dot": np.zeros(self.m),
            **self.default_parameters(),
        }
        base["y_d"] = self._analysis(**base)["y"].full().ravel()
        return base

    def warm_start(self) -> np.ndarray:
        """The spec's warm start of χ_f (6 per loop task) [m|rad]."""
        return np.concatenate([np.array(t.warm_start) for t in self.spec.loop_tasks])

    def startup_function(self) -> ca.Function:
        """``NAME_startup(q, chi, chi_ws, seed)``: one step of the start-up branch search
        (:mod:`itasc_spec.model.startup`), the Function every backend's start-up closure runs.
        Raises the located SpecError of a structurally singular VKC
        (:meth:`require_regular_vkc`)."""
        return self._startup

    @functools.cached_property
    def vkc_defects(self) -> tuple[VkcDefect, ...]:
        """The tasks whose VKC is singular for every χ (:mod:`itasc_spec.model.vkc_structure`)."""
        return tuple(vkc_defects(self.spec))

    def require_regular_vkc(self) -> None:
        """Raise the located SpecError(s) of every structurally singular VKC: no start-up
        closure, warm start or configuration can make such a loop close regularly."""
        raise_errors(d.error(self.spec) for d in self.vkc_defects)

    @functools.cached_property
    def _startup(self) -> ca.Function:
        self.require_regular_vkc()
        q = ca.SX.sym("q", self.n)
        tasks = self.spec.loop_tasks
        kin = {o2: self.kinematics(q, o2) for o2 in sorted({t.o2 for t in tasks})}
        poses = [self._task_pose(t, kin[t.o2]) for t in tasks]
        return startup_function(self.spec.name, q, tasks, poses)

    @property
    def startup_seeds(self) -> int:
        return seed_count(self.spec.loop_tasks)

    def close_at_startup(self, q: np.ndarray, guess: np.ndarray | None = None) -> Startup:
        """The start-up closure at ``q`` from ``guess`` (default: the spec's warm start): the
        closed branch nearest the guess for every task that closes (see ``Startup.closed``); the
        located SpecError of a structurally singular VKC instead."""
        ws = self.warm_start() if guess is None else np.asarray(guess, dtype=float).ravel()
        q = np.asarray(q, dtype=float).ravel()
        return search(function_step(self._startup), q, ws, self.n_tasks, self.startup_seeds)

    def closed_chi(self, q: np.ndarray, guess: np.ndarray | None = None) -> np.ndarray:
        """χ_f (6 per loop task, in file order; m for translations, rad for rotations) with
        every loop closed at ``q`` (n, rad|m): the start-up branch search from ``guess`` (6T;
        default the spec's warm start), as every backend starts. A SpecError naming the first
        task whose loop does not close, or the primitive that makes a VKC singular for every χ."""
        result = self.close_at_startup(q, guess)
        if np.all(result.closed):
            return result.chi
        loop = int(np.argmin(result.closed))
        task = self.spec.loop_tasks[loop]
        bad = self.spec.tasks.index(task)
        q = np.asarray(q, dtype=float).ravel()
        nominal = np.array_equal(q, np.asarray(self.spec.robot.nominal_q, dtype=float))
        where = "robot.nominal_q" if nominal else f"q = {np.round(q, 4).tolist()}"
        raise SpecError(
            Location(self.spec.source, task.loc.line, task.loc.col),
            f"tasks[{bad}].warm_start",
            f"the loop of task '{task.name}' does not close at {where}: no branch "
            f"within reach of the warm start and its π-shifted seeds (smallest residual "
            f"{result.residual[loop]:.3g})",
            f"a VKC that can reach T_{task.o1}_{task.o2} there, and feature "
            "coordinates near the solution (avoid singular values, e.g. r = 0)",
        )


def _unit_row(n: int, j: int) -> ca.SX:
    """The row of A of a joint output: e_jᵀ."""
    e = ca.SX.zeros(1, n)
    e[j] = 1
    return e
