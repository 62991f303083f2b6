"""The simulated arm (:class:`Plant`): MuJoCo model, joint impedance (eq. 12) and LWR-like
sensing, for any serial arm (built by :func:`runtime.plant.make_plant`).

One call of :meth:`Plant.step` is one cycle of the robot's low-level controller::

    tau = clip(K_q (q_cmd - q) - D_q q̇ + g(q), -tau_max, tau_max)      # eq. 12

applied at the joints, with an optional external wrench acting at the tool point.

Eq. 12 runs inside MuJoCo, in one ``mj_step``: each motor of the arm becomes a ``general``
actuator with ``ctrl = q_cmd``, gain K_q and affine bias ``[0, −K_q, −D_q]`` (so its force is
K_q q_cmd − K_q q − D_q q̇), the arm's joints have ``actuatorgravcomp`` (MuJoCo's exact gravity
compensation g(q), ``qfrc_gravcomp``, is added to the actuator torque) and the motors' torque
limits (the URDF's ``effort``) become the joints' ``actuatorfrcrange``, which clips the *total*
(impedance + gravity) torque. Gains that are full matrices (not diagonal) are applied in Python
as a torque command through the same actuators (gain 1, no bias), with the same clipping.

(Before, τ was clipped in Python and the motors, given τ − g(q), clipped that again to their
ctrlrange: the joint got clip(clip(τ) − g, ±τ_max) + g, which is less than the limit when g and τ
have opposite signs and |clip(τ) − g| > τ_max. Now it gets exactly clip(τ, ±τ_max). Unsaturated,
both are τ; the six experiments stay below 23 % of the limits.)

The external wrench acts on a massless body welded to the flange at the tool point (MuJoCo's
``xfrc_applied`` acts at a body's centre of mass), so MuJoCo maps it to joint torques itself.

Sensing follows the LWR's joint torque sensors, which sit between gear and link, for every robot:

- ``tau_measured()``: link-side joint torque = motor torque − rotor inertia · q̈ − joint friction;
- ``tau_ext_estimated()``: ``g(q) − tau_measured()``, what the LWR reports as the external joint
  torque. Link inertia and Coriolis effects leak into it during motion (the paper's remark on
  experiment 4); in static equilibrium it equals the true external torque;
- ``tau_ext_true()``: ``Jᵀ w`` of the applied tool wrench plus the contact forces, exactly;
- ``sense(out)``: the one of the two that :attr:`Plant.sensing` names.

Both ``tau_ext`` are torques *acting on the robot* (docs/math.md): a force f at the flange gives
``J_pᵀ f``. All sensed values refer to the state at the start of the last physics step (the FRI
reports the torques of the cycle that produced the new position).

Between steps ``data`` holds the kinematics, contacts and passive forces of the *current* state
(each step ends with ``mj_step1``), so the tool pose is read without another forward pass. Code
that writes ``data.qpos``/``data.qvel`` directly must call :meth:`Plant.forward` afterwards.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from runtime.plant_model import CONTACT_SENSOR, TOOL_SITE, WRENCH_BODY, Arm, FloatArray

__all__ = ["SENSING", "Plant"]

SENSING = ("estimated", "true")  # what Plant.sense reports

_mj_step1, _mj_step2 = mujoco.mj_step1, mujoco.mj_step2


def _vector(value: npt.ArrayLike, n: int, name: str) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if arr.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr.copy()


def _diagonal(value: npt.ArrayLike, n: int) -> FloatArray | None:
    """A scalar or (n,) gain as an (n,) vector; None for anything else (a matrix)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape == (n,):
        return arr.copy()
    return None


def _gain(value: npt.ArrayLike, n: int, name: str) -> FloatArray:
    """A gain as an n×n matrix, from a scalar, a diagonal (n,) or a full (n, n)."""
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        return float(arr) * np.eye(n)
    if arr.shape == (n,):
        return np.diag(arr)
    if arr.shape == (n, n):
        return arr.copy()
    raise ValueError(f"{name} must be a scalar, shape ({n},) or ({n}, {n}); got {arr.shape}")


