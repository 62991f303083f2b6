"""Well-posedness of a compiled spec at one configuration (nominal_q or a given q).

Each check is a module of this package and returns :class:`~.findings.Finding` s that name the
task, coordinate or output responsible and point at where it was written in the spec:

- :mod:`.closure`: ``closure``, the loop (eq. 1) does not close at q from any χ near the warm
  start; ``warm-start``, it closes, but not by the start-up branch search;
- :mod:`.jf`: ``jf-singular`` / ``jf-ill-conditioned``, J_f = −J_vkc singular or badly
  conditioned, with the coordinate whose value causes it (``r = 0`` for the cylinder) and the
  coordinates that then move o2 the same way;
- :mod:`.robot_rank`: ``robot-singular``, J_r of an o2 frame loses rank;
- :mod:`.conflicts`: ``a-conflict`` / ``a-output-stuck`` / ``a-ill-conditioned``, A of eq. 8
  rank-deficient (outputs no joint motion can change independently) or nearly so;
- :mod:`.compliance`: ``cy-not-pd``, 𝔆_y (eqs. 14-18) not positive definite along the outputs
  named (an error if a force or impedance output is among them); ``not-finite`` (here): A or
  𝔆_y overflowed;
- :mod:`.unconstrained`: ``drift``, task-space directions that no output constrains,
  ``self-motion``, joint-space redundancy that moves no task frame, ``free-coords``;
- :mod:`.velocity_limits`: ``no-velocity-limit``, joints the controllers never flag;
- :mod:`.position_limits`: ``near-joint-limit``, joints at q near a position limit (the limit
  handling then slows the task down, or lets the joint move only away from it);
- :mod:`.plausibility`: the spec's numbers alone (a VKC singular for every χ, degrees, lengths
  beyond the reach, a compliance that looks like a stiffness, K_p·T, the period);
- and, per output, the stiffness of eq. 27 and the damping of eq. 28 (``Report.rows``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from itasc_spec.diagnostics.closure import close_tasks
from itasc_spec.diagnostics.compliance import check_cy
from itasc_spec.diagnostics.conflicts import check_a
from itasc_spec.diagnostics.findings import Finding, Report, at, task_key
from itasc_spec.diagnostics.jf import check_jf
from itasc_spec.diagnostics.plausibility import check_plausibility
from itasc_spec.diagnostics.position_limits import check_position_limits
from itasc_spec.diagnostics.robot_rank import check_robot
from itasc_spec.diagnostics.unconstrained import check_free
from itasc_spec.diagnostics.velocity_limits import check_velocity_limits
from itasc_spec.errors import Location, SpecError
from itasc_spec.model import Model
from itasc_spec.model.analysis import analyse_rows
from itasc_spec.spec.schema import Spec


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


def check_model(
    model: Model,
    q: np.ndarray | None = None,
    guess: np.ndarray | None = None,
    spec_checks: bool = True,
) -> Report:
    """Run every check at ``q`` (default robot.nominal_q), the loops closed from ``guess``
    (default: the spec's warm start). ``spec_checks`` False leaves out the checks of the spec
    alone (plausibility, velocity limits), which do not depend on q (along a path, they are
    run once)."""
    spec = model.spec
    q = np.array(spec.robot.nominal_q if q is None else q, dtype=float)
    report = Report(spec, q)
    findings = report.findings
    if spec_checks:
        findings.extend(check_plausibility(spec))
        findings.extend(check_velocity_limits(model))
    # a VKC singular for every χ neither closes nor is regular anywhere: the closure and J_f
    # findings of its task would blame the configuration
    broken = {spec.tasks[d.task].name for d in model.vkc_defects}
    broken_keys = {task_key(spec, t) for t in spec.tasks if t.name in broken}
    findings.extend(check_position_limits(model, q))
    closed, warm_start = close_tasks(model, q, report, guess)
    findings[:] = [f for f in findings if not (f.code == "closure" and f.subjects[0] in broken)]
    for state, f in closed:
        if state.task.name not in broken:
            findings.extend(check_jf(model, state, f, q))
    if report.errors:
        return report  # without closed, regular loops there is no A, C_y or analysis
    if warm_start is not None and warm_start.key.split(".")[0] not in broken_keys:
        findings.append(warm_start)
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
                task_key(spec, task),
                "A or C_y is not finite at this configuration",
                at(spec, task.loc),
                "poses, stiffnesses and compliances of a sensible size",
            )
        )
        return report
    report.a, report.c_y = a, c_y
    robot = check_robot(model, report)
    findings.extend(robot)
    findings.extend(check_a(model, report, bool(robot)))
    findings.extend(check_cy(model, report))
    findings.extend(check_free(model, report))
    report.rows = analyse_rows(model.rows, c_y, params["w"], params["kp"])
    return report


def check_spec(spec: Spec, q: np.ndarray | None = None) -> Report:
    return check_model(Model(spec), q)
