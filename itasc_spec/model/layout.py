"""The axes of one spec's signals: joints, output rows, feature coordinates, tasks."""

from __future__ import annotations

from dataclasses import dataclass

from itasc_spec.model.units import METRE, N_M, NEWTON, ONE, RADIAN, SECOND, Unit
from itasc_spec.spec.schema import Mode, Spec, output_name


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
    travel: float | None = None  # force search distance from y_d [m|rad] (None: none)
    range: tuple[float, float] | None = None  # the spec's range of y_d [m|rad] (None: none)

    @property
    def name(self) -> str:
        """The output's own name: its coordinate, or ``joint:NAME``."""
        return output_name(self.coord, self.joint)

    @property
    def label(self) -> str:
        """``task.name``: unique in the spec."""
        return f"{self.task}.{self.name}"

    @property
    def y_unit(self) -> str:
        return "m" if self.linear else "rad"

    @property
    def tau_unit(self) -> str:
        return "N" if self.linear else "N·m"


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
                    out.travel,
                    out.range,
                )
            )
    return tuple(rows)


def compliant_objects(spec: Spec) -> tuple[str, ...]:
    """Objects whose compliance is a run-time parameter: all declared objects."""
    return tuple(o.name for o in spec.objects)


_TWIST = ("v_x", "v_y", "v_z", "omega_x", "omega_y", "omega_z")
_DISPLACEMENT = ("d_x", "d_y", "d_z", "phi_x", "phi_y", "phi_z")
_WRENCH = ("f_x", "f_y", "f_z", "m_x", "m_y", "m_z")


@dataclass(frozen=True)
class Layout:
    """Labels and units along each axis of one spec's signals."""

    joints: tuple[str, ...]
    q_unit: tuple[Unit, ...]  # rad (revolute) or m (prismatic)
    tau_q_unit: tuple[Unit, ...]  # N·m or N
    rows: tuple[str, ...]  # task.coord or task.joint:NAME
    y_unit: tuple[Unit, ...]
    tau_y_unit: tuple[Unit, ...]
    features: tuple[str, ...]  # task.coord, 6 per task
    chi_unit: tuple[Unit, ...]  # rad for a rotation primitive, m for a translation
    tasks: tuple[str, ...]

    @staticmethod
    def of(spec: Spec) -> Layout:
        prismatic = [j.kind == "prismatic" for j in spec.robot.joints]
        rows = rows_of(spec)
        vkc = [(t.name, p) for t in spec.loop_tasks for p in t.vkc]
        return Layout(
            joints=tuple(j.name for j in spec.robot.joints),
            q_unit=tuple(METRE if p else RADIAN for p in prismatic),
            tau_q_unit=tuple(NEWTON if p else N_M for p in prismatic),
            rows=tuple(r.label for r in rows),
            y_unit=tuple(METRE if r.linear else RADIAN for r in rows),
            tau_y_unit=tuple(NEWTON if r.linear else N_M for r in rows),
            features=tuple(f"{task}.{p.coord}" for task, p in vkc),
            chi_unit=tuple(RADIAN if p.type.is_rotation else METRE for _, p in vkc),
            tasks=tuple(t.name for t in spec.loop_tasks),  # the loops
        )

    def size(self, axis: str | int) -> int:
        """The length of an axis: ``joint``, ``output``, ``feature``, ``task``, or a number."""
        if isinstance(axis, int):
            return axis
        return {
            "joint": len(self.joints),
            "output": len(self.rows),
            "feature": len(self.features),
            "task": len(self.tasks),
        }[axis]

    def element(
        self, axes: tuple[str | int, ...], rule: str | None, r: int, c: int
    ) -> tuple[str, Unit | None]:
        """The label and unit of element (``r``, ``c``) of a signal along ``axes``: a matrix by
        its own ``rule`` (:data:`MATRICES`), a vector or scalar by the unit expression ``rule``
        over its axis (:meth:`unit`; None: no unit), labelled by its axis."""
        if rule in self.MATRICES:
            return getattr(self, f"_{rule}")(r, c)  # type: ignore[no-any-return]
        if not axes:
            return "", None if rule is None else self.unit("", rule, 0)
        axis = str(axes[0])
        return self.labels(axis)[r], None if rule is None else self.unit(axis, rule, r)

    MATRICES = ("c_y", "a", "j_vkc", "compliance")

    def labels(self, axis: str) -> tuple[str, ...]:
        return {
            "joint": self.joints,
            "output": self.rows,
            "feature": self.features,
            "task": self.tasks,
        }[axis]

    def unit(self, axis: str, expression: str, i: int) -> Unit:
        """``NUM`` or ``NUM/DEN`` of: 1, s, and element i's quantity on the axis: q and tau on
        the joints (rad|m, N·m|N), y and tau on the output rows, chi on the features."""
        quantities = {
            "joint": {"q": self.q_unit, "tau": self.tau_q_unit},
            "output": {"y": self.y_unit, "tau": self.tau_y_unit},
            "feature": {"chi": self.chi_unit},
        }.get(axis, {})

        def of(token: str) -> Unit:
            if token == "1":
                return ONE
            if token == "s":
                return SECOND
            return quantities[token][i]

        num, _, den = expression.partition("/")
        return of(num) / of(den) if den else of(num)

    def _c_y(self, r: int, c: int) -> tuple[str, Unit | None]:
        return f"row {self.rows[r]}, column {self.rows[c]}", self.y_unit[r] / self.tau_y_unit[c]

    def _a(self, r: int, c: int) -> tuple[str, Unit | None]:
        return f"row {self.rows[r]}, column {self.joints[c]}", self.y_unit[r] / self.q_unit[c]

    def _j_vkc(self, r: int, c: int) -> tuple[str, Unit | None]:
        task = r // 6
        chi = 6 * task + c
        twist = METRE if r % 6 < 3 else RADIAN
        label = f"{self.tasks[task]}: {_TWIST[r % 6]} per d{self.features[chi]}"
        return label, twist / self.chi_unit[chi]

    @staticmethod
    def _compliance(r: int, c: int) -> tuple[str, Unit | None]:
        num = METRE if r < 3 else RADIAN
        den = NEWTON if c < 3 else N_M
        return f"{_DISPLACEMENT[r]} per {_WRENCH[c]}", num / den
