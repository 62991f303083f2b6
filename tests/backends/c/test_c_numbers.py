"""The generated C controller's numbers: the CasADi step Function's, at random states."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from itasc_spec.backends.c import Status
from tests.backends.c.conftest import Built, casadi_eval, rel_error, states

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)


# --- numbers: C vs CasADi ------------------------------------------------------------------------


def test_matches_casadi_at_random_states(built: Built) -> None:
    worst: dict[str, float] = {}
    for inputs in states(built.key):
        got = built.lib(**inputs)
        want = casadi_eval(built.model, inputs)
        assert set(got) == set(want)
        for name, value in want.items():
            assert got[name].shape == value.shape, name
            worst[name] = max(worst.get(name, 0.0), rel_error(got[name], value))
    assert max(worst.values()) <= 1e-12, worst


def test_missing_inputs_are_zero_as_in_casadi(built: Built) -> None:
    inputs = built.model.default_inputs()
    partial = {k: v for k, v in inputs.items() if k not in ("tau_ext", "y_d_dot")}
    got, want = built.lib(**partial), casadi_eval(built.model, partial)
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value)
    with pytest.raises(KeyError, match="inputs: q, q_cmd"):
        built.lib(qq=inputs["q"])
    with pytest.raises(ValueError, match="shape"):
        built.lib(q=np.zeros(3))


def test_default_params_and_init(built: Built) -> None:
    model = built.model
    got = built.lib.default_params()
    for name, value in model.default_parameters().items():
        np.testing.assert_array_equal(got[name], np.asarray(value).reshape(got[name].shape))
    q0 = np.array(model.spec.robot.nominal_q)
    c = built.lib.controller()
    assert c.status == Status.OK
    np.testing.assert_array_equal(c.q_cmd, q0)
    np.testing.assert_allclose(c.chi_f, model.closed_chi(q0), rtol=0, atol=1e-12)
