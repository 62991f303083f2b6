"""The travel bound of a force output (issue 12 item 7): eq. 25's force branch kept within
|y − y_d| <= d, against the NumPy reference, bit for bit the unbounded law where it does not act,
and in a loop on a perfect robot: the output stops at the edge and the status says so."""

from __future__ import annotations

import numpy as np

import itasc_spec
from itasc_spec.backends.casadi.controller import CasadiController
from itasc_spec.model.status import Status
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, SPECS, evaluate, random_state, ref_problem

SEARCH_SPEC = SPECS / "cylinder_lwr_search.yaml"
TRAVEL = 0.05  # [m] on h in that spec
H = 0  # the row of h


def test_the_bounded_law_matches_the_reference_on_both_sides_of_the_band() -> None:
    # eq. 8 as the reference solves it: without the joint limits (issue 11, tested on their own)
    model = itasc_spec.load(SEARCH_SPEC, {"h": "force"}, limits=False)
    problem = ref_problem(model)
    assert [o.travel for o in problem.outputs] == [TRAVEL, None, None, None, None, None]
    rng = np.random.default_rng(12)
    iters = model.spec.solver.closure_iterations
    cut_steps = free_steps = 0
    worst = 0.0
    for _ in range(80):
        inputs = random_state(model, problem, rng)
        y = evaluate(model, inputs)["y"].ravel()
        # y_d anywhere from deep inside the band to beyond it, on either side
        inputs["y_d"] = y + rng.uniform(-2.0, 2.0, model.m) * TRAVEL
        got = evaluate(model, inputs)
        want = ref.reference_step(problem, inputs, closure_iterations=iters)
        for name in ("ydot_d", "ydot_cut", "qdot_d"):
            g = got[name].ravel()
            scale = max(1.0, float(np.abs(want[name]).max()))
            worst = max(worst, float(np.abs(g - want[name]).max()) / scale)
        cut = float(got["ydot_cut"].ravel()[H])
        cut_steps += cut != 0.0
        free_steps += cut == 0.0
        assert np.all(got["ydot_cut"].ravel()[1:] == 0.0)  # no bound, no cut
    assert worst <= 1e-9, worst
    assert cut_steps >= 10 and free_steps >= 10, (cut_steps, free_steps)


def test_where_the_bound_does_not_act_every_output_is_the_unbounded_ones_bit_for_bit() -> None:
    bounded = itasc_spec.load(SEARCH_SPEC, {"h": "force"})
    plain = itasc_spec.load(CYLINDER_SPEC, {"h": "force"})
    problem = ref_problem(plain)
    rng = np.random.default_rng(3)
    compared = 0
    for _ in range(40):
        inputs = random_state(plain, problem, rng)
        inputs["y_d"] = evaluate(plain, inputs)["y"].ravel()  # y_d = y: the middle of the band
        inputs["tau_y_d_dot"] = np.zeros(plain.m)
        got, want = evaluate(bounded, inputs), evaluate(plain, inputs)
        if got["ydot_cut"].ravel()[H] != 0.0:
            continue  # a force branch faster than K_p·d: the bound acts even in the middle
        compared += 1
        for name, value in want.items():
            assert np.array_equal(got[name], value), name
    assert compared >= 20, compared


def test_a_force_output_that_finds_nothing_stops_at_its_travel_and_says_so() -> None:
    """h in force, τ_h,d = −10 N, nothing to push on, a perfect robot that follows q_cmd: h
    moves at the damper speed of eq. 28, slows within |ẏ|/K_p of the edge y_d − d and stops
    there (never beyond), and every step from the slowing on has CONTACT_LOST; set back to a
    reachable force set-point (here τ_h,d = τ_h: no force error) it is a taken step again."""
    model = itasc_spec.load(SEARCH_SPEC, {"h": "force"})
    c = CasadiController.of(model)
    q = np.array(model.spec.robot.nominal_q)
    y_d = c.reset(q)["y"].copy()
    tau_d = np.zeros(model.m)
    tau_d[H] = -10.0
    h, flags = [], []
    for _ in range(6000):
        out = c.step(q, np.zeros(model.n), y_d, None, tau_d)
        status = Status(int(out["status"]))
        assert not status & ~(Status.CONTACT_LOST | Status.SINGULAR_JF), status
        q = out["q_cmd_next"]
        h.append(float(out["y"][H]))
        flags.append(bool(status & Status.CONTACT_LOST))
    h_arr, lost = np.array(h) - y_d[H], np.array(flags)
    assert h_arr.min() >= -TRAVEL - 1e-9  # never past the edge
    assert abs(h_arr[-1] + TRAVEL) < 1e-4  # at the edge, to 0.1 mm
    assert lost[-1] and not lost[0]
    first = int(np.argmax(lost))
    assert lost[first:].all()  # once slowing by the bound, it says so until it stops
    speed = -np.diff(h_arr[:first]).mean() / float(model.default_parameters()["period"])
    assert h_arr[first] < -TRAVEL + 1.5 * speed / 5.0  # it slowed within ~|ẏ|/K_p of the edge
    # no force error left (τ_h,d = τ_h): no force motion to cut, the step is plain again
    out = c.step(q, np.zeros(model.n), y_d, None, np.zeros(model.m))
    assert not Status(int(out["status"])) & Status.CONTACT_LOST
