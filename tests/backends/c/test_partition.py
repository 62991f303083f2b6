"""The kernel cut into pieces (itasc_spec/backends/c/partition.py) computes what the whole does.

The reference is the uncut CasADi Function itself: the pieces, evaluated one after the other
through the link vector, must give its outputs bit for bit, at random states of both specs.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CConfig, render
from itasc_spec.backends.c.kernel import dense, generate_kernel
from itasc_spec.backends.c.partition import Partition, PartitionError, partition
from itasc_spec.manifest import manifest
from tests.conftest import CYLINDER_SPEC, TWO_TASK_SPEC, random_state, ref_problem


@pytest.fixture(scope="module", params=[CYLINDER_SPEC, TWO_TASK_SPEC], ids=["cylinder", "two"])
def kernel_and_states(request: pytest.FixtureRequest) -> tuple[ca.Function, list[list[np.ndarray]]]:
    model = itasc_spec.load(request.param)
    f = dense(model.step_function())
    problem, rng = ref_problem(model), np.random.default_rng(7)
    states = []
    for _ in range(40):
        inputs = random_state(model, problem, rng)
        states.append([np.asarray(inputs[f.name_in(i)], float) for i in range(f.n_in())])
    return f, states


def _run(split: Partition, args: list[np.ndarray]) -> list[np.ndarray]:
    link = np.full(split.n_link, np.nan)  # a piece reading a slot not yet written gives NaN
    for piece in split.pieces[:-1]:
        segment = np.asarray(piece.function(*args, link)).ravel()
        assert segment.shape == (piece.size,)
        link[piece.offset : piece.offset + piece.size] = segment
    return [np.asarray(v) for v in split.pieces[-1].function.call([*args, link])]


@pytest.mark.parametrize("size", [1000, 300])
def test_pieces_compute_the_whole_bit_for_bit(
    kernel_and_states: tuple[ca.Function, list[list[np.ndarray]]], size: int
) -> None:
    f, states = kernel_and_states
    split = partition(f, size)
    assert len(split.pieces) == round(f.n_instructions() / size)
    for args in states:
        whole = [np.asarray(v) for v in f.call(args)]
        cut = _run(split, args)
        for name, a, b in zip(f.name_out(), whole, cut, strict=True):
            assert a.shape == b.shape and np.array_equal(a, b, equal_nan=True), name


def test_link_segments_tile_the_link(
    kernel_and_states: tuple[ca.Function, list[list[np.ndarray]]],
) -> None:
    f, _ = kernel_and_states
    split = partition(f, 1000)
    offset = 0
    for piece in split.pieces[:-1]:
        assert piece.offset == offset and piece.size > 0
        offset += piece.size
    assert offset == split.n_link and split.pieces[-1].size == 0
    assert split.pieces[-1].function.name_out() == f.name_out()
    # only computed values cross a cut: inputs and constants are re-read where they are used
    assert split.n_link < f.n_instructions() // 10


def test_one_piece_is_the_function_itself(
    kernel_and_states: tuple[ca.Function, list[list[np.ndarray]]],
) -> None:
    f, states = kernel_and_states
    split = partition(f, 0)
    assert len(split.pieces) == 1 and split.n_link == 0
    assert split.pieces[0].function.n_instructions() == f.n_instructions()
    np.testing.assert_array_equal(_run(split, states[0])[0], np.asarray(f.call(states[0])[0]))


def test_free_variables_are_refused() -> None:
    x, p = ca.SX.sym("x"), ca.SX.sym("p")
    f = ca.Function("f", [x], [x * p], {"allow_free": True})
    with pytest.raises(PartitionError, match="free variables"):
        partition(f, 1)


def test_generated_source_selects_units_with_the_part_macro() -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    config = CConfig(piece_size=1000)
    sources = render(
        model.step_function(), manifest(model), config, startup=model.startup_function()
    )
    kernel, text = sources.kernel, sources.files["cylinder_lwr.c"]
    parts = round(model.step_function().n_instructions() / 1000)  # pieces of about 1000
    assert kernel.parts == parts > 1 and kernel.part_macro == "CYLINDER_LWR_PART"
    for k in range(kernel.parts):
        assert text.count(f"#if !defined(CYLINDER_LWR_PART) || CYLINDER_LWR_PART == {k}\n") == (
            1 if k else 4  # piece 0, the dispatcher, the start-up kernel, the capsule: unit 0
        )
    assert f"#define CYLINDER_LWR_NPARTS {parts}" in sources.files["cylinder_lwr.h"]
    assert kernel.sz_w >= kernel.n_link > 0
    one = generate_kernel(model.step_function(), "cylinder_lwr", 0)
    assert one.parts == 1 and "CYLINDER_LWR_PART" not in one.source
