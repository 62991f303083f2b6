"""Real-time factor of the closed loop at 1 kHz, per backend, all measured in one run.

The closed loop is :func:`runtime.loop.run`: the MuJoCo LWR (eq. 12 inside MuJoCo), the
generated controller through ``runtime.backends.make_controller`` (casadi, c, and fmu when that
backend is available: one that raises NotImplementedError is reported as skipped), the set-points,
pushes and sensing of a Table I experiment, and the log. Real-time factor = simulated time / wall
time of ``run`` (its set-up and the log's assembly included, the controller's build not).

The machine may be shared and noisy: every (experiment, backend) is run ``--repeats`` times,
interleaved (the backends' order rotates from one round to the next), after one warm-up run each,
and the table shows medians, with the CPU time of the process as a cross-check.

    python benchmarks/sim_speed.py                      (all six experiments, 5 rounds)
    python benchmarks/sim_speed.py --experiments 2,6 --repeats 9 --pieces
"""

from __future__ import annotations

import argparse
import functools
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

import itasc_spec  # noqa: E402
from itasc_spec.backends.base import Controller, make_batch  # noqa: E402
from itasc_spec.model import Model  # noqa: E402
from runtime.backends import BACKENDS, make_controller  # noqa: E402
from runtime.loop import joint_damping, run  # noqa: E402
from runtime.plant import LwrPlant  # noqa: E402
from runtime.scenario import Scenario, load_scenario, scenario_path  # noqa: E402

BUILD_CACHE = ROOT / "generated" / "_build"
TARGET = 50.0  # the aim for the C backend [× real time]
REFERENCE = "c"  # ratios are relative to this backend


@dataclass
class Case:
    """One experiment with one backend: its controller, or why there is none."""

    number: int
    backend: str
    scenario: Scenario
    model: Model
    plant: LwrPlant
    controller: Controller | None
    problem: str = ""
    wall: list[float] = field(default_factory=list)
    cpu: list[float] = field(default_factory=list)
    mj: list[float] = field(default_factory=list)  # µs per mj_step, just before each run

    @property
    def steps(self) -> int:
        return round(self.scenario.duration / self.plant.dt)

    def once(self, scenario: Scenario | None = None) -> tuple[float, float]:
        assert self.controller is not None
        # switches of an earlier run changed w: every run starts from the spec's weights
        self.controller.set_parameters({"w": self.model.default_parameters()["w"]})
        w0, c0 = time.perf_counter(), time.process_time()
        run(self.model, scenario or self.scenario, self.controller, self.plant)
        return time.perf_counter() - w0, time.process_time() - c0

    def rtf(self, times: list[float]) -> float:
        return self.scenario.duration / statistics.median(times)


def _controller(model: Model, backend: str) -> tuple[Controller | None, str]:
    try:
        return make_controller(model, backend, BUILD_CACHE), ""
    except NotImplementedError as e:
        return None, f"skipped ({e})"
    except Exception as e:  # a backend that fails to build must not hide the others
        return None, f"failed: {type(e).__name__}: {e}"


def setup(numbers: Sequence[int], backends: Sequence[str], duration: float | None) -> list[Case]:
    cases = []
    for number in numbers:
        sc = load_scenario(scenario_path(number))
        if duration is not None:
            sc = sc.shortened(duration)
        model = itasc_spec.load(sc.spec, sc.modes)
        plant = LwrPlant.for_robot(model.spec.robot)
        for backend in backends:
            controller, problem = _controller(model, backend)
            cases.append(Case(number, backend, sc, model, plant, controller, problem))
    return cases


