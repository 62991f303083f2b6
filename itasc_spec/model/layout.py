"""Names, shapes and units of the step function's inputs, outputs and output rows."""

from __future__ import annotations

from dataclasses import dataclass

from itasc_spec.spec.schema import Mode, Spec


@dataclass(frozen=True)
class Row:
    """One output row y_i: which task and coordinate (or joint) it is, and its units."""

    index: int
    task: str
    coord: str | None
    joint: str | None
    mode: Mode
    weight: float
    kp: float
    conflict_weight: float
    linear: bool  # translation / prismatic: y in m, τ in N; else rad and N·m

    @property
    def name(self) -> str:
        return self.coord if self.coord is not None else f"joint:{self.joint}"

    @property
    def y_unit(self) -> str:
        return "m" if self.linear else "rad"

    @property
    def tau_unit(self) -> str:
        return "N" if self.linear else "N·m"


@dataclass(frozen=True)
class Signal:
    name: str
    shape: tuple[int, int]
    unit: str
    description: str


def compliance_input(obj: str) -> str:
    return f"compliance_{obj}"


def rows_of(spec: Spec) -> tuple[Row, ...]:
    joint_kind = {j.name: j.kind for j in spec.robot.joints}
    rows: list[Row] = []
    for task in spec.tasks:
        kinds = {p.coord: p.type for p in task.vkc}
        for out in task.outputs:
            if out.coord is not None:
                linear = not kinds[out.coord].is_rotation
            else:
                linear = joint_kind[out.joint or ""] == "prismatic"
            rows.append(
                Row(
                    len(rows),
                    task.name,
                    out.coord,
                    out.joint,
                    out.mode,
                    out.weight,
                    out.kp,
                    out.conflict_weight,
                    linear,
                )
            )
    return tuple(rows)


def compliant_objects(spec: Spec) -> tuple[str, ...]:
    """Objects whose compliance is a run-time parameter: all declared objects."""
    return tuple(o.name for o in spec.objects)


def input_signals(spec: Spec) -> tuple[Signal, ...]:
    n, m, nchi = len(spec.robot.joints), len(spec.outputs), 6 * len(spec.loop_tasks)
    sig = [
        Signal("q", (n, 1), "rad|m", "measured joint positions"),
        Signal("q_cmd", (n, 1), "rad|m", "joint command of the previous step (state)"),
        Signal("tau_ext", (n, 1), "N·m|N", "external joint torques acting on the robot"),
        Signal("chi_f_guess", (nchi, 1), "m|rad", "warm start of the feature coordinates"),
        Signal("y_d", (m, 1), "m|rad", "desired outputs"),
        Signal("y_d_dot", (m, 1), "m/s|rad/s", "desired output velocities"),
        Signal("tau_y_d", (m, 1), "N|N·m", "desired generalised forces on the environment"),
        Signal("tau_y_d_dot", (m, 1), "N/s|N·m/s", "their time derivatives"),
        Signal("w", (m, 1), "1", "mode weights of eq. 24: 0 position, (0,1) impedance, 1 force"),
        Signal("kp", (m, 1), "1/s", "feedback gains K_p"),
        Signal("conflict_weights", (m, 1), "1", "W_y of the solver"),
        Signal("joint_stiffness", (n, 1), "N·m/rad|N/m", "K_q of the joint impedance (eq. 12)"),
        Signal("joint_weights", (n, 1), "1", "W_q of the solver"),
        Signal("damping", (1, 1), "1", "solver damping λ"),
        Signal("period", (1, 1), "s", "controller period"),
    ]
    for obj in compliant_objects(spec):
        sig.append(
            Signal(
                compliance_input(obj),
                (6, 6),
                "m/N|rad/(N·m)",
                f"compliance of object '{obj}', expressed/applied in its frame",
            )
        )
    return tuple(sig)


def output_signals(spec: Spec) -> tuple[Signal, ...]:
    n, m, nt = len(spec.robot.joints), len(spec.outputs), len(spec.loop_tasks)  # the loops
    return (
        Signal("qdot_d", (n, 1), "rad/s|m/s", "desired joint velocities (eq. 8)"),
        Signal("q_cmd_next", (n, 1), "rad|m", "joint command q_cmd + period·qdot_d"),
        Signal("chi_f", (6 * nt, 1), "m|rad", "feature coordinates after loop closure"),
        Signal("closure_residual", (nt, 1), "m|rad", "‖loop-closure error‖ per task"),
        Signal("y", (m, 1), "m|rad", "outputs"),
        Signal("ydot_d", (m, 1), "m/s|rad/s", "desired output velocities of eq. 25"),
        Signal("tau_y", (m, 1), "N|N·m", "generalised forces exerted on the environment"),
        Signal("C_y", (m, m), "m/N|rad/(N·m)", "output compliance"),
        Signal(
            "J_vkc", (6 * nt, 6), "m|rad", "VKC body Jacobians, stacked per task (J_f = −J_vkc)"
        ),
        Signal("A", (m, n), "1", "A = C_q − C_f J_f⁻¹ J_q of eq. 8"),
    )
