"""The generated C controller against the CasADi step Function, its embedded rules, its status
codes and its state; and the same run under AddressSanitizer + UBSan in a C driver."""

from __future__ import annotations

import ctypes
import functools
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CConfig, CLibrary, Status, emit_and_build, load, render
from itasc_spec.backends.c.build import BuildResult, build_executable
from itasc_spec.backends.c.config import HOLDS
from itasc_spec.manifest import manifest
from itasc_spec.model import Model
from tests.c_support import SANITIZE_FLAGS, axis_model, sanitizer_env
from tests.conftest import CYLINDER_SPEC, ROOT, TWO_TASK_SPEC, random_state, ref_problem

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

SPECS = {"cylinder": CYLINDER_SPEC, "two_task": TWO_TASK_SPEC}
N_STATES = 1000  # random states compared with the CasADi Function, per spec
N_STEPS = 300  # closed-loop steps per controller
NONFINITE_STEPS = {40: ("q", 3, np.nan), 41: ("tau_ext", 0, np.inf), 42: ("y_d", 1, -np.inf)}
NONFINITE_STEPS |= {43: ("tau_y_d_dot", -1, np.nan), 44: ("q", 0, np.inf)}
ISSUE_FLAGS = [  # issue 3, verbatim
    "-std=c99",
    "-O2",
    "-Wall",
    "-Wextra",
    "-Wpedantic",
    "-Wshadow",
    "-Wconversion",
    "-Wmissing-prototypes",
    "-Werror",
]
PARAM_NAMES = ("w", "kp", "conflict_weights", "joint_stiffness", "joint_weights")
PARAM_NAMES += ("damping", "period")


@dataclass
class Built:
    key: str
    model: Model
    folder: Path
    lib: CLibrary
    result: BuildResult


def _build(model: Model, folder: Path, key: str) -> Built:
    files, result = emit_and_build(model, folder)
    assert result is not None
    assert {p.name for p in files} >= {f"{model.spec.name}.c", f"{model.spec.name}.h"}
    return Built(key, model, folder, load(folder), result)


@pytest.fixture(scope="module")
def built_all(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Built]:
    root = tmp_path_factory.mktemp("c_backend")
    out = {k: _build(itasc_spec.load(p), root / k, k) for k, p in SPECS.items()}
    out["axis"] = _build(axis_model(root), root / "axis", "axis")
    return out


@pytest.fixture(params=list(SPECS))
def built(request: pytest.FixtureRequest, built_all: dict[str, Built]) -> Built:
    return built_all[request.param]


@functools.cache
def states(key: str) -> list[dict[str, np.ndarray]]:
    model = itasc_spec.load(SPECS[key])
    problem = ref_problem(model)
    rng = np.random.default_rng(31 + len(key))
    return [random_state(model, problem, rng) for _ in range(N_STATES)]


def casadi_eval(model: Model, inputs: dict[str, Any]) -> dict[str, np.ndarray]:
    return {k: np.asarray(v) for k, v in model.step_function()(**inputs).items()}


def rel_error(got: np.ndarray, want: np.ndarray) -> float:
    scale = max(1.0, float(np.abs(want).max()))
    return float(np.abs(np.asarray(got).reshape(want.shape) - want).max()) / scale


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


# --- state: closed-loop runs of two interleaved controllers ---------------------------------------


class CasadiLoop:
    """The capsule's semantics in Python around the CasADi Function: state q_cmd and chi_f,
    a step held (state unchanged) on non-finite inputs or results or a non-converged closure."""

    def __init__(self, model: Model, params: dict[str, np.ndarray], q0: np.ndarray) -> None:
        self.model, self.params = model, params
        self.q_cmd, self.chi = q0.copy(), model.closed_chi(q0)

    def step(self, inputs: dict[str, np.ndarray]) -> dict[str, np.ndarray] | None:
        """The outputs of a step that is taken, None for a held one."""
        if not all(np.all(np.isfinite(v)) for v in inputs.values()):
            return None
        out = casadi_eval(
            self.model, {**inputs, **self.params, "q_cmd": self.q_cmd, "chi_f_guess": self.chi}
        )
        vectors = (out["q_cmd_next"], out["qdot_d"], out["ydot_d"], out["chi_f"])
        if not all(np.all(np.isfinite(v)) for v in vectors):
            return None
        if not np.all(out["closure_residual"] <= 1e-6):
            return None
        self.q_cmd, self.chi = out["q_cmd_next"].ravel(), out["chi_f"].ravel()
        return out


