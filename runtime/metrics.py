"""What each experiment shows, measured from the log next to what the paper's equations predict.

Each figure carries its acceptance bound (from issue 4) so that the report and the tests judge
it the same way.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from itasc_spec.model import Model
from runtime.loop import RunLog, row_index
from runtime.scenario import Scenario


@dataclass(frozen=True)
class Figure:
    name: str
    measured: float
    predicted: float | None  # what the equations say, if they say something
    unit: str
    bound: str  # the acceptance rule, in words
    passed: bool | None  # None: reported only

    def row(self) -> tuple[str, str, str, str, str]:
        pred = "-" if self.predicted is None else _num(self.predicted)
        verdict = {True: "yes", False: "**no**", None: "-"}[self.passed]
        return (self.name, f"{_num(self.measured)} {self.unit}", f"{pred}", self.bound, verdict)


def _num(x: float) -> str:
    if math.isnan(x):
        return "nan"
    return f"{x:.4g}"


def _window(log: RunLog, scenario: Scenario, name: str) -> np.ndarray:
    a, b = scenario.windows[name]
    return (log.t >= a) & (log.t <= min(b, log.t[-1]))


def _rel_figure(name: str, measured: float, predicted: float, unit: str, tol: float) -> Figure:
    ok = abs(measured - predicted) <= tol * abs(predicted)
    return Figure(name, measured, predicted, unit, f"within {tol:.0%} of prediction", ok)


def tool_error_mm(log: RunLog, model: Model, sel: np.ndarray) -> np.ndarray:
    """Distance [mm] between the tool and where the set-points put it (cylindrical rows)."""
    h, th, r = (row_index(model, c) for c in ("h", "theta", "r"))

    def point(y: np.ndarray) -> np.ndarray:
        return np.stack([-y[:, r] * np.sin(y[:, th]), y[:, r] * np.cos(y[:, th]), y[:, h]], 1)

    return 1e3 * np.linalg.norm(point(log.y[sel]) - point(log.y_d[sel]), axis=1)


def static_prediction(log: RunLog, model: Model, sel: np.ndarray) -> np.ndarray:
    """Eq. 26 solved for the displacement of the impedance rows under the applied force:
    y − y_d = W/(1 − W) 𝔆_y f, with f the generalised force on the robot (f = −τ_y)."""
    w = log.w[sel].mean(0)
    c_y = log.C_y[sel].mean(0)
    f = log.f_feature[sel].mean(0)
    ratio = np.where((w > 0) & (w < 1), w / np.where(w < 1, 1 - w, 1), 0.0)
    return ratio * (c_y @ f)


def exp_position_push(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    push, steady = _window(log, sc, "push"), _window(log, sc, "steady")
    return [
        Figure(
            "max tool deviation during the push",
            float(tool_error_mm(log, model, push).max()),
            None,
            "mm",
            "reported",
            None,
        ),
        Figure(
            "steady-state tool error after release",
            float(tool_error_mm(log, model, steady).max()),
            0.0,
            "mm",
            "< 1 mm",
            bool(tool_error_mm(log, model, steady).max() < 1.0),
        ),
    ]


def exp_impedance_push(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    static = _window(log, sc, "static")
    disp = (log.y[static] - log.y_d[static]).mean(0)
    pred = static_prediction(log, model, static)
    figs = []
    for name, unit in (("h", "m"), ("theta", "rad")):
        i = row_index(model, name)
        figs.append(
            _rel_figure(
                f"static displacement of {name} (eq. 26)",
                float(disp[i]),
                float(pred[i]),
                unit,
                0.10,
            )
        )
        k = (1 - log.w[static, i].mean()) / (log.w[static, i].mean() * log.C_y[static, i, i].mean())
        figs.append(
            Figure(
                f"stiffness along {name} (eq. 27)",
                float(log.f_feature[static, i].mean() / disp[i]),
                float(k),
                "N/m" if unit == "m" else "N·m/rad",
                "reported (diagonal form)",
                None,
            )
        )
    figs.append(_first_order_fit(log, model, sc))
    return figs


def _first_order_fit(log: RunLog, model: Model, sc: Scenario) -> Figure:
    """After release the free impedance rows return as e(t) = e0 exp(−t/τ); eq. 25 with no force
    predicts τ = 1/((1 − w) kp). Fit τ on h by log-linear least squares."""
    sel = _window(log, sc, "release")
    i = row_index(model, "h")
    e = np.abs(log.y[sel, i] - log.y_d[sel, i])
    t = log.t[sel]
    keep = e > 0.02 * e.max()
    slope = np.polyfit(t[keep] - t[0], np.log(e[keep]), 1)[0]
    w = log.w[sel, i].mean()
    kp = model.default_parameters()["kp"][i]
    pred = 1.0 / ((1 - w) * kp)
    return _rel_figure(
        "return time constant of h after release", float(-1.0 / slope), float(pred), "s", 0.25
    )


def exp_force_push(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    sel = _window(log, sc, "damper")
    figs = []
    for name, unit in (("h", "m/s"), ("theta", "rad/s")):
        i = row_index(model, name)
        vel = float(np.polyfit(log.t[sel], log.y[sel, i], 1)[0])
        kp = log.w[sel, i].mean() * model.default_parameters()["kp"][i]
        pred = float(kp * (log.C_y[sel].mean(0) @ log.f_feature[sel].mean(0))[i])
        figs.append(
            _rel_figure(f"velocity of {name} under the push (eq. 28 damper)", vel, pred, unit, 0.10)
        )
    r = row_index(model, "r")
    dev = float(1e3 * np.abs(log.y[sel, r] - log.y_d[sel, r]).max())
    figs.append(
        Figure(
            "max deviation of r from the cylinder under the push",
            dev,
            0.0,
            "mm",
            "< 1 mm",
            dev < 1.0,
        )
    )
    dev_all = float(1e3 * np.abs(log.y[:, r] - log.y_d[:, r]).max())
    figs.append(
        Figure(
            "max deviation of r over the whole run (release, hand)",
            dev_all,
            None,
            "mm",
            "reported",
            None,
        )
    )
    return figs


def exp_position_move(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    move, steady = _window(log, sc, "move"), _window(log, sc, "steady")
    th = row_index(model, "theta")
    e_move = tool_error_mm(log, model, move)
    e_ss = float(tool_error_mm(log, model, steady).max())
    return [
        Figure(
            "max tool tracking error during the move",
            float(e_move.max()),
            None,
            "mm",
            "reported",
            None,
        ),
        Figure(
            "max θ tracking error during the move",
            float(np.abs(log.y[move, th] - log.y_d[move, th]).max()),
            None,
            "rad",
            "reported",
            None,
        ),
        Figure("steady-state tool error", e_ss, 0.0, "mm", "< 1 mm", e_ss < 1.0),
    ]


def time_lag(log: RunLog, model: Model, sel: np.ndarray, name: str = "theta") -> float:
    """The delay s [s], up to 2 s, that best aligns y(t) with y_d(t − s) during the move."""
    i = row_index(model, name)
    y, yd = log.y[sel, i], log.y_d[sel, i]
    dt = float(log.t[1] - log.t[0])
    shifts = range(min(int(2.0 / dt), y.size // 2))
    errors = [float(np.mean((y[k:] - yd[: yd.size - k]) ** 2)) for k in shifts]
    return float(np.argmin(errors)) * dt


def exp_impedance_move(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    move, steady = _window(log, sc, "move"), _window(log, sc, "steady")
    th = row_index(model, "theta")
    w = float(log.w[move, th].mean())
    kp = float(model.default_parameters()["kp"][th])
    lag = time_lag(log, model, move)
    e_ss = float(tool_error_mm(log, model, steady).max())
    return [
        Figure(
            f"time lag of θ behind θ_d ({sc.sensing} τ_ext)",
            lag,
            w / ((1 - w) * kp),
            "s",
            "reported; eq. 25 with zero force predicts w/((1−w) kp)",
            None,
        ),
        Figure(
            "max tool tracking error during the move",
            float(tool_error_mm(log, model, move).max()),
            None,
            "mm",
            "reported",
            None,
        ),
        Figure(
            "RMS of the sensed τ_θ during the move (inertia leaking into the estimate)",
            float(np.sqrt(np.mean(log.tau_y[move, th] ** 2))),
            None,
            "N·m",
            "reported",
            None,
        ),
        Figure("steady-state tool error", e_ss, 0.0, "mm", "reported", None),
    ]


def exp_force_contact(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    sel = _window(log, sc, "profile")
    h = row_index(model, "h")
    err_ctrl = log.tau_y[sel, h] - log.tau_y_d[sel, h]
    # what the robot really exerts on the table along h (upwards): minus the contact force on it
    err_true = -log.f_contact[sel, 2] - log.tau_y_d[sel, h]
    motion = float(1e3 * np.abs(log.tool[sel] - log.tool[sel][0]).max())
    rms = float(np.sqrt(np.mean(err_ctrl**2)))
    return [
        Figure(
            "RMS force-tracking error along h (controller's τ_h)",
            rms,
            0.0,
            "N",
            "< 0.5 N",
            rms < 0.5,
        ),
        Figure(
            "RMS error of the true contact force",
            float(np.sqrt(np.mean(err_true**2))),
            0.0,
            "N",
            "reported",
            None,
        ),
        Figure("max tool motion during the force profile", motion, None, "mm", "reported", None),
    ]


METRICS = {
    1: exp_position_push,
    2: exp_impedance_push,
    3: exp_force_push,
    4: exp_position_move,
    5: exp_impedance_move,
    6: exp_force_contact,
}


def figures(log: RunLog, model: Model, sc: Scenario) -> list[Figure]:
    """The experiment's figures; none if the run stops before one of its windows ends."""
    cut = [
        name
        for name, (_, end) in sc.windows.items()
        if end > log.t[-1] + 1.5 * (log.t[1] - log.t[0])
    ]
    if cut:
        return [
            Figure(
                f"not measured: the run ends before window(s) {', '.join(cut)}",
                math.nan,
                None,
                "",
                "reported",
                None,
            )
        ]
    return [
        *METRICS[sc.number](log, model, sc),
        joint_rate_figure(log, model),
        joint_margin_figure(log, model),
    ]


