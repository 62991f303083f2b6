"""Runtime safety (issue 6, part 5): force control in free space, contact stability over w,
the effect of a mis-estimated environment compliance (the paper's section V), and issue 12's
closed-loop fault cases (the scenarios of ``specs/faults``: faults injected, measured against
the same scenario run without them).

Every case is a scenario built here and run through :func:`runtime.loop.run`; the figures
carry their predictions and bounds like the experiments' (:class:`runtime.metrics.Figure`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

import itasc_spec
from itasc_spec.model import Model
from runtime.backends import make_controller
from runtime.loop import RunLog, row_index, run
from runtime.metrics import Figure
from runtime.plant import Plant, make_plant
from runtime.profiles import SoftPad
from runtime.progress import Progress
from runtime.scenario import EXPERIMENTS, Environment, Profile, Ref, Scenario, Segment, Switch

SPEC = EXPERIMENTS.parent / "cylinder_lwr.yaml"
FAULTS = EXPERIMENTS.parent / "faults"  # issue 12's fault scenarios
TABLE_TOP = 0.3  # [m], runtime/models/build_lwr_mjcf.py
H_SURFACE = TABLE_TOP - 0.5  # h of the table top (o1 at z = 0.5)
PAD = SoftPad(z=TABLE_TOP + 0.02, stiffness=2000.0, damping=100.0)  # compliance ~ the robot's
COMPLIANCE_FACTORS = (0.1, 0.3, 1.0, 3.0, 10.0)
# below ~50 ms the joint impedance (K_q = 1000 N·m/rad against link and rotor inertia) no longer
# follows q_cmd quasi-statically, so eq. 22's time constant is only a lower bound there
QUASI_STATIC_LIMIT = 0.05  # [s]
WEIGHTS = (0.0, 0.2, 0.5, 0.8, 1.0)
CONTACT_FORCE = -10.0  # [N], τ_h,d in contact
SWITCH_T = 3.0  # [s], approach in position, then the mode under test
CONTACT_DURATION = 18.0  # [s]: the tip's stick-slip transient takes ~10 s to die out


@dataclass(frozen=True)
class Study:
    title: str
    figures: list[Figure]
    logs: dict[str, RunLog]


def _model() -> Model:
    return itasc_spec.load(SPEC, {"h": "position", "theta": "position"})


def _plant(model: Model) -> Plant:
    return make_plant(model)


def _contact_scenario(weight: float, duration: float, surface: float = H_SURFACE) -> Scenario:
    """Approach the surface at h = ``surface`` in position, then switch h to weight w with
    τ_h,d = −10 N."""
    return Scenario(
        title=f"contact, w = {weight:g}",
        spec=SPEC,
        duration=duration,
        name=f"contact_w{weight:g}",
        setpoints=(Profile(Ref("h"), (Segment("move", 0.0, surface, 2.5),)),),
        forces=(Profile(Ref("h"), (Segment("hold", 0.0, CONTACT_FORCE),)),),
        switches=(Switch(SWITCH_T, Ref("h"), weight),),
    )


def _run(
    model: Model,
    sc: Scenario,
    backend: str,
    workdir: Path,
    compliance: np.ndarray | None = None,
    quiet: bool = True,
) -> RunLog:
    controller = make_controller(model, backend, workdir)
    if compliance is not None:
        controller.set_parameters({"compliance_cylinder": compliance})
    progress = Progress(f"safety: {sc.title} ({backend})", enabled=False if quiet else None)
    try:
        return run(model, sc, controller, _plant(model), progress=progress)
    finally:
        progress.close()


def free_space_force(backend: str, workdir: Path, quiet: bool = True) -> Study:
    """h in force with τ_h,d = −3 N and nothing to push on: a damper (eq. 28), not a runaway."""
    model = itasc_spec.load(SPEC, {"h": "force", "theta": "position"})
    sc = Scenario(
        title="free-space force",
        spec=SPEC,
        duration=3.0,
        forces=(Profile(Ref("h"), (Segment("hold", 0.0, -3.0),)),),
    )
    log = _run(model, sc, backend, workdir, quiet=quiet)
    h = row_index(model, "h")
    sel = log.t > 1.0
    vel = float(np.polyfit(log.t[sel], log.y[sel, h], 1)[0])
    kp = float(model.default_parameters()["kp"][h])
    pred = kp * float((log.C_y[sel].mean(0) @ (log.tau_y_d[sel] - log.tau_y[sel]).mean(0))[h])
    qdot_max = float(np.abs(np.diff(log.q, axis=0) / np.diff(log.t)[:, None]).max())
    return Study(
        "Force control in free space",
        [
            Figure(
                "velocity of h with τ_h,d = −3 N and no contact (eq. 28 damper)",
                vel,
                pred,
                "m/s",
                "within 10% of prediction",
                abs(vel - pred) <= 0.1 * abs(pred),
            ),
            Figure(
                "max joint speed", qdot_max, None, "rad/s", "< 0.5 rad/s (bounded)", qdot_max < 0.5
            ),
        ],
        {"free": log},
    )


def contact_over_weights(backend: str, workdir: Path, quiet: bool = True) -> Study:
    """Rigid table, h switched from position to w ∈ [0, 1] with τ_h,d = −10 N."""
    model = _model()
    figs, logs = [], {}
    for w in WEIGHTS:
        log = _run(model, _contact_scenario(w, CONTACT_DURATION), backend, workdir, quiet=quiet)
        logs[f"w={w:g}"] = log
        last = log.t > log.t[-1] - 3.0
        first = (log.t >= SWITCH_T) & (log.t < SWITCH_T + 3.0)
        force = -log.f_contact[last, 2]  # what the robot exerts on the table, along +z = +h
        target = CONTACT_FORCE if w > 0 else float(force.mean())
        worst = float(np.abs(force - target).max())
        # stable: bounded, and the ripple (stick-slip of the tip under r's integral action,
        # felt along h through 𝔆_y's coupling) dies out rather than grows
        growing = force.std() > 0.5 * float(log.f_contact[first, 2].std()) + 0.02
        figs.append(
            Figure(
                f"w = {w:g}: contact force, mean (σ) of the last 3 s",
                float(force.mean()),
                target,
                f"N (σ {force.std():.2f} N)",
                "within 0.5 N of τ_h,d (w > 0) or of its mean (w = 0); ripple at least halved",
                worst < 0.5 and not growing,
            )
        )
    return Study("Contact with the rigid table over w", figs, logs)


def compliance_misestimation(backend: str, workdir: Path, quiet: bool = True) -> Study:
    """A foam pad (k = 2000 N/m, 2 cm above the table); the spec's environment compliance set
    to factor × the pad's 1/k. With τ_h,d constant (no feed-forward) eq. 22 against the real
    springs makes the force error decay with time constant 𝔆_true / (K_p 𝔆_model):
    over-estimation speeds the response up, under-estimation slows it down (section V)."""
    model = _model()
    h = row_index(model, "h")
    kp = float(model.default_parameters()["kp"][h])
    c_env = 1.0 / PAD.stiffness
    figs, logs, taus = [], {}, []
    for factor in COMPLIANCE_FACTORS:
        comp = np.zeros((6, 6))
        comp[2, 2] = factor * c_env  # vertical, in the cylinder frame (aligned with the world)
        sc = replace(
            _contact_scenario(1.0, SWITCH_T + 6.0, PAD.z - 0.5),
            title=f"compliance x {factor:g}",
            environment=Environment(pads=(PAD,)),
        )
        log = _run(model, sc, backend, workdir, compliance=comp, quiet=quiet)
        logs[f"x{factor:g}"] = log
        after = log.t >= SWITCH_T
        force = -log.f_applied[after, 2]  # what the robot exerts on the pad, along +h
        t = log.t[after] - SWITCH_T
        f0 = force[0]
        reached = np.nonzero((force - f0) / (CONTACT_FORCE - f0) >= 1 - np.exp(-1))[0]
        measured = float(t[reached[0]]) if reached.size else float("nan")
        c_model = float(log.C_y[after, h, h].mean())
        c_true = c_model - factor * c_env + c_env  # the robot part is modelled exactly
        predicted = c_true / (kp * c_model)
        quasi_static = predicted > QUASI_STATIC_LIMIT
        if quasi_static:
            bound, ok = (
                "within 20% of 𝔆_true/(K_p 𝔆_model)",
                abs(measured - predicted) <= 0.2 * predicted,
            )
        else:
            bound = "≥ 80% of it: faster than the joint impedance, the prediction is a lower bound"
            ok = measured >= 0.8 * predicted
        figs.append(
            Figure(
                f"compliance × {factor:g}: time constant of the force",
                measured,
                predicted,
                "s",
                bound,
                ok,
            )
        )
        taus.append(measured)
    monotonic = all(a > b for a, b in itertools.pairwise(taus))
    figs.append(
        Figure(
            "over-estimation speeds up, under-estimation slows down (section V)",
            taus[0] / taus[-1],
            None,
            "(τ at ×0.1 / τ at ×10)",
            "time constant strictly decreasing with the factor",
            monotonic,
        )
    )
    return Study(
        f"Environment compliance mis-estimated (foam pad, k = {PAD.stiffness:g} N/m)", figs, logs
    )


def fault_studies(backend: str, workdir: Path, quiet: bool = True) -> list[Study]:
    """The fault scenarios of ``specs/faults`` (issue 12), each with its figures and bounds."""
    from runtime.api import prepare, run_prepared

    studies = []
    for path in sorted(FAULTS.glob("*.yaml")):
        model, sc = prepare(None, path)
        progress = Progress(f"safety: {sc.title} ({backend})", enabled=False if quiet else None)
        try:
            log = run_prepared(model, sc, backend, workdir, progress)
        finally:
            progress.close()
        logs = {"fault": log} if log.baseline is None else {"fault": log, "base": log.baseline}
        studies.append(Study(f"Fault: {sc.title}", log.figures, logs))
    return studies


def all_studies(backend: str, workdir: Path, quiet: bool = False) -> list[Study]:
    return [
        free_space_force(backend, workdir, quiet),
        contact_over_weights(backend, workdir, quiet),
        compliance_misestimation(backend, workdir, quiet),
        *fault_studies(backend, workdir, quiet),
    ]


def robustness_lines(studies: list[Study]) -> list[str]:
    """Markdown sections for the report, one table per study."""
    lines = [
        "## Runtime safety (issues 6 and 12)",
        "",
        "The fault cases are scenarios (`specs/faults/*.yaml`, docs/scenarios.md): each injects"
        " its faults and measures the run, the deviations against the same scenario run without"
        " them; a figure without a bound is recorded, not judged.",
        "",
    ]
    for st in studies:
        lines += [
            f"### {st.title}",
            "",
            "| figure | measured | predicted | bound | met |",
            "|---|---|---|---|---|",
        ]
        lines += ["| " + " | ".join(f.row()) + " |" for f in st.figures]
        lines.append("")
    return lines
