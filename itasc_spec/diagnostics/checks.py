"""Well-posedness of a compiled spec at one configuration (nominal_q or a given q).

Each check returns :class:`Finding` s that name the task, coordinate or output responsible and
point at where it was written in the spec:

- ``closure``: the loop (eq. 1) does not close at q from any χ near the warm start;
- ``warm-start``: it closes, but not by the controller's own Newton steps from ``warm_start``;
- ``jf-singular`` / ``jf-ill-conditioned``: J_f = −J_vkc singular or badly conditioned, with
  the coordinate whose value causes it (the one that, perturbed, restores the conditioning:
  ``r = 0`` for the cylinder) and the coordinates that then move o2 the same way;
- ``robot-singular``: J_r of an o2 frame loses rank;
- ``a-conflict`` / ``a-output-stuck`` / ``a-ill-conditioned``: A of eq. 8 rank-deficient (a left
  null vector of A: outputs no joint motion can change independently) or nearly so;
- ``cy-not-pd``: 𝔆_y (eqs. 14-18) not positive definite along the outputs named (an error if
  a force or impedance output is among them), ``not-finite``: A or 𝔆_y overflowed;
- ``drift``: task-space directions that no output constrains (free VKC coordinates that the
  robot can move without changing any output), ``self-motion``: joint-space redundancy
  n − rank(A) that moves no task frame, ``free-coords``: per task, coordinates left free;
- and, per output, the stiffness of eq. 27 and the damping of eq. 28 (``Report.rows``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import casadi as ca
import numpy as np

from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model, se3
from itasc_spec.model.analysis import RowAnalysis, analyse_rows
from itasc_spec.model.closure import closure_residual, pose_error
from itasc_spec.model.vkc import vkc_pose_and_jacobian
from itasc_spec.spec.schema import OutputSpec, Spec, TaskSpec

Severity = Literal["error", "warning", "info"]
SEVERITIES: tuple[Severity, ...] = ("error", "warning", "info")

# Thresholds on σ_min/σ_max (J_f, A, J_r: mixed m and rad, all of order 1 for an arm) and on
# λ_min/λ_max (𝔆_y).
JF_SINGULAR = 1e-6  # below: J_f⁻¹ is meaningless, the step's loop closure diverges
JF_ILL = 1e-2  # below: a small tool motion is a large feature-coordinate motion
A_RANK = 1e-8  # singular values of A below A_RANK·σ_max count as zero
A_ILL = 1e-3
CY_PD = 1e-9  # eigenvalues of 𝔆_y with a unit diagonal below this count as zero
CY_ZERO = 1e-12  # 𝔆_y,ii below CY_ZERO·max 𝔆_y,jj: the output has no compliance of its own
DRIFT_TOL = 1e-6  # [m/rad or rad/rad] feature-coordinate motion per unit joint motion
CLOSURE_TOL = 1e-10
PERTURB = 0.1  # [m or rad] how far a coordinate is moved to see whether it causes a singularity


@dataclass(frozen=True)
class Finding:
    """One result of a check, printed as ``file:line:col: key: message; valid: hint``."""

    severity: Severity
    code: str
    key: str  # e.g. "tasks[0]" or "tasks[0].outputs[2]"
    message: str
    loc: Location
    hint: str = ""
    subjects: tuple[str, ...] = ()  # task names, "task.coord" or output labels concerned

    def as_error(self) -> SpecError:
        return SpecError(self.loc, self.key, self.message, self.hint)

    def one_line(self) -> str:
        return self.as_error().one_line()


@dataclass
class TaskState:
    """Numbers of one task at q."""

    task: TaskSpec
    chi: np.ndarray  # closed χ_f (6)
    residual: float
    j_vkc: np.ndarray  # 6×6
    j_r: np.ndarray  # 6×n
    ratio: float  # σ_min/σ_max of J_vkc


@dataclass
class Report:
    spec: Spec
    q: np.ndarray
    findings: list[Finding] = field(default_factory=list)
    tasks: list[TaskState] = field(default_factory=list)
    a: np.ndarray | None = None  # m×n
    a_rank: int | None = None
    c_y: np.ndarray | None = None  # m×m
    rows: list[RowAnalysis] = field(default_factory=list)  # eqs. 27-28 per output
    drift_dim: int | None = None
    self_motion_dim: int | None = None

    def of(self, severity: Severity) -> list[Finding]:
        return [f for f in self.findings if f.severity == severity]

    @property
    def errors(self) -> list[Finding]:
        return self.of("error")

    @property
    def warnings(self) -> list[Finding]:
        return self.of("warning")

    def failures(self, strict: bool = False) -> list[Finding]:
        """The errors (and, with ``strict``, the warnings): what makes check and compile fail."""
        return self.errors + (self.warnings if strict else [])

    def blocking(self, strict: bool = False) -> Finding | None:
        """The first of :meth:`failures`, or None."""
        return next(iter(self.failures(strict)), None)


# --- helpers ------------------------------------------------------------------------------------


def _task_key(spec: Spec, task: TaskSpec) -> str:
    return f"tasks[{spec.tasks.index(task)}]"


def _output_key(spec: Spec, out: OutputSpec) -> str:
    for ti, t in enumerate(spec.tasks):
        for oi, o in enumerate(t.outputs):
            if o is out:
                return f"tasks[{ti}].outputs[{oi}]"
    raise AssertionError(out)


def _at(spec: Spec, loc: Location) -> Location:
    return Location(spec.source, loc.line, loc.col)


def _ratio(mat: np.ndarray) -> float:
    """σ_min/σ_max of a square or tall/wide matrix (0 if not finite or all zero)."""
    if mat.size == 0 or not np.all(np.isfinite(mat)):
        return 0.0
    s = np.linalg.svd(mat, compute_uv=False)
    return float(s[-1] / s[0]) if s[0] > 0 else 0.0


def _fmt(x: float) -> str:
    return f"{0.0 if abs(x) < 5e-5 else x:.4g}"


def _names(items: Sequence[str], last: str = "and") -> str:
    if len(items) <= 1:
        return "".join(items)
    return ", ".join(items[:-1]) + f" {last} " + items[-1]


def _combination(coef: np.ndarray, labels: Sequence[str]) -> str:
    """E.g. 'pose.z − height.z2' for the coefficients (1, −1), scaled to a first term of +1."""
    coef = coef / coef[np.argmax(np.abs(coef) > 1e-3)]
    text = ""
    for c, label in zip(coef, labels, strict=True):
        if abs(c) <= 1e-3:
            continue
        size = "" if abs(abs(c) - 1.0) < 5e-3 else f"{abs(c):.2g}·"
        sign = ("−" if c < 0 else "+") if text else ("−" if c < 0 else "")
        text += f" {sign} {size}{label}" if text else f"{sign}{size}{label}"
    return text


def _groups(projector: np.ndarray, tol: float) -> list[list[int]]:
    """Connected groups of indices that a null-space projector P couples (|P_ij| > tol)."""
    m = projector.shape[0]
    involved = [i for i in range(m) if projector[i, i] > tol]
    groups: list[list[int]] = []
    seen: set[int] = set()
    for i in involved:
        if i in seen:
            continue
        group, stack = [], [i]
        seen.add(i)
        while stack:
            k = stack.pop()
            group.append(k)
            for j in involved:
                if j not in seen and abs(projector[k, j]) > tol:
                    seen.add(j)
                    stack.append(j)
        groups.append(sorted(group))
    return groups


# --- numeric functions of one task ----------------------------------------------------------------


def _task_function(model: Model, task: TaskSpec) -> ca.Function:
    """(q, χ) → (e, J_vkc, J_r, residual): the Newton error of eq. 1, both Jacobians and the
    whole-SE(3) residual (numeric)."""
    q = ca.SX.sym("q", model.n)
    chi = ca.SX.sym("chi", 6)
    kin = model.kinematics(q, task.o2)
    obj = model.spec.object(task.o1)
    t_w_o1 = np.eye(4) if obj is None else obj.pose.matrix()
    t_rob = se3.compose(se3.sx(np.linalg.inv(t_w_o1)), kin.pose)
    t_vkc, j_vkc = vkc_pose_and_jacobian([p.type for p in task.vkc], chi)
    outs = [pose_error(t_vkc, t_rob), j_vkc, kin.jacobian, closure_residual(t_vkc, t_rob)]
    return ca.Function("task", [q, chi], outs)


def _evaluate(f: ca.Function, q: np.ndarray, chi: np.ndarray) -> tuple[np.ndarray, ...]:
    e, j_vkc, j_r, res = f(q, chi)
    return np.asarray(e).ravel(), np.asarray(j_vkc), np.asarray(j_r), np.asarray(res).ravel()


def _close(f: ca.Function, q: np.ndarray, chi0: np.ndarray) -> tuple[np.ndarray, float]:
    """Loop closure robust to a singular J_vkc: minimum-norm Newton steps, at most 0.5 long."""
    chi = chi0.astype(float).copy()
    best, best_res = chi.copy(), np.inf
    for _ in range(200):
        e, j_vkc, _, residual = _evaluate(f, q, chi)
        res = float(residual[0])
        if not np.isfinite(res):
            break
        if res < best_res:
            best, best_res = chi.copy(), res
        if res < CLOSURE_TOL:
            break
        if not np.all(np.isfinite(j_vkc)):
            break
        step = np.linalg.lstsq(j_vkc, e, rcond=1e-10)[0]
        norm = float(np.linalg.norm(step))
        if not np.isfinite(norm) or norm == 0.0:
            break
        chi = chi + step * min(1.0, 0.5 / norm)
    return best, best_res


# --- the checks ---------------------------------------------------------------------------------


def _check_jf(model: Model, state: TaskState, f: ca.Function, q: np.ndarray) -> list[Finding]:
    spec, task = model.spec, state.task
    if state.ratio >= JF_ILL:
        return []
    singular = state.ratio < JF_SINGULAR
    # which coordinate's value causes it: the one whose change restores the conditioning most
    gains = []
    for k in range(6):
        best = 0.0
        for delta in (PERTURB, -PERTURB):
            chi = state.chi.copy()
            chi[k] += delta
            best = max(best, _ratio(_evaluate(f, q, chi)[1]))
        gains.append(best / max(state.ratio, 1e-300))
    k = int(np.argmax(gains))
    coord = task.coords[k]
    cause = f"{coord} = {_fmt(state.chi[k])}" if gains[k] > 10.0 else "this configuration"
    _, _, vt = np.linalg.svd(state.j_vkc)
    null = np.abs(vt[-1])
    moving = [task.coords[i] for i in range(6) if null[i] > 0.2 * null.max()]
    o2 = "the tool" if task.o2 == "tool" else f"link {task.o2}"
    what = (
        f"{_names(moving)} then move {o2} the same way"
        if len(moving) > 1
        else f"{_names(moving)} does not move {o2}"
    )
    word = "singular" if singular else "ill-conditioned"
    return [
        Finding(
            "error" if singular else "warning",
            "jf-singular" if singular else "jf-ill-conditioned",
            _task_key(spec, task),
            f"J_f of task '{task.name}' is {word} at {cause} "
            f"(σ_min/σ_max = {state.ratio:.2g}): {what}",
            _at(spec, task.loc),
            f"robot.nominal_q (or --q) and warm_start away from {cause}"
            if gains[k] > 10.0
            else "another robot.nominal_q or VKC",
            (task.name, f"{task.name}.{coord}"),
        )
    ]


def _check_robot(model: Model, report: Report) -> list[Finding]:
    out: list[Finding] = []
    seen: set[str] = set()
    for st in report.tasks:
        if st.task.o2 in seen:
            continue
        seen.add(st.task.o2)
        s = np.linalg.svd(st.j_r, compute_uv=False)
        rank = int(np.sum(s > A_RANK * max(s[0], 1e-300)))
        if rank < min(6, model.n):
            out.append(
                Finding(
                    "warning",
                    "robot-singular",
                    "robot.nominal_q",
                    f"the robot is singular at q: J_r of {st.task.o2} has rank {rank} < "
                    f"{min(6, model.n)}",
                    _at(model.spec, model.spec.robot.loc),
                    "a configuration away from the robot's singularities",
                    (st.task.o2,),
                )
            )
    return out


def _check_a(model: Model, report: Report, robot_singular: bool) -> list[Finding]:
    spec, a = model.spec, report.a
    assert a is not None
    outputs = spec.outputs
    m, n = a.shape
    u, s, _ = np.linalg.svd(a, full_matrices=True)
    smax = float(s[0]) if s.size else 0.0
    rank = int(np.sum(s > A_RANK * max(smax, 1e-300)))
    report.a_rank = rank
    findings: list[Finding] = []
    if rank < m:
        null = u[:, rank:]
        projector = null @ null.T
        for group in _groups(projector, 1e-6):
            labels = [outputs[i].label for i in group]
            last = outputs[group[-1]]
            if len(group) == 1:
                findings.append(
                    Finding(
                        "warning",
                        "a-output-stuck",
                        _output_key(spec, last),
                        f"output {labels[0]} cannot move at this configuration: its row of A "
                        "is zero (no joint changes it)",
                        _at(spec, last.loc),
                        "a configuration away from the singularity, or another output",
                        tuple(labels),
                    )
                )
                continue
            # the combination of the group that no joint motion changes
            sub = null[group, :]
            _, v = np.linalg.eigh(sub @ sub.T)
            combo = _combination(v[:, -1], labels)
            why = (
                "the robot is singular here"
                if robot_singular
                else f"more outputs than joints (m = {m} > n = {n})"
                if m > n
                else "they constrain the same motion"
            )
            findings.append(
                Finding(
                    "warning",
                    "a-conflict",
                    _output_key(spec, last),
                    f"outputs {_names(labels)} conflict ({why}): no joint motion changes "
                    f"{combo}; A has rank {rank} < m = {m}, the solver trades them off by "
                    "conflict_weight",
                    _at(spec, last.loc),
                    f"drop one of {_names(labels)} or change its coordinate",
                    tuple(labels),
                )
            )
    elif m:
        # nearly dependent rows: the conditioning of A with unit rows (its directions)
        unit = a / np.linalg.norm(a, axis=1, keepdims=True)
        u, s, _ = np.linalg.svd(unit, full_matrices=False)
        if s[-1] < A_ILL * s[0]:
            combo_w = u[:, -1]
            group = [i for i in range(m) if abs(combo_w[i]) > 0.05 * np.max(np.abs(combo_w))]
            labels = [outputs[i].label for i in group]
            last = outputs[group[-1]]
            findings.append(
                Finding(
                    "warning",
                    "a-ill-conditioned",
                    _output_key(spec, last),
                    f"outputs {_names(labels)} nearly conflict: their rows of A are almost "
                    f"dependent (σ_min/σ_max of A with unit rows = {s[-1] / s[0]:.2g}), small "
                    "errors ask for large joint velocities",
                    _at(spec, last.loc),
                    "outputs that constrain clearly different motions, or another nominal_q",
                    tuple(labels),
                )
            )
    return findings


def _check_cy(model: Model, report: Report) -> list[Finding]:
    spec, c_y = model.spec, report.c_y
    assert c_y is not None
    outputs = spec.outputs
    # scaled to a unit diagonal, so that outputs in m/N and rad/(N·m) weigh alike; an output
    # with (almost) no compliance of its own keeps it and shows up as a zero eigenvalue
    sym = 0.5 * (c_y + c_y.T)
    diag = np.diag(sym)
    dmax = float(max(diag.max(initial=0.0), 1e-300))
    scale = np.sqrt(np.where(diag > CY_ZERO * dmax, diag, dmax))
    lam, vec = np.linalg.eigh(sym / np.outer(scale, scale))
    bad = lam <= CY_PD
    if not np.any(bad):
        return []
    null = vec[:, bad]
    findings = []
    for group in _groups(null @ null.T, 1e-6):
        labels = [outputs[i].label for i in group]
        acting = [outputs[i] for i in group if outputs[i].weight > 0.0]
        last = acting[-1] if acting else outputs[group[-1]]
        lam_g = float(np.min(lam[bad]))
        indefinite = lam_g < -CY_PD
        message = (
            f"C_y is {'indefinite' if indefinite else 'not positive definite'} along "
            f"{_names(labels)} (smallest eigenvalue {lam_g:.2g} with a unit diagonal)"
        )
        if acting:
            message += (
                f": the force term of eq. 25 cannot act on {_names([o.label for o in acting])} "
                "there, and eq. 27 has no finite stiffness"
            )
        else:
            message += ": position outputs only, eq. 25 does not use it there"
        findings.append(
            Finding(
                "error" if acting or indefinite else "info",
                "cy-not-pd",
                _output_key(spec, last),
                message,
                _at(spec, last.loc),
                "outputs that the robot and environment compliance can move independently",
                tuple(labels),
            )
        )
    return findings


def _check_free(model: Model, report: Report) -> list[Finding]:
    spec, a = model.spec, report.a
    assert a is not None and report.a_rank is not None
    findings: list[Finding] = []
    for st in report.tasks:
        used = {o.coord for o in st.task.outputs if o.coord is not None}
        free = [c for c in st.task.coords if c not in used]
        if free:
            findings.append(
                Finding(
                    "info",
                    "free-coords",
                    f"{_task_key(spec, st.task)}.outputs",
                    f"task '{st.task.name}' leaves {_names(free)} free (no output)",
                    _at(spec, st.task.loc),
                    "",
                    tuple(f"{st.task.name}.{c}" for c in free),
                )
            )
    _, _, vt = np.linalg.svd(a, full_matrices=True)
    null = vt[report.a_rank :, :].T  # n × k, joint motions that change no output
    k = null.shape[1]
    if k == 0:
        report.drift_dim = report.self_motion_dim = 0
        return findings
    # feature-coordinate motion of every task per unit null-space joint motion
    blocks = [np.linalg.solve(st.j_vkc, st.j_r @ null) for st in report.tasks]
    moved = np.vstack(blocks)  # 6T × k
    s = np.linalg.svd(moved, compute_uv=False) if moved.size else np.zeros(0)
    drift = int(np.sum(s > DRIFT_TOL))
    report.drift_dim, report.self_motion_dim = drift, k - drift
    if drift:
        row_norm = np.linalg.norm(moved, axis=1)
        labels, first = [], None
        for ti, st in enumerate(report.tasks):
            for c, coord in enumerate(st.task.coords):
                if row_norm[6 * ti + c] > max(DRIFT_TOL, 0.05 * row_norm.max()):
                    labels.append(f"{st.task.name}.{coord}")
                    first = first or st.task
        assert first is not None
        findings.append(
            Finding(
                "warning",
                "drift",
                f"{_task_key(spec, first)}.outputs",
                f"{drift} task-space direction{'s' if drift > 1 else ''} that no output "
                f"constrains: the robot can move {_names(labels)} without changing any output "
                "(no feedback there: only the joint impedance holds it, and the command "
                "drifts along it as the robot moves)",
                _at(spec, first.loc),
                f"an output for {_names(labels, 'or')}",
                tuple(labels),
            )
        )
    if k - drift:
        findings.append(
            Finding(
                "info",
                "self-motion",
                "robot",
                f"{k - drift} joint-space direction{'s' if k - drift > 1 else ''} "
                f"(n − rank(A) = {model.n} − {report.a_rank}"
                + (f", minus {drift} of drift" if drift else "")
                + f") move{'' if k - drift > 1 else 's'} no task frame: self-motion, which the "
                "minimum-norm solver leaves where it is",
                _at(spec, spec.robot.loc),
                "",
            )
        )
    return findings


# --- entry points -------------------------------------------------------------------------------


def parse_q(model: Model, values: Sequence[float] | None) -> np.ndarray | None:
    """``--q`` → a joint vector, or a SpecError naming the command line."""
    if values is None:
        return None
    if len(values) != model.n or not all(np.isfinite(v) for v in values):
        raise SpecError(
            Location("<command line>"),
            "--q",
            f"expected {model.n} finite joint values, got {len(values)}",
            f"{model.n} numbers [rad or m]",
        )
    return np.array(values, dtype=float)


def _check_limits(model: Model) -> list[Finding]:
    """Joints without a velocity limit: the C/FMU step never flags them (VELOCITY_LIMIT)."""
    robot = model.spec.robot
    free = [j.name for j in robot.joints if not np.isfinite(j.velocity)]
    if not free:
        return []
    return [
        Finding(
            "info",
            "no-velocity-limit",
            "robot.velocity_limits",
            f"{_names(free)} {'has' if len(free) == 1 else 'have'} no velocity limit in "
            f"{Path(robot.urdf).name}: the generated controllers never flag "
            f"{'its' if len(free) == 1 else 'their'} q̇_d (status bit VELOCITY_LIMIT)",
            _at(model.spec, robot.loc),
            f"robot.velocity_limits: one number or {model.n} [rad/s or m/s]",
            tuple(free),
        )
    ]


def check_model(model: Model, q: np.ndarray | None = None) -> Report:
    """Run every check at ``q`` (default robot.nominal_q)."""
    spec = model.spec
    q = np.array(spec.robot.nominal_q if q is None else q, dtype=float)
    report = Report(spec, q)
    findings = report.findings
    findings.extend(_check_limits(model))
    functions = [_task_function(model, t) for t in spec.tasks]
    # the loop closed as every backend closes it at start-up (the branch search from the warm
    # start); if that fails, by robust minimum-norm steps, to tell a bad warm start from a
    # singular J_f
    try:
        chi_model: np.ndarray | None = model.closed_chi(q)
        model_error: SpecError | None = None
    except SpecError as failure:
        chi_model, model_error = None, failure
    warm = model.warm_start()
    for ti, (task, f) in enumerate(zip(spec.tasks, functions, strict=True)):
        if chi_model is not None:
            chi = chi_model[6 * ti : 6 * ti + 6]
            res = float(_evaluate(f, q, chi)[3][0])
        else:
            chi, res = _close(f, q, warm[6 * ti : 6 * ti + 6])
        _, j_vkc, j_r, _ = _evaluate(f, q, chi)
        report.tasks.append(TaskState(task, chi, res, j_vkc, j_r, _ratio(j_vkc)))
        if not (res < 1e-8 and np.all(np.isfinite(j_vkc)) and np.all(np.isfinite(j_r))):
            findings.append(
                Finding(
                    "error",
                    "closure",
                    f"{_task_key(spec, task)}.warm_start",
                    f"the loop of task '{task.name}' does not close at q (residual {res:.3g}): "
                    f"no VKC pose near the warm start matches {task.o1} → {task.o2}",
                    _at(spec, task.loc),
                    "feature coordinates near the solution at robot.nominal_q",
                    (task.name,),
                )
            )
            continue
        findings.extend(_check_jf(model, report.tasks[-1], f, q))
    if report.errors:
        return report  # without closed, regular loops there is no A, C_y or analysis
    if (err := model_error) is not None:
        findings.append(Finding("error", "warm-start", err.key, err.message, err.where, err.valid))
    params = model.default_parameters()
    inputs = {
        "q": q,
        "q_cmd": q,
        "tau_ext": np.zeros(model.n),
        "chi_f_guess": np.concatenate([st.chi for st in report.tasks]),
        "y_d": np.zeros(model.m),
        "y_d_dot": np.zeros(model.m),
        "tau_y_d": np.zeros(model.m),
        "tau_y_d_dot": np.zeros(model.m),
        **params,
    }
    out = model.analysis_function()(**inputs)
    a, c_y = np.asarray(out["A"]), np.asarray(out["C_y"])
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(c_y))):
        task = spec.tasks[0]
        findings.append(
            Finding(
                "error",
                "not-finite",
                _task_key(spec, task),
                "A or C_y is not finite at this configuration",
                _at(spec, task.loc),
                "poses, stiffnesses and compliances of a sensible size",
            )
        )
        return report
    report.a, report.c_y = a, c_y
    robot = _check_robot(model, report)
    findings.extend(robot)
    findings.extend(_check_a(model, report, bool(robot)))
    findings.extend(_check_cy(model, report))
    findings.extend(_check_free(model, report))
    report.rows = analyse_rows(model.rows, c_y, params["w"], params["kp"])
    return report


def check_spec(spec: Spec, q: np.ndarray | None = None) -> Report:
    return check_model(Model(spec), q)