class Plant:
    """MuJoCo simulation of a serial arm under joint impedance control, in its environment.

    The arm's joints are ``joint_names`` (MuJoCo dofs 0..n-1 in chain order, each with one of
    the motors ``actuators`` .. + n); the flange is the site ``arm.flange_site`` on the body of
    the spec's tip. Dofs after the arm's belong to the environment (compliant surfaces). Build
    one with :func:`runtime.plant.make_plant`; :class:`runtime.plant.LwrPlant` is the KUKA
    LWR 4+ of ``models/lwr.xml``.
    """

    sense: Callable[[FloatArray | None], FloatArray]  # tau_ext of the last step, per sensing
    OWN_SURFACES: ClassVar[dict[str, str]] = {}  # the own model's surfaces: name -> geom

    def __init__(
        self,
        model: mujoco.MjModel,
        arm: Arm,
        tool: bool,
        sensing: str = "estimated",
        substeps: int = 1,
        name: str = "plant",
    ) -> None:
        """``model``: compiled by :func:`~runtime.plant_model.compile_plant` for ``arm``;
        ``tool``: it has the site ``tool_site`` (the spec's tool), where external wrenches then
        act; ``sensing``: what :meth:`sense` reports, ``"estimated"`` (the LWR-like estimate) or
        ``"true"`` (the true external torques); ``substeps``: physics steps per control period
        (:attr:`dt` is the control period, the motors' servo runs every physics step)."""
        self.model = model
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)  # kinematics / gravity at arbitrary q
        m, d = self.model, self.data
        self.arm = arm
        self.joint_names: tuple[str, ...] = arm.joints
        self.n = n = len(arm.joints)
        self.substeps = int(substeps)
        self.warnings: list[str] = []  # what the builder had to make up (missing meshes, ...)
        a0 = _first_motor(m, arm.joints[0])
        if m.nv < n or a0 < 0 or a0 + n > m.nu:
            raise ValueError(f"{name}: expected {n} dofs and motors, got {m.nv}, {m.nu}")
        for i, joint in enumerate(arm.joints):
            if m.joint(joint).dofadr[0] != i or m.actuator_trnid[a0 + i, 0] != m.joint(joint).id:
                raise ValueError(f"{name}: joint/motor {i} is not '{joint}'")
        self._body = m.body(arm.flange_body).id
        self._flange_site = m.site(arm.flange_site).id
        self._site = m.site(TOOL_SITE).id if tool else self._flange_site
        limited = m.jnt_actfrclimited[:n].astype(bool)
        self.tau_limits: FloatArray = np.where(limited, m.jnt_actfrcrange[:n, 1], np.inf)  # [N m]
        self.armature: FloatArray = m.dof_armature[:n].copy()  # [kg m^2], motor side
        self.damping: FloatArray = m.dof_damping[:n].copy()  # [N m s/rad], motor side
        # views into MuJoCo's arrays, read and written in place every step
        self._qpos, self._qvel, self._ctrl = d.qpos[:n], d.qvel[:n], d.ctrl[a0 : a0 + n]
        self._qfrc_actuator, self._qfrc_gravcomp = d.qfrc_actuator[:n], d.qfrc_gravcomp[:n]
        self._wrench_body = m.body(WRENCH_BODY).id
        self._xfrc = d.xfrc_applied[self._wrench_body]  # force, torque at the wrench point
        self._tool_pos, self._tool_mat = d.site_xpos[self._site], d.site_xmat[self._site]
        self._gainprm = m.actuator_gainprm[a0 : a0 + n]
        self._biasprm = m.actuator_biasprm[a0 : a0 + n]
        # state of the last step
        # the last step's g(q), τ, q̇ after and q̇ before, side by side: the LWR-like estimate
        # g − (τ − I_rotor q̈ − d q̇) is then one matrix-vector product
        self._sensed = np.zeros(4 * n)
        self._gravity, self._tau = self._sensed[:n], self._sensed[n : 2 * n]
        self._qdot_after, self._qdot_before = self._sensed[2 * n : 3 * n], self._sensed[3 * n :]
        rotor = self.armature / m.opt.timestep
        eye = np.eye(n)
        self._estimator = np.hstack([eye, -eye, np.diag(rotor + self.damping), -np.diag(rotor)])
        self._at_rest = True  # reset, no step since: τ_measured = g exactly
        self._tau_contact = np.zeros(n)
        self._contact_force = np.zeros(3)
        self.contact_active = False  # the last step had contacts
        self._jacp, self._jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        self._f6 = np.zeros(6)
        adr = int(m.sensor_adr[m.sensor(CONTACT_SENSOR).id])
        self._contact_sensor = d.sensordata[adr : adr + 3]
        self._qfrc_constraint = d.qfrc_constraint[:n]
        # 1 for geoms on the bodies the arm's first joint moves (the arm's links and the tool),
        # 0 for the world, base, floor and the environment's surfaces
        on_arm = _subtree_ids(m, int(m.jnt_bodyid[m.joint(arm.joints[0]).id]))
        self._geom_on_arm = np.isin(m.geom_bodyid, on_arm).astype(int)
        self._wrench_on = self._torque_on = False  # set for the next steps
        self._wrench_applied = False  # the last step had a wrench: _last_wrench at _q_before
        self._last_wrench, self._q_before = np.zeros(6), np.zeros(n)
        self._K: FloatArray | None = None  # (n,) in servo mode, (n, n) in torque mode
        self._D: FloatArray | None = None
        self._servo = False  # no gains yet
        self.sensing = sensing
        self.reset(np.zeros(self.n))

    @property
    def sensing(self) -> str:
        """What :meth:`sense` reports: ``"estimated"`` (:meth:`tau_ext_estimated`) or
        ``"true"`` (:meth:`tau_ext_true`)."""
        return self._sensing

    @sensing.setter
    def sensing(self, value: str) -> None:
        if value not in SENSING:
            raise ValueError(f"sensing must be one of {', '.join(SENSING)}; got {value!r}")
        self._sensing = value
        self.sense = self.tau_ext_estimated if value == "estimated" else self.tau_ext_true

    # ------------------------------------------------------------------ state
    @property
    def dt(self) -> float:
        """Control period [s]: one :meth:`advance` (``substeps`` physics steps)."""
        return float(self.model.opt.timestep) * self.substeps

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def q(self) -> FloatArray:
        """Joint positions [rad]."""
        return np.array(self.data.qpos[: self.n])

    @property
    def qdot(self) -> FloatArray:
        """Joint velocities [rad/s]."""
        return np.array(self.data.qvel[: self.n])

    @property
    def qpos_view(self) -> FloatArray:
        """The joint positions as a read-only view of MuJoCo's ``qpos`` (no copy)."""
        v = self._qpos.view()
        v.flags.writeable = False
        return v

    def reset(self, q0: npt.ArrayLike, qdot0: npt.ArrayLike | None = None) -> None:
        """Put the arm at rest at ``q0`` (or moving with ``qdot0``); time 0, no external wrench."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[: self.n] = _vector(q0, self.n, "q0")
        if qdot0 is not None:
            self.data.qvel[: self.n] = _vector(qdot0, self.n, "qdot0")
        self.clear_external_wrench()
        self.forward()
        g = self.gravity_torque()
        self._tau[:] = g  # as if the arm had been holding itself against gravity
        self._gravity[:] = g
        self._qdot_before[:] = self._qdot_after[:] = self._qvel
        self._at_rest = True
        self._contact_force[:] = 0.0
        self.contact_active = self._wrench_applied = False

    def forward(self) -> None:
        """Recompute ``data`` (kinematics, contacts, forces) at the current state; needed only
        after writing ``data.qpos`` or ``data.qvel`` directly."""
        mujoco.mj_forward(self.model, self.data)

    # ---------------------------------------------------------------- control
    def set_joint_impedance(self, K_q: npt.ArrayLike, D_q: npt.ArrayLike) -> None:
        """The gains of eq. 12 for the following steps: ``K_q`` [N m/rad] and ``D_q``
        [N m s/rad] are scalars, diagonals (7,) or 7×7 matrices."""
        n = self.n
        k, d = _diagonal(K_q, n), _diagonal(D_q, n)
        if k is not None and d is not None:  # eq. 12 inside MuJoCo: a servo per joint
            self._servo, self._K, self._D = True, k, d
            self._gainprm[:, 0] = k
            self._biasprm[:, 1] = -k
            self._biasprm[:, 2] = -d
        else:  # coupled gains: torque command from Python, through the same actuators
            self._servo, self._K, self._D = False, _gain(K_q, n, "K_q"), _gain(D_q, n, "D_q")
            self._gainprm[:, 0] = 1.0
            self._biasprm[:, :3] = 0.0

    def step(
        self,
        q_cmd: npt.ArrayLike,
        K_q: npt.ArrayLike | None = None,
        D_q: npt.ArrayLike | None = None,
    ) -> None:
        """Advance one period under eq. 12: τ = K_q (q_cmd − q) − D_q q̇ + g(q).

        ``K_q`` [N m/rad] and ``D_q`` [N m s/rad] are scalars, diagonals (7,) or 7×7 matrices;
        if not given, those of the last call (or of :meth:`set_joint_impedance`) are kept. The
        total torque (g(q) included) is clipped to the URDF effort limits.

        g(q) is MuJoCo's own gravity compensation (``qfrc_gravcomp`` of the arm's bodies, the
        exact gravity torque at the current q), added to the actuator torque.
        """
        q = _vector(q_cmd, self.n, "q_cmd")
        if K_q is not None or D_q is not None:
            k = self._K if K_q is None else K_q
            d = self._D if D_q is None else D_q
            if k is None or d is None:
                raise ValueError("the first step needs both K_q and D_q")
            self.set_joint_impedance(k, d)
        self.advance(q)

    def advance(self, q_cmd: FloatArray) -> None:
        """:meth:`step` without checks, with the gains of :meth:`set_joint_impedance`;
        ``q_cmd`` is a float64 array of shape (7,) (for the closed loop at 1 kHz)."""
        d = self.data
        if self._servo:
            np.copyto(self._ctrl, q_cmd)
        else:
            self._torque_command(q_cmd)
        np.copyto(self._qdot_before, self._qvel)
        if self._wrench_on:  # applied by MuJoCo (xfrc_applied); kept for tau_ext_true
            np.copyto(self._q_before, self._qpos)
            np.copyto(self._last_wrench, self._xfrc)
            self._wrench_applied = True
        else:
            self._wrench_applied = False
        _mj_step2(self.model, d)  # actuation (eq. 12), constraint forces, integration
        for _ in range(self.substeps - 1):  # the servo runs faster than the control loop
            _mj_step1(self.model, d)
            np.copyto(self._qdot_before, self._qvel)
            if self._wrench_applied:
                np.copyto(self._q_before, self._qpos)
            _mj_step2(self.model, d)
        np.copyto(self._tau, self._qfrc_actuator)
        np.copyto(self._gravity, self._qfrc_gravcomp)
        np.copyto(self._qdot_after, self._qvel)
        self._at_rest = False
        if d.ncon:
            self._contact_torque()
            self.contact_active = True
        elif self.contact_active:
            self._contact_force[:] = 0.0
            self.contact_active = False
        _mj_step1(self.model, d)  # kinematics, contacts, passive forces of the new state

    def _torque_command(self, q_cmd: FloatArray) -> None:
        """Coupled gains: the motors get τ − g(q) = K_q (q_cmd − q) − D_q q̇ from here."""
        if self._K is None or self._D is None:
            raise RuntimeError("no joint impedance: call set_joint_impedance or pass K_q, D_q")
        self._ctrl[:] = self._K @ (q_cmd - self._qpos) - self._D @ self._qvel

    def set_external_wrench(
        self, force_world: npt.ArrayLike, torque_world: npt.ArrayLike | None = None
    ) -> None:
        """Apply force [N] and torque [N m] (world axes) at the tool point, from the next
        step on, until changed."""
        self._xfrc[:3] = _vector(force_world, 3, "force_world")
        self._xfrc[3:] = 0.0 if torque_world is None else _vector(torque_world, 3, "torque")
        self._torque_on = bool(self._xfrc[3:].any())
        self._wrench_on = bool(self._xfrc[:3].any()) or self._torque_on

    def set_external_force(self, force_world: FloatArray) -> None:
        """:meth:`set_external_wrench` of a force alone, without checks: ``force_world`` is a
        float64 array of shape (3,) (for the closed loop at 1 kHz)."""
        x = self._xfrc
        x[:3] = force_world
        if self._torque_on:
            x[3:] = 0.0
            self._torque_on = False
        self._wrench_on = bool(x[0] or x[1] or x[2])

    def clear_external_wrench(self) -> None:
        self.data.xfrc_applied[:] = 0.0
        self._wrench_on = self._torque_on = False

    # ---------------------------------------------------------------- sensing
    def tau_commanded(self) -> FloatArray:
        """Joint torque of the last step [N m] (eq. 12 after clipping)."""
        return self._tau.copy()

    def tau_measured(self) -> FloatArray:
        """Link-side joint torque sensor of the last step [N m]."""
        if self._at_rest:
            return self._gravity.copy()
        # link-side torque; Euler integrates joint damping implicitly (new velocity)
        qddot = (self._qdot_after - self._qdot_before) / self.dt
        return self._tau - self.armature * qddot - self.damping * self._qdot_after

    def tau_ext_true(self, out: FloatArray | None = None) -> FloatArray:
        """Joint torques [N m] exerted on the arm in the last step by the tool wrench and all
        contacts (into ``out`` if given, a float64 (7,) array)."""
        res = np.empty(self.n) if out is None else out
        if self._wrench_applied:
            np.copyto(res, self._wrench_torque())
            if self.contact_active:
                res += self._tau_contact
        elif self.contact_active:
            np.copyto(res, self._tau_contact)
        else:
            res[:] = 0.0
        return res

    def _wrench_torque(self) -> FloatArray:
        """Jᵀ w of the last step's wrench, at the state the step started from (what MuJoCo
        applied), computed on demand."""
        m, s = self.model, self._forward_scratch(self._q_before)
        mujoco.mj_comPos(m, s)
        out = np.zeros(m.nv)
        w, body = self._last_wrench, self._wrench_body
        mujoco.mj_applyFT(m, s, w[:3].copy(), w[3:].copy(), s.xipos[body].copy(), body, out)
        return out[: self.n]

    def tau_ext_estimated(self, out: FloatArray | None = None) -> FloatArray:
        """LWR-like external torque estimate [N m]: gravity model minus measured torque,
        ``g − τ + I_rotor q̈ + d q̇`` (into ``out`` if given, a float64 (7,) array)."""
        if self._at_rest:
            res = np.empty(self.n) if out is None else out
            res[:] = 0.0
            return res
        return np.dot(self._estimator, self._sensed, out=out)

    def surface_geom(self, name: str) -> int:
        """The geometry of the surface ``name``: a scenario's (``environment.surfaces``,
        :func:`runtime.environment.add_mount`'s ``surface_NAME_geom``) or the plant's own
        model's (:attr:`OWN_SURFACES`)."""
        names = {self.model.geom(i).name for i in range(self.model.ngeom)}
        geom = f"surface_{name}_geom"
        return int(self.model.geom(geom if geom in names else self.OWN_SURFACES[name]).id)

    def contact_force_world(self, out: FloatArray | None = None) -> FloatArray:
        """Total contact force on the arm [N], world axes, of the last step (into ``out`` if
        given)."""
        if out is None:
            return self._contact_force.copy()
        np.copyto(out, self._contact_force)
        return out

    def tool_position(self) -> FloatArray:
        """World position of the tool point (flange if no tool) now: a read-only view of
        MuJoCo's ``site_xpos``, current between steps (no forward kinematics)."""
        v = self._tool_pos.view()
        v.flags.writeable = False
        return v

    def tool_rotation(self) -> FloatArray:
        """World rotation (3×3, read-only view of ``site_xmat``) of the tool point now."""
        v = self._tool_mat.reshape(3, 3)
        v.flags.writeable = False
        return v

    # ------------------------------------------------------------------ model
    def gravity_torque(self, q: npt.ArrayLike | None = None) -> FloatArray:
        """g(q) [N m]: joint torques that hold the arm still at ``q`` (default: current)."""
        s = self._forward_scratch(q)
        mujoco.mj_comPos(self.model, s)
        mujoco.mj_comVel(self.model, s)
        out = np.zeros(self.model.nv)
        mujoco.mj_rne(self.model, s, 0, out)
        return out[: self.n]

    def tip_pose(self, q: npt.ArrayLike | None = None) -> FloatArray:
        """4×4 world pose of the flange (``ee_site``) at ``q`` (default: current)."""
        return self._site_pose(self._flange_site, q)

    def tool_pose(self, q: npt.ArrayLike | None = None) -> FloatArray:
        """4×4 world pose of the point where external wrenches act (tool, else flange)."""
        return self._site_pose(self._site, q)

    def _site_pose(self, site: int, q: npt.ArrayLike | None) -> FloatArray:
        s = self._forward_scratch(q)
        T = np.eye(4)
        T[:3, :3] = s.site_xmat[site].reshape(3, 3)
        T[:3, 3] = s.site_xpos[site]
        return T

    def _forward_scratch(self, q: npt.ArrayLike | None) -> mujoco.MjData:
        s = self._scratch
        s.qpos[: self.n] = self.q if q is None else _vector(q, self.n, "q")
        s.qvel[:] = 0.0
        mujoco.mj_kinematics(self.model, s)
        return s

    def _contact_torque(self) -> None:
        """Joint torques (``_tau_contact``) and total force (``_contact_force``) that the
        contacts of the last step exert on the arm (right after ``mj_step2``)."""
        d = self.data
        np.negative(self._contact_sensor, out=self._contact_force)
        tau = self._tau_contact
        if d.ne == 0 and d.nf == 0 and d.nl == 0:
            # only contacts among the constraints: their joint torque is MuJoCo's J_cᵀ f_c
            np.copyto(tau, self._qfrc_constraint)
            return
        # joint limits (or other constraints) active too: the contacts' Jᵀ f one by one
        self._contact_torque_by_jacobians(tau)

    def _contact_torque_by_jacobians(self, tau: FloatArray) -> None:
        """Σ over the active contacts of Jᵀ f on the arm's bodies, into ``tau`` (right after
        ``mj_step2``, while the contacts' forces are those of the step)."""
        m, d = self.model, self.data
        tau[:] = 0.0
        n, jacp, jacr, f6 = self.n, self._jacp, self._jacr, self._f6
        on_arm = self._geom_on_arm
        contacts = d.contact
        for i in range(d.ncon):
            if contacts.efc_address[i] < 0:  # no constraint rows (excluded)
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            frame = contacts.frame[i].reshape(3, 3)  # rows: normal (geom1 -> geom2), tangents
            force, torque = frame.T @ f6[:3], frame.T @ f6[3:]  # on geom2, world axes
            for geom, sign in ((contacts.geom[i, 0], -1.0), (contacts.geom[i, 1], 1.0)):
                if on_arm[geom]:
                    body = int(m.geom_bodyid[geom])
                    mujoco.mj_jac(m, d, jacp, jacr, contacts.pos[i], body)
                    tau += sign * (jacp[:, :n].T @ force + jacr[:, :n].T @ torque)


def _first_motor(m: mujoco.MjModel, joint: str) -> int:
    """The index of the first joint actuator on ``joint`` (-1 if none)."""
    jid = m.joint(joint).id
    for a in range(m.nu):
        if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and m.actuator_trnid[a, 0] == jid:
            return a
    return -1


def _subtree_ids(m: mujoco.MjModel, root: int) -> list[int]:
    """The ids of ``root`` and every body below it."""
    out = [root]
    for b in range(root + 1, m.nbody):  # bodies are numbered depth first
        if int(m.body_parentid[b]) in out:
            out.append(b)
    return out
