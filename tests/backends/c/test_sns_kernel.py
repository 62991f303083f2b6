"""The limit handling (model/limits.py + model/sns.py) as a generated C kernel: the same bits as
the CasADi Function, absurd inputs included (what phase 2 of issue 11 wires into the step)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c.kernel import generate_kernel
from itasc_spec.model.limits import joint_limits, joint_velocity_bounds
from itasc_spec.model.sns import null_space_joints, sns_joint_velocity
from tests.conftest import CYLINDER_SPEC


def limits_function() -> ca.Function:
    model = itasc_spec.load(CYLINDER_SPEC)
    m, n = model.m, model.n
    a0 = np.asarray(model.step_function()(**model.default_inputs())["A"])
    limits = joint_limits(model.spec.robot, 0.01, 30.0)
    a, y = ca.SX.sym("A", m, n), ca.SX.sym("ydot", m)
    wq, wy, lam = ca.SX.sym("wq", n), ca.SX.sym("wy", m), ca.SX.sym("damping")
    q, prev, period = ca.SX.sym("q_cmd", n), ca.SX.sym("prev", n), ca.SX.sym("period")
    lb, ub = joint_velocity_bounds(limits, q, prev, period)
    res = sns_joint_velocity(a, y, wq, wy, lam, lb, ub, null_space_joints(a0))
    return ca.Function(
        "limited",
        [a, y, wq, wy, lam, q, prev, period],
        [res.qdot, res.scale, res.saturation, lb, ub],
        {"cse": True},
    )


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler")
def test_c_kernel_matches_the_casadi_function_bit_for_bit(tmp_path: Path) -> None:
    f = limits_function()
    kernel = generate_kernel(f, "lim")
    src = tmp_path / "lim.c"
    src.write_text("#include <math.h>\n" + kernel.source)
    lib_path = tmp_path / "lim.so"
    subprocess.run(
        ["cc", "-O2", "-std=c99", "-shared", "-fPIC", "-o", str(lib_path), str(src), "-lm"],
        check=True,
    )
    lib = ctypes.CDLL(str(lib_path))
    fn = getattr(lib, kernel.function)
    rng = np.random.default_rng(8)
    m, n = f.size1_in(1), f.size1_in(2)
    a0 = rng.normal(size=(m, n))
    for k in range(1500):
        a = a0 + 0.1 * rng.normal(size=(m, n))
        ydot = rng.normal(size=m) * 10 ** rng.uniform(-3, 3)
        q = rng.uniform(-3.2, 3.2, n)
        prev = rng.uniform(-2, 2, n)
        period = float(rng.choice([1e-3, 2e-3]))
        if k % 7 == 0:
            ydot[rng.integers(m)] = rng.choice([np.nan, np.inf, 1e300])
        if k % 11 == 0:
            q[rng.integers(n)] = np.nan
        if k % 13 == 0:
            period = float(rng.choice([0.0, -1e-3, np.nan]))
        args = [a, ydot, rng.uniform(0.5, 2, n), rng.uniform(0.5, 2, m), rng.uniform(0, 0.05)]
        args += [q, prev, period]
        bufs = [np.ascontiguousarray(np.reshape(x, -1, order="F"), dtype=float) for x in args]
        outs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
        argv = (ctypes.c_void_p * len(bufs))(*[b.ctypes.data for b in bufs])
        resv = (ctypes.c_void_p * len(outs))(*[o.ctypes.data for o in outs])
        iw = (ctypes.c_int * max(kernel.sz_iw, 1))()
        w = np.zeros(max(kernel.sz_w, 1))
        assert fn(argv, resv, iw, w.ctypes.data_as(ctypes.c_void_p)) == 0
        want = [np.asarray(v).ravel() for v in f(*args)]
        for got, ref in zip(outs, want, strict=True):
            assert got.tobytes() == ref.tobytes(), k
        qdot, lb, ub = outs[0], outs[3], outs[4]
        if not np.all(np.isfinite(qdot)):  # eq. 8 not finite: passed on, for the step to hold
            assert k % 7 == 0 and outs[1][0] == 1.0 and not outs[2].any(), k
            continue
        assert np.all(qdot >= lb) and np.all(qdot <= ub)