@dataclass
class Trajectory:
    params: dict[str, np.ndarray]  # of controller 1; controller 2 runs on the defaults
    q0: np.ndarray
    inputs: list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    outputs: list[tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    init_status: tuple[int, int]


def random_params(model: Model, rng: np.random.Generator) -> dict[str, np.ndarray]:
    state = random_state(model, ref_problem(model), rng)
    names = [*PARAM_NAMES, *(f"compliance_{o.name}" for o in model.spec.objects)]
    return {k: state[k] for k in names}


def closed_loop(b: Built, seed: int = 7) -> Trajectory:
    """Two controllers of one library stepped alternately on two simulated robots that track
    q_cmd with a small error; every step compared with its own CasADi loop."""
    model, lib = b.model, b.lib
    rng = np.random.default_rng(seed)
    q0 = np.array(model.spec.robot.nominal_q)
    params = [random_params(model, rng), model.default_parameters()]
    c = [lib.controller(), lib.controller()]
    init = (int(c[0].init(q0, params[0])), int(c[1].init(q0)))
    loops = [CasadiLoop(model, p, q0) for p in params]
    y0 = casadi_eval(model, model.default_inputs(q0))["y"].ravel()
    q = [q0.copy(), q0.copy()]
    traj = Trajectory(params[0], q0, [], [], init)
    n, m = model.n, model.m
    for k in range(N_STEPS):
        pair_in, pair_out = [], []
        for i in range(2):
            t = 1e-3 * k
            phase = 0.3 * i
            inputs = {
                "q": q[i] + rng.normal(0, 1e-4, n),
                "tau_ext": rng.uniform(-3, 3, n),
                "y_d": y0 + 0.02 * np.sin(2 * np.pi * (t + phase) + np.arange(m)),
                "y_d_dot": 0.02 * 2 * np.pi * np.cos(2 * np.pi * (t + phase) + np.arange(m)),
                "tau_y_d": rng.uniform(-5, 5, m),
                "tau_y_d_dot": rng.uniform(-1, 1, m),
            }
            if i == 0 and k in NONFINITE_STEPS:
                name, j, value = NONFINITE_STEPS[k]
                inputs[name][j] = value
            held_q = c[i].q_cmd
            out = c[i].step(**inputs)
            want = loops[i].step(inputs)
            status = Status(int(out["status"]))
            if want is None:
                assert status & HOLDS, (k, i, status)
                np.testing.assert_array_equal(out["q_cmd_next"], held_q)
                assert not np.any(out["qdot_d"]) and not np.any(out["ydot_d"])
            else:
                assert not status & HOLDS, (k, i, status)
                for name, value in want.items():
                    assert rel_error(out[name], value) <= 1e-12, (k, i, name)
                q[i] = out["q_cmd_next"].copy()
            if i == 0 and k in NONFINITE_STEPS:
                assert status == Status.NONFINITE_INPUT
            np.testing.assert_array_equal(c[i].q_cmd, loops[i].q_cmd)
            np.testing.assert_array_equal(c[i].chi_f, loops[i].chi)
            pair_in.append(inputs)
            pair_out.append(out)
        traj.inputs.append((pair_in[0], pair_in[1]))
        traj.outputs.append((pair_out[0], pair_out[1]))
    return traj


@functools.cache
def _trajectory_cache() -> dict[str, Trajectory]:
    return {}


def trajectory(b: Built) -> Trajectory:
    cache = _trajectory_cache()
    if b.key not in cache:
        cache[b.key] = closed_loop(b)
    return cache[b.key]


def test_closed_loop_state_and_nonfinite_inputs(built: Built) -> None:
    traj = trajectory(built)
    assert traj.init_status == (0, 0)
    statuses = [int(o[0]["status"]) for o in traj.outputs]
    assert [k for k, s in enumerate(statuses) if s] == sorted(NONFINITE_STEPS)
    # the robot moved and the controller state followed it
    assert np.abs(traj.outputs[-1][0]["q_cmd_next"] - traj.q0).max() > 1e-4


def test_two_controllers_are_independent(built: Built) -> None:
    """Controller 2 of the interleaved run, replayed alone, gives the same numbers bit for bit."""
    traj = trajectory(built)
    alone = built.lib.controller()
    for (_, inputs), (_, out) in zip(traj.inputs, traj.outputs, strict=True):
        again = alone.step(**inputs)
        for name, value in out.items():
            np.testing.assert_array_equal(again[name], value)


def test_set_params_validates_and_applies(built: Built) -> None:
    model, c = built.model, built.lib.controller()
    before = c.params
    bads: list[dict[str, Any]] = [
        {"period": -1e-3},
        {"w": np.full(model.m, np.nan)},
        {"joint_weights": 0.0},
    ]
    for obj in model.spec.objects:  # the FMU's rule too: finite, diagonal >= 0
        key = f"compliance_{obj.name}"
        bads.append({key: np.diag([1e-4, 1e-4, -1e-9, 0, 0, 0])})
        bads.append({key: np.where(np.eye(6) > 0, 1e-4, np.inf)})
    for bad in bads:
        name = next(iter(bad))
        value = np.broadcast_to(np.asarray(bad[name], dtype=float), before[name].shape)
        with pytest.raises(ValueError, match="refused"):
            c.set_params({name: value})
        np.testing.assert_array_equal(c.params[name], before[name])
    for obj in model.spec.objects:  # off the diagonal any finite value (the spec checks PSD)
        key = f"compliance_{obj.name}"
        c.set_params({key: np.diag(np.full(6, 1e-4)) + np.triu(np.full((6, 6), -1e-5), 1)})
        c.set_params({key: before[key]})
    w = np.linspace(0, 1, model.m)
    c.set_params({"w": w, "kp": np.full(model.m, 2.0)})
    inputs = model.default_inputs()
    inputs["y_d"] = inputs["y_d"] + 0.01
    inputs.update(w=w, kp=np.full(model.m, 2.0), q_cmd=c.q_cmd, chi_f_guess=c.chi_f)
    out = c.step(**{k: inputs[k] for k in ("q", "tau_ext", "y_d", "y_d_dot", "tau_y_d")})
    want = casadi_eval(model, inputs)
    for name, value in want.items():
        assert rel_error(out[name], value) <= 1e-12, name


# --- the joint velocity limits: a warning bit on taken steps --------------------------------------


def _qdot_max(lib: CLibrary) -> np.ndarray:
    """The limits as the manifest states them (null: none)."""
    return np.array(
        [np.inf if j["velocity"] is None else j["velocity"] for j in lib.manifest["joints"]]
    )


def test_velocity_limit_flags_a_taken_step(built: Built) -> None:
    model, lib = built.model, built.lib
    limits = _qdot_max(lib)
    assert np.all(np.isfinite(limits)) and np.all(limits > 1.0)  # the LWR's datasheet values
    c = lib.controller()
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = c.step(q0)["y"].ravel()
    # qdot_d is linear in the set-point error: a jump of 3x the limit's rate is taken (a
    # warning), of 30x beyond what any limit allows (10x, issue 12): held
    ratio = np.abs(lib.controller().step(q0, y_d=y0 + 1e-3)["qdot_d"].ravel() / limits).max()
    for jump, flagged in ((1e-3 * 0.5 / ratio, False), (1e-3 * 3.0 / ratio, True)):
        c = lib.controller()
        out = c.step(q0, y_d=y0 + jump)
        status = Status(int(out["status"]))
        assert (Status.VELOCITY_LIMIT in status) == flagged, status
        assert bool(np.any(np.abs(out["qdot_d"].ravel()) > limits)) == flagged
        assert not status & HOLDS  # a warning: the step is taken, qdot_d is not limited
        np.testing.assert_array_equal(c.q_cmd, out["q_cmd_next"].ravel())
    c = lib.controller()
    out = c.step(q0, y_d=y0 + 1e-3 * 30.0 / ratio)
    assert Status(int(out["status"])) & ~Status.SINGULAR_A == Status.IMPLAUSIBLE_RESULT
    np.testing.assert_array_equal(c.q_cmd, q0)  # not carried into the state


def test_joint_limit_flags_a_command_outside_the_urdf_limits(built: Built) -> None:
    model, lib = built.model, built.lib
    lower = np.array([j["lower"] for j in lib.manifest["joints"]])
    upper = np.array([j["upper"] for j in lib.manifest["joints"]])
    np.testing.assert_array_equal(upper, -lower)  # the LWR's symmetric ranges
    q0 = np.array(model.spec.robot.nominal_q)
    for shift, flagged in ((0.0, False), (upper[3] + 0.1 - abs(q0[3]), True)):
        q = q0.copy()
        q[3] = -abs(q0[3]) - shift  # joint 4 bent beyond its -120 deg when flagged
        c = lib.controller()
        c.init(q)
        out = c.step(q, y_d=c.step(q)["y"].ravel())
        status = Status(int(out["status"]))
        assert (Status.JOINT_LIMIT in status) == flagged, status
        outside = (out["q_cmd_next"].ravel() < lower) | (out["q_cmd_next"].ravel() > upper)
        assert bool(outside.any()) == flagged and not status & HOLDS


def test_velocity_limits_from_the_spec_override_the_urdf(tmp_path: Path) -> None:
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    anchor = "  joint_stiffness:"
    assert text.count(anchor) == 1
    spec = tmp_path / "slow.yaml"
    spec.write_text(text.replace(anchor, "  velocity_limits: 1e-4\n" + anchor), encoding="utf-8")
    model = itasc_spec.load(spec)
    assert [j.velocity for j in model.spec.robot.joints] == [1e-4] * model.n
    emit_and_build(model, tmp_path / "slow")
    lib = load(tmp_path / "slow")
    np.testing.assert_array_equal(_qdot_max(lib), np.full(model.n, 1e-4))
    c = lib.controller()
    q0 = np.array(model.spec.robot.nominal_q)
    y0 = c.step(q0)["y"].ravel()
    assert Status(int(c.step(q0, y_d=y0 + 1e-5)["status"])) == Status.VELOCITY_LIMIT
    # ten times the spec's limit is beyond what any limit allows: held
    assert Status(int(c.step(q0, y_d=y0 + 1e-3)["status"])) == Status.IMPLAUSIBLE_RESULT


# --- status at a VKC singularity: r = 0 for the cylinder ----------------------------------------


def test_singular_jf_at_r_zero(built_all: dict[str, Built]) -> None:
    b = built_all["axis"]
    q0 = np.array(b.model.spec.robot.nominal_q)
    # exactly on the axis: the closure lands on r = 0 (or fails to converge there) and the step's
    # results are not finite, or not converged: either way held, state kept
    c = b.lib.controller()
    assert Status.SINGULAR_JF in c.status
    assert c.status & (Status.CLOSURE_NOT_CONVERGED | Status.NONFINITE_RESULT)
    np.testing.assert_array_equal(c.chi_f, b.model.warm_start())
    out = c.step(q0)
    assert Status.SINGULAR_JF in Status(int(out["status"]))
    assert Status(int(out["status"])) & HOLDS
    np.testing.assert_array_equal(out["q_cmd_next"], q0)
    assert not np.any(out["qdot_d"])
    # 5.5 µm from the axis: converges, flagged, taken
    q = q0 + 1e-5 * np.eye(b.model.n)[0]
    c = b.lib.controller()
    assert c.init(q) == Status.SINGULAR_JF | Status.SINGULAR_A
    assert abs(c.chi_f[2]) < 1e-5
    out = c.step(q, y_d=c.chi_f)
    assert Status(int(out["status"])) == Status.SINGULAR_JF | Status.SINGULAR_A
    # 16 cm from the axis: regular
    q = q0 + 0.3 * np.eye(b.model.n)[0]
    c = b.lib.controller()
    assert c.init(q) == Status.OK
    assert int(c.step(q, y_d=c.chi_f)["status"]) == Status.OK
    # the stateless Function from r = 0 exactly: J_vkc singular; C and CasADi agree bit for bit
    inputs = b.model.default_inputs(q)
    inputs["q"] = q0
    chi = inputs["chi_f_guess"].copy()
    chi[2] = 0.0
    inputs["chi_f_guess"] = chi
    got, want = b.lib(**inputs), casadi_eval(b.model, inputs)
    assert not np.all(np.abs(want["qdot_d"]) < 1e10)  # garbage: O(1e16) or NaN
    for name, value in want.items():
        np.testing.assert_array_equal(got[name], value)


# --- the embedded rules ---------------------------------------------------------------------------


def test_sources_are_embedded_clean(built: Built) -> None:
    name = built.model.spec.name
    for path in (built.folder / f"{name}.c", built.folder / f"{name}.h"):
        text = path.read_text(encoding="ascii")
        code = re.sub(r"/\*.*?\*/", "", text, flags=re.S)  # comments may say "no statics"
        includes = re.findall(r"#\s*include\s*(\S+)", code)
        assert set(includes) <= {"<math.h>", f'"{name}.h"'}, includes
        code = re.sub(r'"[^"\n]*"', '""', code)
        for word in ("malloc", "calloc", "realloc", "free", "alloca", "static", "goto"):
            assert not re.search(rf"\b{word}\b", code), (path.name, word)
        for decl in re.findall(r"\b(?:double|int)\s+\**\s*\w+\s*\[([^\]]*)\]", code):
            assert re.fullmatch(r"[0-9A-Z_ *+?:>()]+", decl), (path.name, decl)  # no VLA
    # no data or bss symbols in the object (no mutable globals or statics), no unbounded stack
    obj = built.folder / "check.o"
    src = built.folder / f"{name}.c"
    cmd = ["gcc", *ISSUE_FLAGS, "-fstack-usage", "-c", src.name, "-o", obj.name]
    subprocess.run(cmd, cwd=built.folder, check=True)
    symbols = subprocess.run(
        ["nm", obj.name], cwd=built.folder, capture_output=True, text=True, check=True
    ).stdout
    kinds = {line.split()[-2] for line in symbols.splitlines() if len(line.split()) >= 2}
    assert kinds <= {"T", "t", "r", "U"}, kinds
    usage = (built.folder / "check.su").read_text().splitlines()
    assert all(line.split("\t")[-1] in ("static", "dynamic,bounded") for line in usage), usage
    # no recursion: no function calls itself (the capsule's call graph is a DAG by construction)
    code = src.read_text(encoding="ascii")
    for fn, body in re.findall(r"^\w[^\n;]*?\b(\w+)\([^;{]*\)\s*\{\n(.*?)^\}", code, re.M | re.S):
        assert not re.search(rf"\b{fn}\(", body), fn


def test_built_with_the_issue_flags_and_clang(built: Built) -> None:
    compile_cmd = built.result.commands[0]
    assert all(flag in compile_cmd for flag in ISSUE_FLAGS), compile_cmd
    assert "-Wvla" in compile_cmd
    clang = shutil.which("clang")
    if clang is None:
        pytest.skip("clang is not installed")
    name = built.model.spec.name
    cmd = [clang, *ISSUE_FLAGS, "-c", f"{name}.c", "-o", os.devnull]
    subprocess.run(cmd, cwd=built.folder, check=True)


def test_makefile_builds_as_the_backend_does(built: Built) -> None:
    make = shutil.which("make")
    if make is None:
        pytest.skip("make is not installed")
    dry = subprocess.run(
        [make, "-n", "-B", "all"], cwd=built.folder, capture_output=True, text=True, check=True
    ).stdout.split("\n")
    for cmd in built.result.commands:
        tool = "ar" if cmd[0].endswith("ar") else cmd[0]
        assert " ".join([tool, *cmd[1:]]) in dry, (cmd, dry)


def test_one_piece_build_matches_the_pieces(built_all: dict[str, Built], tmp_path: Path) -> None:
    """piece_size=0: one kernel function, no part macros, a one-object Makefile; the same
    numbers as the 5-piece library at the same states."""
    pieces = built_all["cylinder"]
    model = pieces.model
    folder = tmp_path / "one"
    _, result = emit_and_build(model, folder, CConfig(piece_size=0))
    assert result is not None and len(result.commands) == 3  # compile, link, archive
    source = (folder / "cylinder_lwr.c").read_text(encoding="ascii")
    assert "CYLINDER_LWR_PART" not in source
    assert "#define CYLINDER_LWR_NPARTS 1" in (folder / "cylinder_lwr.h").read_text("ascii")
    make = shutil.which("make")
    if make is not None:
        dry = subprocess.run([make, "-n", "-B", "all"], cwd=folder, capture_output=True,
                             text=True, check=True).stdout  # fmt: skip
        assert " ".join(result.commands[0]) in dry
    one = load(folder)
    for inputs in states("cylinder")[:50]:
        a, b = one(**inputs), pieces.lib(**inputs)
        for name, value in a.items():
            assert rel_error(value, np.asarray(b[name])) <= 1e-12, name


def test_benchmark_runs(built_all: dict[str, Built], tmp_path: Path) -> None:
    """A smoke run of benchmarks/step_latency.py (speed is measured there, not here)."""
    from benchmarks.step_latency import format_report, run

    report = run(CYLINDER_SPEC, steps=200, python_calls=5, casadi_calls=5, reference_calls=2,
                 out=tmp_path, time_cli=False, footprint=False)  # fmt: skip
    text = format_report(report)
    assert "cylinder_lwr_step, C loop" in text and "NumPy/Pinocchio" in text
    assert report.c_info["init_status"] == 0 and report.c_info["nonzero_status"] == 0
    assert report.sizes["code_data_bytes"] == 0 and report.sizes["code_bss_bytes"] == 0


def test_output_is_byte_identical_and_carries_the_hash(tmp_path: Path) -> None:
    model = itasc_spec.load(CYLINDER_SPEC)
    first = render(
        model.step_function(), manifest(model), CConfig(), startup=model.startup_function()
    ).files
    again = itasc_spec.load(CYLINDER_SPEC)
    second = render(
        again.step_function(), manifest(again), CConfig(), startup=again.startup_function()
    ).files
    assert first == second
    for fname, text in first.items():
        assert model.spec.sha256 in text, fname
    # and through the CLI, in this process and in another one with another hash seed
    from itasc_spec.cli import main

    args = ["compile", str(CYLINDER_SPEC), "--target", "c", "--no-build", "--out"]
    assert main([*args, str(tmp_path / "a")]) == 0
    root = ROOT
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    cmd = [sys.executable, str(root / "cli.py"), *args, str(tmp_path / "b")]
    subprocess.run(cmd, cwd=root, env=env, check=True, capture_output=True)
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == ["Makefile", "cylinder_lwr.c", "cylinder_lwr.h", "manifest.json"]
    for fname in names:
        assert (tmp_path / "a" / fname).read_bytes() == (tmp_path / "b" / fname).read_bytes()
    assert (tmp_path / "a" / "cylinder_lwr.c").read_text() == first["cylinder_lwr.c"]


# --- the same checks under AddressSanitizer and UBSan --------------------------------------------

DRIVER = r"""
/* test driver: replays states and closed-loop inputs through the generated C API */
#include <stdio.h>
#include <stdlib.h>
#include "PFX.h"

static const int in_size[] = {IN_SIZES};
static const int out_size[] = {OUT_SIZES};
#define N_IN ((int)(sizeof in_size / sizeof in_size[0]))
#define N_OUT ((int)(sizeof out_size / sizeof out_size[0]))

static FILE *open_file(const char *path, const char *mode) {
    FILE *f = fopen(path, mode);
    if (!f) { perror(path); exit(3); }
    return f;
}
static void get(void *p, size_t n, FILE *f) {
    if (fread(p, 1, n, f) != n) { fprintf(stderr, "short read\n"); exit(3); }
}
static void put(const void *p, size_t n, FILE *f) {
    if (fwrite(p, 1, n, f) != n) { fprintf(stderr, "short write\n"); exit(3); }
}

int main(int argc, char **argv) {
    /* argv: states.bin n_states eval.bin  steps.bin n_steps stepped.bin */
    int i, k, n_states, n_steps, status[2];
    const double *arg[N_IN];
    double *argbuf[N_IN], *res[N_OUT];
    PFX_controller *c, *c1, *c2;
    PFX_params params;
    double q0[PFXU_NQ];
    FILE *in, *out;
    if (argc != 7) return 2;
    n_states = atoi(argv[2]);
    n_steps = atoi(argv[5]);
    c = malloc(sizeof *c);  /* exactly sized: ASan sees any access past the struct */
    for (i = 0; i < N_IN; ++i) {
        argbuf[i] = malloc(sizeof(double) * (size_t)in_size[i]);
        arg[i] = argbuf[i];
    }
    for (i = 0; i < N_OUT; ++i) res[i] = malloc(sizeof(double) * (size_t)out_size[i]);
    in = open_file(argv[1], "rb");
    out = open_file(argv[3], "wb");
    for (k = 0; k < n_states; ++k) {
        for (i = 0; i < N_IN; ++i) get(argbuf[i], sizeof(double) * (size_t)in_size[i], in);
        PFX_eval(c, arg, res);
        for (i = 0; i < N_OUT; ++i) put(res[i], sizeof(double) * (size_t)out_size[i], out);
    }
    fclose(in); fclose(out);
    for (i = 0; i < N_IN; ++i) free(argbuf[i]);
    for (i = 0; i < N_OUT; ++i) free(res[i]);
    free(c);

    in = open_file(argv[4], "rb");
    out = open_file(argv[6], "wb");
    get(&params, sizeof params, in);
    get(q0, sizeof q0, in);
    c1 = malloc(sizeof *c1);
    c2 = malloc(sizeof *c2);
    status[0] = PFX_init(c1, &params, q0);
    status[1] = PFX_init(c2, 0, q0);
    put(status, sizeof status, out);
    for (k = 0; k < n_steps; ++k) {
        PFX_inputs *x1 = malloc(sizeof *x1), *x2 = malloc(sizeof *x2);
        PFX_outputs *y1 = malloc(sizeof *y1), *y2 = malloc(sizeof *y2);
        get(x1, sizeof *x1, in);
        get(x2, sizeof *x2, in);
        PFX_step(c1, x1, y1);
        PFX_step(c2, x2, y2);
        put(y1, sizeof *y1, out);
        put(y2, sizeof *y2, out);
        free(x1); free(x2); free(y1); free(y2);
    }
    fclose(in); fclose(out);
    free(c1); free(c2);
    return 0;
}
"""


def _fill(struct: ctypes.Structure, values: dict[str, np.ndarray], fields: list[dict]) -> None:
    for f in fields:
        v = np.asarray(values[f["signal"]], dtype=float).ravel(order="F")
        if f["scalar"]:
            setattr(struct, f["name"], float(v[0]))
        else:
            getattr(struct, f["name"])[:] = v.tolist()


@pytest.mark.parametrize("key", [*SPECS, "axis"])
def test_same_checks_under_sanitizers(built_all: dict[str, Built], key: str) -> None:
    b = built_all[key]
    lib, c = b.lib, b.lib.manifest["c"]
    folder = b.folder / "asan"
    folder.mkdir(exist_ok=True)
    # the stateless states: the random ones (at and near r = 0 for the axis spec)
    if key == "axis":
        q0 = np.array(b.model.spec.robot.nominal_q)
        base = b.model.default_inputs(q0 + 0.3 * np.eye(b.model.n)[0])
        on_axis = {**base, "q": q0, "chi_f_guess": np.where(np.arange(6) == 2, 0.0, 1.0)}
        cases = [base, on_axis]
        traj_inputs = [
            ({"q": q0 + d * np.eye(b.model.n)[0], **_zero_setpoints(b.model)},) * 2
            for d in (0.0, 1e-5, 1e-5, 0.3)
        ]
        params = b.model.default_parameters()
    else:
        cases = states(key)
        traj = trajectory(b)
        traj_inputs = [tuple(pair) for pair in traj.inputs]
        params, q0 = traj.params, traj.q0
    want_init, want_steps = replay(lib, params, q0, traj_inputs)
    if key == "axis":
        assert Status.SINGULAR_JF in Status(int(want_steps[0][0]["status"]))
        assert Status(int(want_steps[0][0]["status"])) & HOLDS
    else:
        assert want_init == traj.init_status
        for pair, again in zip(traj.outputs, want_steps, strict=True):
            for out, out_again in zip(pair, again, strict=True):
                for name, value in out.items():
                    np.testing.assert_array_equal(out_again[name], value)
    names_in = [n for n, _ in lib.inputs]
    with open(folder / "states.bin", "wb") as fh:
        for inputs in cases:
            for name, (r, k) in lib.inputs:
                value = np.asarray(inputs.get(name, np.zeros((r, k))), dtype=float)
                fh.write(value.reshape(r, k).ravel(order="F").tobytes())
    with open(folder / "steps.bin", "wb") as fh:
        p = lib.Params()
        _fill(p, params, c["params"])
        fh.write(bytes(p))
        fh.write(np.asarray(q0, dtype=float).tobytes())
        for pair in traj_inputs:
            for inputs in pair:
                x = lib.Inputs()
                _fill(x, inputs, c["inputs"])
                fh.write(bytes(x))
    driver = folder / "driver.c"
    sizes_in = ", ".join(str(r * k) for _, (r, k) in lib.inputs)
    sizes_out = ", ".join(str(r * k) for _, (r, k) in lib.outputs)
    text = DRIVER.replace("PFXU", b.model.spec.name.upper()).replace("PFX", b.model.spec.name)
    text = text.replace("IN_SIZES", sizes_in)
    driver.write_text(text.replace("OUT_SIZES", sizes_out))
    exe = folder / "driver"
    config = CConfig(optimize=("-O0",), warnings=("-Wall", "-Werror"))
    build_executable(
        [driver, b.folder / f"{b.model.spec.name}.c"], exe, config, SANITIZE_FLAGS, [b.folder]
    )
    env = sanitizer_env()
    proc = subprocess.run(
        [exe, folder / "states.bin", str(len(cases)), folder / "eval.bin",
         folder / "steps.bin", str(len(traj_inputs)), folder / "stepped.bin"],
        capture_output=True, text=True, env=env, check=False, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0 and "runtime error" not in proc.stderr, proc.stderr[-3000:]
    assert "Sanitizer" not in proc.stderr, proc.stderr[-3000:]
    # the sanitized stateless results: the CasADi Function's
    raw = np.fromfile(folder / "eval.bin")
    offset = 0
    worst = 0.0
    for inputs in cases:
        want = casadi_eval(b.model, {k: v for k, v in inputs.items() if k in names_in})
        for name, (r, k) in lib.outputs:
            got = raw[offset : offset + r * k].reshape(r, k, order="F")
            offset += r * k
            if key == "axis":
                np.testing.assert_array_equal(got, want[name])
            else:
                worst = max(worst, rel_error(got, want[name]))
    assert offset == raw.size and worst <= 1e-12
    # the sanitized closed loop: what the checked ctypes run gave (status, outputs)
    data = (folder / "stepped.bin").read_bytes()
    init_status = tuple(np.frombuffer(data[:8], dtype=np.int32))
    size = ctypes.sizeof(lib.Outputs)
    outs = [
        lib.Outputs.from_buffer_copy(data, 8 + i * size) for i in range((len(data) - 8) // size)
    ]
    assert len(outs) == 2 * len(traj_inputs)
    assert init_status == want_init
    for k, pair in enumerate(want_steps):
        for i, want_out in enumerate(pair):
            got = outs[2 * k + i]
            assert got.status == int(want_out["status"]), (k, i)
            for f in c["outputs"]:
                value = np.array(getattr(got, f["name"]))
                np.testing.assert_array_equal(value, want_out[f["signal"]].ravel(order="F"))


def replay(
    lib: CLibrary,
    params: dict[str, np.ndarray],
    q0: np.ndarray,
    inputs: list[tuple[dict[str, np.ndarray], ...]],
) -> tuple[tuple[int, int], list[tuple[dict[str, np.ndarray], ...]]]:
    """The driver's closed loop through ctypes: controller 1 on ``params``, 2 on the defaults."""
    c1, c2 = lib.controller(), lib.controller()
    init = (int(c1.init(q0, params)), int(c2.init(q0)))
    return init, [(c1.step(**x1), c2.step(**x2)) for x1, x2 in inputs]


def _zero_setpoints(model: Model) -> dict[str, np.ndarray]:
    n, m = model.n, model.m
    zeros = {k: np.zeros(m) for k in ("y_d", "y_d_dot", "tau_y_d", "tau_y_d_dot")}
    return {"tau_ext": np.zeros(n), **zeros}