def joint_rate_figure(log: RunLog, model: Model) -> Figure:
    """The fastest joint command of the run as a fraction of its joint's velocity limit (the
    URDF's or the spec's): below 1, no step of the generated C/FMU has VELOCITY_LIMIT."""
    limits = np.array([j.velocity for j in model.spec.robot.joints])
    rates = np.abs(np.diff(log.q_cmd, axis=0)) / np.diff(log.t)[:, None]
    peak = 100.0 * float(np.max(rates / limits)) if len(rates) else 0.0
    name = "peak joint command rate, of its joint's velocity limit"
    return Figure(name, peak, None, "%", "< 100 % (no VELOCITY_LIMIT)", peak < 100.0)


def joint_margin_figure(log: RunLog, model: Model) -> Figure:
    """How close the joint command came to a position limit (the URDF's): above 0, no step of
    the generated C/FMU has JOINT_LIMIT."""
    joints = model.spec.robot.joints
    lower = np.array([j.lower for j in joints])
    upper = np.array([j.upper for j in joints])
    margin = float(np.min(np.minimum(log.q_cmd - lower, upper - log.q_cmd)))
    name = "smallest distance of the joint command to a position limit"
    return Figure(name, margin, None, "rad", "> 0 (no JOINT_LIMIT)", margin > 0.0)