def mj_step_us(plant: LwrPlant, steps: int = 2000) -> float:
    """The machine's speed right now: µs per ``mj_step`` of the plant's model (arm holding
    itself, a private MjData), the best of three chunks."""
    import mujoco

    m = plant.model
    d = mujoco.MjData(m)
    d.qpos[: plant.n] = d.ctrl[: plant.n] = plant.q  # the servos hold the arm where it is
    mujoco.mj_forward(m, d)
    best = np.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(steps // 3):
            mujoco.mj_step(m, d)
        best = min(best, (time.perf_counter() - t0) / (steps // 3) * 1e6)
    return float(best)


def measure(cases: list[Case], backends: Sequence[str], repeats: int) -> None:
    live = [c for c in cases if c.controller is not None]
    for c in live:  # warm-up: caches, lazy imports, first-touch of the batch memory
        c.once(c.scenario.shortened(min(0.5, c.scenario.duration)))
    for r in range(repeats):
        order = list(backends[r % len(backends) :]) + list(backends[: r % len(backends)])
        for number in dict.fromkeys(c.number for c in live):
            for backend in order:
                for c in live:
                    if c.number == number and c.backend == backend:
                        c.mj.append(mj_step_us(c.plant))
                        wall, cpu = c.once()
                        c.wall.append(wall)
                        c.cpu.append(cpu)


def _cell(case: Case) -> str:
    if case.controller is None:
        return "—"
    us = 1e6 * statistics.median(case.wall) / case.steps
    return f"{case.rtf(case.wall):6.1f}× ({us:5.1f} µs)"


def table(cases: list[Case], backends: Sequence[str]) -> list[str]:
    by = {(c.number, c.backend): c for c in cases}
    numbers = list(dict.fromkeys(c.number for c in cases))
    others = [b for b in backends if b != REFERENCE and REFERENCE in backends]
    head = ["experiment", "sim. [s]", *backends, *(f"{b}/{REFERENCE}" for b in others)]
    rows = []
    for number in numbers:
        sc = by[(number, backends[0])].scenario
        cells = [f"exp. {number}", f"{sc.duration:g}"]
        cells += [_cell(by[(number, b)]) for b in backends]
        for b in others:
            a, ref = by[(number, b)], by[(number, REFERENCE)]
            ok = a.controller is not None and ref.controller is not None
            cells.append(f"{a.rtf(a.wall) / ref.rtf(ref.wall):.2f}" if ok else "—")
        rows.append(cells)
    # all experiments together: per round, total simulated time over total wall time
    total = ["all", f"{sum(by[(n, backends[0])].scenario.duration for n in numbers):g}"]
    overall: dict[str, float] = {}
    for b in backends:
        group = [by[(n, b)] for n in numbers]
        if any(c.controller is None for c in group):
            total.append("—")
            continue
        sim = sum(c.scenario.duration for c in group)
        rounds = [sum(c.wall[r] for c in group) for r in range(len(group[0].wall))]
        overall[b] = sim / statistics.median(rounds)
        steps = sum(c.steps for c in group)
        total.append(f"{overall[b]:6.1f}× ({1e6 * statistics.median(rounds) / steps:5.1f} µs)")
    for b in others:
        ok = b in overall and REFERENCE in overall
        total.append(f"{overall[b] / overall[REFERENCE]:.2f}" if ok else "—")
    rows.append(total)
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
    line = " | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))
    out = [line, "-+-".join("-" * w for w in widths)]
    out += [" | ".join(str(x).ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    return out


def in_mj_steps(cases: list[Case], backends: Sequence[str]) -> list[str]:
    """The loop's cost per step in units of MuJoCo's own step measured just before each run:
    a figure that a busy (shared, throttled) machine changes much less than the time."""
    by = {(c.number, c.backend): c for c in cases}
    numbers = list(dict.fromkeys(c.number for c in cases))
    mj_all = [x for c in cases for x in c.mj]
    if not mj_all:
        return []
    quiet = min(mj_all)
    head = ["experiment", *(f"{b}: step / mj_step" for b in backends)]
    head += [f"{b}: × at mj_step {quiet:.1f} µs" for b in backends]
    rows = []
    for number in numbers:
        ratios, rtfs = [], []
        for b in backends:
            c = by[(number, b)]
            if c.controller is None:
                ratios.append("—")
                rtfs.append("—")
                continue
            per = [1e6 * w / c.steps / mj for w, mj in zip(c.wall, c.mj, strict=True)]
            ratio = statistics.median(per)
            ratios.append(f"{ratio:.2f}")
            rtfs.append(f"{1e3 / (ratio * quiet):.0f}×")
        rows.append([f"exp. {number}", *ratios, *rtfs])
    widths = [max(len(str(x)) for x in col) for col in zip(head, *rows, strict=True)]
    out = [" | ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))]
    out.append("-+-".join("-" * w for w in widths))
    out += [" | ".join(str(x).ljust(w) for x, w in zip(r, widths, strict=True)) for r in rows]
    out.append(
        f"(mj_step during the runs: median {statistics.median(mj_all):.1f} µs, "
        f"fastest {quiet:.1f} µs; the last columns are the step ratio at the fastest)"
    )
    return out


def cpu_check(cases: list[Case], backends: Sequence[str]) -> list[str]:
    """Median CPU time of the process per step, and the spread of the wall times."""
    out = []
    for b in backends:
        group = [c for c in cases if c.backend == b and c.controller is not None]
        if not group:
            continue
        cells = []
        for c in group:
            spread = (max(c.wall) - min(c.wall)) / statistics.median(c.wall)
            cpu_us = 1e6 * statistics.median(c.cpu) / c.steps
            cells.append(f"exp. {c.number}: {cpu_us:.1f} µs cpu, spread {100 * spread:.0f} %")
        out.append(f"  {b}: " + "; ".join(cells))
    return out


def _time(fn: Callable[[], Any], n: int = 20000, rounds: int = 7) -> float:
    """Median over rounds of the mean time [µs] of one call."""
    per = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        per.append((time.perf_counter() - t0) / n * 1e6)
    return statistics.median(per)


def pieces(case: Case) -> list[str]:
    """The loop's pieces one at a time, at the experiment's initial state."""
    import mujoco

    model, plant = case.model, case.plant
    q0 = np.array(model.spec.robot.nominal_q)
    params = model.default_parameters()
    stiffness = np.asarray(params["joint_stiffness"], dtype=float)
    damping = joint_damping(plant, q0, stiffness)
    out = []

    def reset() -> None:
        plant.reset(q0)
        plant.set_joint_impedance(stiffness, damping)

    reset()
    m, d = plant.model, plant.data
    q_cmd, buf = q0.copy(), np.zeros(plant.n)
    rows: list[tuple[str, Callable[[], Any], int]] = [
        ("mj_step (MuJoCo alone)", lambda: mujoco.mj_step(m, d), 2000),
        ("LwrPlant.advance (eq. 12 in MuJoCo + sensing)", lambda: plant.advance(q_cmd), 2000),
        (
            "LwrPlant.step (checked, gains given)",
            lambda: plant.step(q_cmd, stiffness, damping),
            2000,
        ),
        ("LwrPlant.tool_pose() (forward kinematics)", plant.tool_pose, 20000),
        ("LwrPlant.tau_ext_estimated(out=)", lambda: plant.tau_ext_estimated(out=buf), 20000),
    ]
    for name, fn, n in rows:
        reset()
        out.append(f"  {name:52s} {_time(fn, n):6.2f} µs")
    y0 = model.default_inputs(q0)["y_d"]
    zeros_n, zeros_m = np.zeros(model.n), np.zeros(model.m)
    for backend in ("c", "casadi"):
        ctrl, _ = _controller(model, backend)
        if ctrl is None:
            continue
        ctrl.reset(q0)

        def call(c: Controller = ctrl) -> None:
            c.step(q0, zeros_n, y0, zeros_m, zeros_m, zeros_m)

        out.append(f"  {backend + ' Controller.step (dict of copies)':52s} {_time(call):6.2f} µs")
        batch = make_batch(ctrl, 1, model.n, model.m)
        batch.inputs["q"][0], batch.inputs["y_d"][0] = q0, y0
        us = _time(functools.partial(batch.step, 0))
        out.append(f"  {backend + ' batch step (in place)':52s} {us:6.2f} µs")
    reset()
    return out


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--experiments", default="1,2,3,4,5,6", help="comma-separated, 1-6")
    ap.add_argument("--backends", default=",".join(BACKENDS), help="comma-separated")
    ap.add_argument("--repeats", type=int, default=5, help="interleaved rounds (median)")
    ap.add_argument("--duration", type=float, help="cut every experiment at this time [s]")
    ap.add_argument("--pieces", action="store_true", help="also time the loop's pieces")
    args = ap.parse_args(argv)
    numbers = [int(x) for x in args.experiments.split(",")]
    backends = [b.strip() for b in args.backends.split(",") if b.strip()]
    for b in backends:
        if b not in BACKENDS:
            ap.error(f"unknown backend {b!r}; valid: {', '.join(BACKENDS)}")

    import mujoco

    load0 = os.getloadavg()[0]
    print(
        f"closed loop at 1 kHz: {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}, MuJoCo {mujoco.__version__}"
    )
    cases = setup(numbers, backends, args.duration)
    for c in cases:
        if c.controller is None and c.number == numbers[0]:
            print(f"{c.backend}: {c.problem}")
    start = time.perf_counter()
    measure(cases, backends, max(1, args.repeats))
    print(
        f"real-time factor = simulated / wall time of runtime.loop.run, median of {args.repeats} "
        f"interleaved rounds ({time.perf_counter() - start:.0f} s, load average "
        f"{load0:.2f} -> {os.getloadavg()[0]:.2f}); in brackets the wall time per 1 ms step"
    )
    print()
    for line in table(cases, backends):
        print(line)
    print()
    print("the same in units of MuJoCo's own step (mj_step alone, timed before each run):")
    for line in in_mj_steps(cases, backends):
        print(line)
    print()
    print("cross-check (median CPU time of this process per step; wall-time spread max-min):")
    for line in cpu_check(cases, backends):
        print(line)
    ref = [c for c in cases if c.backend == REFERENCE and c.controller is not None]
    if ref:
        worst = min(ref, key=lambda c: c.rtf(c.wall))
        sim = sum(c.scenario.duration for c in ref)
        rounds = [sum(c.wall[r] for c in ref) for r in range(len(ref[0].wall))]
        overall = sim / statistics.median(rounds)
        print(
            f"\naim ≥ {TARGET:g}× with the {REFERENCE} backend: all experiments "
            f"{overall:.2f}× ({'met' if overall >= TARGET else 'NOT met'}), slowest "
            f"exp. {worst.number} {worst.rtf(worst.wall):.2f}× "
            f"({'met' if worst.rtf(worst.wall) >= TARGET else 'NOT met'})"
        )
    if args.pieces:
        print(f"\npieces, one at a time (exp. {numbers[0]}, initial state):")
        for line in pieces(cases[0]):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
