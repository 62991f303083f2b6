"""Generated code under hostile inputs (issue 6, part 4).

The C capsule of each spec (and of the cylinder variant whose axis passes through the tool, r = 0
at nominal_q) is driven by tests/c/hostile_driver.c over random episodes from a seeded
xorshift64*: regular states, NaN/±Inf/±1e300/±DBL_MAX/denormals in random input elements, q far
from nominal and at or through singular configurations (stretched arm q2 = q4 = q6 = 0, elbow
and wrist, the Euler-angle gimbal locks of the cylinder and orientation tasks, r = 0), w exactly
0 and 1 and random, extreme in-range parameters (an end of a range of itasc_spec/ranges.py or
next to it), and out-of-range ones that init, set_params and set_state must refuse without
changing anything (set_params also another period than init's). Controllers that init never
accepted (zero, patterned or random bytes) must refuse every step, set_params and set_state
with NOT_INITIALISED and keep every byte. The driver checks every step in C (every output
finite, or a HOLDS bit set and the command held; no taken step beyond QDOT_IMPLAUSIBLE) and
exits 1 on a violation.

The FMU of each spec goes through the same episodes via its fmi2 functions
(tests/c/hostile_fmu_driver.c dlopens binaries/linux64/NAME.so as built by the FMU backend):
also refused step sizes and communication points, values that cannot be set, FMU state
save/restore, terminate/reset.

Built once with -fsanitize=address,undefined -fno-sanitize-recover=all -g (ASAN_STEPS steps or
fmi2DoSteps per spec) and once plain for valgrind --error-exitcode=1 --leak-check=full
(VALGRIND_STEPS per spec: memcheck is ~50x slower). Each status kind must have occurred, so that
the test cannot pass vacuously; sabotaged builds and tests/c/harness_control.c show that a
broken step, a memory error, a leak or UB is caught. Valgrind runs are skipped if it is absent.
"""

from __future__ import annotations

import json
import os
import shutil
import zipfile
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import itasc_spec
from itasc_spec.backends.c import CConfig, emit_and_build
from itasc_spec.backends.c.build import build_executable, run_tool
from itasc_spec.model import Model
from itasc_spec.model.status import INPUT_BOUNDS
from itasc_spec.ranges import parameter_range
from reference import numpy_controller as ref
from tests.c_support import (
    SANITIZE_FLAGS,
    VALGRIND_FLAGS,
    Run,
    axis_model,
    reports,
    run_parallel,
    sanitizer_env,
    valgrind,
)
from tests.conftest import CYLINDER_SPEC, SPECS, TESTS, TWO_TASK_SPEC, ref_problem

if shutil.which("gcc") is None:
    pytest.skip("gcc is needed to build the generated C", allow_module_level=True)

DRIVERS = TESTS / "c"
SEARCH_SPEC = SPECS / "cylinder_lwr_search.yaml"
KEYS = ("cylinder", "two_task", "axis", "search")  # search: a travel bound on h (CONTACT_LOST)
FMU_KEYS = ("cylinder", "two_task", "axis")
# the C capsule also with solver.limits: off (today's controller: VELOCITY_LIMIT,
# IMPLAUSIBLE_RESULT), fewer steps under ASan and not under valgrind (time: CI has 2 cores)
C_KEYS = (*KEYS, "cylinder_off")
ASAN_STEPS = 100_000  # per spec, under ASan + UBSan
ASAN_OFF_STEPS = 20_000
VALGRIND_STEPS = 10_000  # per spec, under valgrind (≈ 50x slower than native)
SEEDS = {"cylinder": 1, "two_task": 2, "axis": 3, "cylinder_off": 4, "search": 5}
STEP_KINDS = (
    "ok",  # taken, no status bit
    "warned",  # taken with warning bits only (SINGULAR_JF/_A, the limits' bits)
    "held",
    "nonfinite_input",
    "closure_not_converged",
    "singular_jf",
    "singular_a",
    "nonfinite_result",
    "joint_limit",
    "implausible_measurement",
    "implausible_setpoint",
    "implausible_rate",
)
# with solver.limits: on every step is slowed down to the limits, and the scaled undamped ones
# are checked for their direction; with off, today's warnings and holds
LIMITS_KINDS = {
    True: ("saturated", "task_scaled", "limits_direction"),
    False: ("velocity_limit", "implausible_result"),
}
OTHER_KINDS = (
    "set_params_ok",
    "set_params_refused",
    "init_refused_params",
    "init_refused_q",
    "set_state_ok",
    "set_state_refused",
    "w_zero",
    "w_one",
    "injected_steps",
    "huge_steps",
    "special_steps",
    "set_params_period",
    "uninit_steps",
    "uninit_refusals",
    "tampered_steps",
    "edge_steps",
)
# -O0 under the sanitizers (every access instrumented; compiling is the larger cost), -O1 -g for
# valgrind (its cost is the run)
OPTIMIZE = {True: ("-O0",), False: ("-O1", "-g")}
ANY_RANGE = "{0.0, 0.0, HD_R_ANY}"


def c_range(signal: str) -> str:
    """The hd_interval initialiser of a parameter's range (itasc_spec/ranges.py)."""
    r = parameter_range(signal)
    flags = [
        flag
        for flag, on in (
            ("HD_R_OPEN", r.lo_open),
            ("HD_R_PER_PERIOD", r.per_period),
            ("HD_R_COMPLIANCE", r.symmetric_off_diagonal),
        )
        if on
    ]
    return f"{{{r.lo!r}, {r.hi!r}, {' | '.join(flags) or '0'}}}"


@dataclass
class Capsule:
    key: str
    model: Model
    folder: Path
    name: str
    special: dict[str, np.ndarray]


# --- special configurations ---------------------------------------------------------------------


def _align(
    problem: ref.RefProblem, q: np.ndarray, residual: Callable[[np.ndarray], np.ndarray]
) -> np.ndarray:
    """q moved (Gauss-Newton, minimum-norm steps) until ``residual(T_w_o2(q))`` vanishes."""
    q = q.astype(float).copy()

    def r_of(x: np.ndarray) -> np.ndarray:
        return residual(ref.robot_pose_jacobian(problem, x)[0])

    for _ in range(100):
        r = r_of(q)
        if np.linalg.norm(r) < 1e-14:
            return q
        jac = np.array([(r_of(q + 1e-7 * e) - r) / 1e-7 for e in np.eye(q.size)]).T
        dq = np.linalg.pinv(jac, rcond=1e-6) @ r
        q -= dq * min(1.0, 0.2 / max(float(np.linalg.norm(dq)), 1e-300))
    raise AssertionError(f"no configuration found, residual {np.linalg.norm(r_of(q))}")


def special_configurations(model: Model) -> dict[str, np.ndarray]:
    """Joint configurations where the robot, a VKC or A is singular, or a joint at its limit
    ("nominal" first)."""
    q0 = np.array(model.spec.robot.nominal_q)
    problem = ref_problem(model)
    out = {"nominal": q0}
    out["stretched"] = np.zeros(model.n)  # q2 = q4 = q6 = 0: joints 1, 3, 5, 7 on one line
    out["stretched_twisted"] = np.array([0.4, 0.0, -0.6, 0.0, 0.9, 0.0, -1.2])
    out["elbow_straight"] = np.where(np.arange(model.n) == 3, 0.0, q0)
    out["wrist_straight"] = np.where(np.arange(model.n) == 5, 0.0, q0)
    # the orientation task of two_task_lwr (yaw, pitch, roll in the world): pitch = ±pi/2,
    # the tool's x axis vertical
    out["gimbal_world"] = _align(
        problem,
        np.where(np.arange(model.n) == 5, q0 - np.pi / 2, q0),
        lambda t: t[:3, 0] - [0, 0, 1],
    )
    # the cylinder task (Rz theta, Rx alpha, Ry beta, Rz gamma): beta = ±pi/2, the tool's z axis
    # horizontal and tangent to the circle around the cylinder's axis
    axis = np.array(model.spec.objects[0].pose.xyz, dtype=float)

    def tangent(t: np.ndarray) -> np.ndarray:
        radial = t[:3, 3] - axis
        radial[2] = 0.0
        return t[:3, 2] - np.cross([0.0, 0.0, 1.0], radial / np.linalg.norm(radial))

    start = q0 + np.where(np.arange(model.n) == 0, 0.3, 0.0)
    out["gimbal_cylinder"] = _align(problem, start, tangent)
    out["nominal_q7"] = np.where(np.arange(model.n) == 6, 0.7, q0)  # the tool point kept
    # the elbow 0.02 rad beyond its lower limit, within the plausible q (10 % of its range): a
    # command from there is JOINT_LIMIT until it is back (the input plausibility of issue 12
    # holds the random wanderings far outside that used to reach it, and with the joint limits
    # on a command inside never leaves)
    elbow = model.spec.robot.joints[3]
    out["elbow_beyond_limit"] = np.where(np.arange(model.n) == 3, elbow.lower - 0.02, q0)
    return out


# --- building -----------------------------------------------------------------------------------


def _c_array(values: np.ndarray) -> str:
    return ", ".join(repr(float(v)) for v in np.asarray(values, dtype=float).ravel())


def shared_tables(manifest: dict) -> str:
    """What both drivers read from the manifest, after the HD_<status> macros: the status bits
    with their names (STATUS_BITS, STATUS_NAMES, N_BITS, HD_ALL_BITS) and the joints' velocity
    and position limits (HD_QDOT_MAX, HD_Q_MIN, HD_Q_MAX; ±HUGE_VAL where there is none), and
    the |qdot_d| beyond which a step is held (HD_QDOT_IMPLAUSIBLE)."""
    bits = [name for name, value in manifest["c"]["status"].items() if value]
    names = ", ".join(f'"{name.lower()}"' for name in bits)

    def array(name: str, key: str, none: str) -> str:
        limits = [j[key] for j in manifest["joints"]]
        values = ", ".join(none if v is None else repr(float(v)) for v in limits)
        return f"static const double {name}[] = {{{values}}};"

    implausible = ", ".join(repr(float(v)) for v in manifest["c"]["qdot_implausible"])
    return "\n".join(
        [
            f"static const double HD_QDOT_IMPLAUSIBLE[] = {{{implausible}}};",
            f"static const int STATUS_BITS[] = {{{', '.join(f'HD_{b}' for b in bits)}}};",
            f"static const char *const STATUS_NAMES[] = {{{names}}};",
            "#define N_BITS ((int)(sizeof STATUS_BITS / sizeof STATUS_BITS[0]))",
            f"#define HD_ALL_BITS ({' | '.join(f'HD_{b}' for b in bits)})",
            array("HD_QDOT_MAX", "velocity", "HUGE_VAL"),
            array("HD_Q_MIN", "lower", "-HUGE_VAL"),
            array("HD_Q_MAX", "upper", "HUGE_VAL"),
            f"#define HD_LIMITS {int(bool(manifest['limits']))}",
        ]
    )


# the bit an input beyond its plausible range sets (itasc_spec.model.status.INPUT_BOUNDS)
PLAUSIBLE_BITS = {b.signal: b.bit.name for b in INPUT_BOUNDS}


def plausible_tables(manifest: dict) -> list[str]:
    """Per double of the inputs struct (its fields in order, read as one array): the plausible
    range of the signal table (HD_IN_LO, HD_IN_HI; ±HUGE_VAL: none) and the bit a value outside
    sets (HD_IN_BIT, 0: none); the |joint torque| a force set-point may demand (HD_TAU_MAX)."""
    signals = {s["name"]: s for s in manifest["inputs"]}
    lo, hi, bit = [], [], []
    for f in manifest["c"]["inputs"]:
        ranges = signals[f["signal"]]["plausible"] or [[None, None]] * int(f["size"])
        for a, b in ranges:
            lo.append("-HUGE_VAL" if a is None else repr(float(a)))
            hi.append("HUGE_VAL" if b is None else repr(float(b)))
            name = PLAUSIBLE_BITS.get(f["signal"])
            bit.append("0" if name is None or (a is None and b is None) else f"HD_{name}")
    tau = [b for _, b in signals["tau_ext"]["plausible"]]
    return [
        f"static const double HD_IN_LO[] = {{{', '.join(lo)}}};",
        f"static const double HD_IN_HI[] = {{{', '.join(hi)}}};",
        f"static const int HD_IN_BIT[] = {{{', '.join(bit)}}};",
        f"static const double HD_TAU_MAX[] = {{{', '.join(repr(float(t)) for t in tau)}}};",
    ]


def layout_header(capsule: Capsule, manifest: dict) -> str:
    """hostile_layout.h: the HD_* names of one generated controller for the drivers."""
    c = manifest["c"]
    p, up = c["prefix"], c["prefix"].upper()
    lines = [
        f"/* hostile_layout.h: generated by tests/backends/test_hostile_inputs.py for {p} */",
        "#include <stddef.h>",
        f'#include "{p}.h"',
    ]
    for macro, suffix in (
        ("CTRL", "controller"),
        ("PARAMS", "params"),
        ("INPUTS", "inputs"),
        ("OUTPUTS", "outputs"),
        ("INIT", "init"),
        ("SET_PARAMS", "set_params"),
        ("SET_STATE", "set_state"),
        ("GET_STATE", "get_state"),
        ("STEP", "step"),
        ("DEFAULT_PARAMS", "default_params"),
    ):
        lines.append(f"#define HD_{macro} {p}_{suffix}")
    for dim in ("NQ", "NY", "NT", "NCHI", "HOLDS"):
        lines.append(f"#define HD_{dim} {up}_{dim}")
    for status in c["status"]:
        lines.append(f"#define HD_{status} {up}_{status}")

    def table(name: str, struct: str, fields: list[dict], checked: bool) -> None:
        lines.append(f"static const hd_field {name}[] = {{")
        for f in fields:
            check = c_range(f["signal"]) if checked else ANY_RANGE
            offset = f"offsetof({p}_{struct}, {f['name']})"
            lines.append(f'    {{"{f["name"]}", {offset}, {int(f["size"])}, {check}}},')
        lines.append("};")

    table("HD_PARAM_FIELDS", "params", c["params"], True)
    table("HD_INPUT_FIELDS", "inputs", c["inputs"], False)
    table("HD_OUTPUT_FIELDS", "outputs", c["outputs"], False)
    lines.append(f"static const double HD_WARM_START[] = {{{_c_array(manifest['warm_start'])}}};")
    lines.append(shared_tables(manifest))
    lines += plausible_tables(manifest)
    lines += special_table(capsule)
    return "\n".join(lines) + "\n"


def special_table(capsule: Capsule) -> list[str]:
    names = list(capsule.special)
    lines = [f"#define HD_N_SPECIAL {len(names)}"]
    lines.append(f"static const double HD_SPECIAL_Q[HD_N_SPECIAL][{capsule.model.n}] = {{")
    lines += [f"    {{{_c_array(capsule.special[n])}}}, /* {n} */" for n in names]
    lines.append("};")
    return lines


def build_capsule(key: str, root: Path) -> Capsule:
    folder = root / key
    folder.mkdir(parents=True, exist_ok=True)
    if key == "axis":
        model = axis_model(folder)
    elif key == "cylinder_off":
        model = itasc_spec.load(CYLINDER_SPEC, limits=False)
    else:
        specs = {"cylinder": CYLINDER_SPEC, "two_task": TWO_TASK_SPEC, "search": SEARCH_SPEC}
        model = itasc_spec.load(specs[key])
    out = folder / "controller"
    emit_and_build(model, out, build_library=False)
    capsule = Capsule(key, model, out, model.spec.name, special_configurations(model))
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    (out / "hostile_layout.h").write_text(layout_header(capsule, manifest), encoding="ascii")
    return capsule


def build_driver(capsule: Capsule, sanitized: bool, sabotage: int = 0) -> Path:
    """tests/c/hostile_driver.c + the capsule's NAME.c → an executable (with ASan + UBSan, or
    plain, optimised, with debug info for valgrind; ``sabotage`` breaks the step on purpose)."""
    suffix = "asan" if sanitized else "plain"
    exe = capsule.folder / f"hostile_{suffix}{sabotage or ''}"
    config = CConfig(optimize=OPTIMIZE[sanitized], warnings=("-Wall", "-Wextra", "-Werror"))
    extra = list(SANITIZE_FLAGS) if sanitized else []
    if sabotage:
        config = CConfig(optimize=("-O0",), warnings=config.warnings)
        extra.append(f"-DHD_SABOTAGE={sabotage}")
    sources = [DRIVERS / "hostile_driver.c", capsule.folder / f"{capsule.name}.c"]
    build_executable(sources, exe, config, extra, [capsule.folder, DRIVERS])
    return exe


def build_all(capsules: dict[str, Capsule], sanitized: bool) -> dict[str, Path]:
    """The drivers of all capsules, compiled in parallel (gcc runs outside the GIL)."""
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        futures = {k: pool.submit(build_driver, c, sanitized) for k, c in capsules.items()}
        return {k: f.result() for k, f in futures.items()}


@pytest.fixture(scope="module")
def capsules(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Capsule]:
    root = tmp_path_factory.mktemp("hostile")
    return {k: build_capsule(k, root) for k in C_KEYS}


@pytest.fixture(scope="module")
def asan_runs(capsules: dict[str, Capsule]) -> dict[str, Run]:
    exes = build_all(capsules, sanitized=True)
    cmds = [[exes[k], str(SEEDS[k]), str(asan_steps(k))] for k in C_KEYS]
    runs = run_parallel(cmds, env=sanitizer_env(), timeout=300)
    return dict(zip(C_KEYS, runs, strict=True))


def asan_steps(key: str) -> int:
    return ASAN_OFF_STEPS if key == "cylinder_off" else ASAN_STEPS


@pytest.fixture(scope="module")
def valgrind_runs(capsules: dict[str, Capsule]) -> dict[str, Run]:
    tool = valgrind()
    if tool is None:
        pytest.skip("valgrind is not installed")
    exes = build_all({k: capsules[k] for k in KEYS}, sanitized=False)
    cmds = [
        [tool, "-q", *VALGRIND_FLAGS, exes[k], str(SEEDS[k]), str(VALGRIND_STEPS)] for k in KEYS
    ]
    runs = run_parallel(cmds, timeout=300)
    return dict(zip(KEYS, runs, strict=True))


def check_run(run: Run, steps: int, limits: bool | None = None, key: str = "") -> dict[str, int]:
    """A clean run of the driver: exit 0, no report, every status kind seen (with ``limits``,
    those of the C capsule with solver.limits on or off; CONTACT_LOST too for the spec with a
    travel bound)."""
    found = reports(run.stderr)
    assert run.returncode == 0 and not found, (run.returncode, found[:20], run.stderr[-4000:])
    counts = run.counts()
    assert counts["steps"] == steps, counts
    assert counts["violations"] == 0, counts
    assert counts["ok"] + counts["warned"] + counts["held"] == steps, counts
    kinds = (*STEP_KINDS, *OTHER_KINDS, *LIMITS_KINDS.get(limits, ()))  # type: ignore[arg-type]
    kinds += ("contact_lost",) if key == "search" else ()
    missing = [k for k in kinds if counts.get(k, 0) == 0]
    assert not missing, (missing, counts)
    if limits:  # never too fast: no warning of it, and on inputs of ordinary size nothing held
        # as implausible alone (an inf of a singular solve is NONFINITE_RESULT too, a step
        # whose closure did not converge, from a hostile χ_f state, CLOSURE_NOT_CONVERGED: its
        # eq. 8 can be finite with a 1-norm that overflows, passed on as it is and held; a
        # set-point rate of DBL_MAX gives an eq. 8 result whose size SNS does not scale: held)
        assert counts["velocity_limit"] == counts["implausible_moderate"] == 0, counts
    # a step sets it only on parameters written out of range behind set_params's back
    assert counts["invalid_params"] == counts["tampered_steps"], counts
    return counts


@pytest.mark.parametrize("key", C_KEYS)
def test_c_step_under_sanitizers(
    asan_runs: dict[str, Run], capsules: dict[str, Capsule], key: str
) -> None:
    limits = capsules[key].model.spec.solver.limits
    counts = check_run(asan_runs[key], asan_steps(key), limits, key)
    print(key, {k: v for k, v in counts.items() if k.startswith("limits")})  # pytest -s


@pytest.mark.parametrize("key", KEYS)
def test_c_step_under_valgrind(
    valgrind_runs: dict[str, Run], capsules: dict[str, Capsule], key: str
) -> None:
    check_run(valgrind_runs[key], VALGRIND_STEPS, capsules[key].model.spec.solver.limits, key)


# --- the FMU: the same through its fmi2 functions -------------------------------------------------

FMU_ASAN_STEPS = 100_000  # per spec, fmi2DoSteps under ASan + UBSan
FMU_VALGRIND_STEPS = 10_000  # per spec, under valgrind
# under valgrind the two specs only: the r = 0 variant's capsule is the cylinder's code, and its
# FMU runs under the sanitizers (time: CI has 2 cores)
FMU_VALGRIND_KEYS = ("cylinder", "two_task")
FMU_KINDS = (
    "multi_steps",  # fmi2DoStep of 2..5 periods
    "instantiations",
    "resets",
    "terminations",
    "init_refused_q",
    "set_params_ok",
    "set_params_refused",
    "refused_step_sizes",
    "refused_times",
    "refused_other",
    "tunable_changes",
    "state_replays",
    "injected_steps",
    "special_steps",
    "w_zero",
    "w_one",
    "log_warning",  # held steps are logged
    "log_error",  # refused calls are logged
)
FMU_KIND = {"input": "HF_INPUT", "output": "HF_OUTPUT"}


@dataclass
class Fmu:
    key: str
    name: str
    folder: Path  # the source FMU, its manifest and hostile_fmu_layout.h
    capsule: Capsule


def fmu_checks(block: dict) -> str:
    """The range fmi2SetReal demands of a parameter: the capsule's."""
    return c_range(block["signal"])


def fmu_layout_header(fmu: Fmu, manifest: dict) -> str:
    """hostile_fmu_layout.h: value references, blocks and status bits of one FMU."""
    f, c = manifest["fmu"], manifest["c"]
    blocks = f["blocks"]
    n_real = max(b["first_value_reference"] + b["shape"][0] * b["shape"][1] for b in blocks)
    lines = [
        f"/* hostile_fmu_layout.h: generated by tests/backends/test_hostile_inputs.py for "
        f"{fmu.name} */",
        f'#define HF_GUID "{f["guid"]}"',
        f'#define HF_MODEL "{fmu.name}"',
        f"#define HF_N_REAL {n_real}",
        f"#define HF_STATUS_VR {int(f['status_value_reference'])}u",
        f"#define HF_MAX_STEPS {int(f['max_steps_per_call'])}",
        f"#define HD_NQ {manifest['n_joints']}",
        f"#define HD_NY {manifest['n_outputs']}",
        f"#define HD_NCHI {6 * manifest['n_tasks']}",
        f"#define HD_HOLDS {int(c['holds'])}",
    ]
    lines += [f"#define HD_{name} {int(value)}" for name, value in c["status"].items()]
    lines.append("static const hf_block HF_BLOCKS[] = {")
    for b in blocks:
        kind = FMU_KIND.get(b["causality"])
        if kind is None:
            kind = "HF_FIXED" if b["variability"] == "fixed" else "HF_TUNABLE"
        check = fmu_checks(b) if b["causality"] == "parameter" else ANY_RANGE
        rows, cols = b["shape"]
        lines.append(
            f'    {{"{b["name"]}", {b["first_value_reference"]}u, {rows * cols}, {rows}, '
            f"{kind}, {check}}},"
        )
    lines.append("};")
    lines += [f"#define HF_B_{b['name'].upper()} {i}" for i, b in enumerate(blocks)]
    lines += special_table(fmu.capsule)
    lines.append(shared_tables(manifest))
    return "\n".join(lines) + "\n"


def build_fmu_sources(capsule: Capsule) -> Fmu:
    from itasc_spec.backends.fmu import emit_and_build as emit_fmu

    out = capsule.folder.parent / "fmu"
    emit_fmu(capsule.model, out, build_library=False)
    fmu = Fmu(capsule.key, capsule.name, out, capsule)
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    (out / "hostile_fmu_layout.h").write_text(fmu_layout_header(fmu, manifest), encoding="ascii")
    return fmu


def build_fmu_driver(fmu: Fmu, sanitized: bool) -> tuple[Path, Path]:
    """The FMU's binary (by the backend's own build function, with sanitizers or for valgrind)
    and the driver that dlopens it: (driver, NAME.so)."""
    from itasc_spec.backends.fmu import FmuConfig, build_binary

    suffix = "asan" if sanitized else "plain"
    tree = fmu.folder / f"tree_{suffix}"
    with zipfile.ZipFile(fmu.folder / f"{fmu.name}.fmu") as zf:
        zf.extractall(tree)
    sanitize = SANITIZE_FLAGS if sanitized else ()
    # the wrapper's value-reference lookups dominate an instrumented -O0 run: -O1 for the binary
    config = FmuConfig(c=CConfig(optimize=("-O1", "-g")), sanitize=sanitize)
    so = build_binary(tree, fmu.name, config).path
    return compile_fmu_driver(fmu, sanitized, tree), so


def compile_fmu_driver(fmu: Fmu, sanitized: bool, tree: Path, sabotage: int = 0) -> Path:
    suffix = "asan" if sanitized else "plain"
    exe = fmu.folder / f"hostile_fmu_{suffix}{sabotage or ''}"
    cmd: list[str | Path] = ["gcc", "-std=c99", *OPTIMIZE[sanitized], "-Wall", "-Wextra"]
    cmd += ["-Werror", *(SANITIZE_FLAGS if sanitized else ())]
    cmd += [f"-DHD_SABOTAGE={sabotage}"] if sabotage else []
    cmd += [f"-I{tree / 'sources'}", f"-I{fmu.folder}", f"-I{DRIVERS}"]
    cmd += [DRIVERS / "hostile_fmu_driver.c", "-o", exe, "-ldl", "-lm"]
    run_tool(cmd)
    return exe


def build_fmu_all(fmus: dict[str, Fmu], sanitized: bool) -> dict[str, tuple[Path, Path]]:
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        futures = {k: pool.submit(build_fmu_driver, f, sanitized) for k, f in fmus.items()}
        return {k: f.result() for k, f in futures.items()}


@pytest.fixture(scope="module")
def fmus(capsules: dict[str, Capsule]) -> dict[str, Fmu]:
    try:
        import itasc_spec.backends.fmu  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"the FMU backend is not available: {exc}")
    return {k: build_fmu_sources(capsules[k]) for k in FMU_KEYS}


@pytest.fixture(scope="module")
def fmu_asan_built(fmus: dict[str, Fmu]) -> dict[str, tuple[Path, Path]]:
    return build_fmu_all(fmus, sanitized=True)


@pytest.fixture(scope="module")
def fmu_asan_runs(fmu_asan_built: dict[str, tuple[Path, Path]]) -> dict[str, Run]:
    built = fmu_asan_built
    cmds = [[exe, str(SEEDS[k]), str(FMU_ASAN_STEPS), so] for k, (exe, so) in built.items()]
    return dict(zip(built, run_parallel(cmds, env=sanitizer_env(), timeout=300), strict=True))


@pytest.fixture(scope="module")
def fmu_valgrind_runs(fmus: dict[str, Fmu]) -> dict[str, Run]:
    tool = valgrind()
    if tool is None:
        pytest.skip("valgrind is not installed")
    built = build_fmu_all({k: fmus[k] for k in FMU_VALGRIND_KEYS}, sanitized=False)
    cmds = [
        [tool, "-q", *VALGRIND_FLAGS, exe, str(SEEDS[k]), str(FMU_VALGRIND_STEPS), so]
        for k, (exe, so) in built.items()
    ]
    return dict(zip(built, run_parallel(cmds, timeout=300), strict=True))


def check_fmu_run(run: Run, steps: int) -> dict[str, int]:
    found = reports(run.stderr)
    assert run.returncode == 0 and not found, (run.returncode, found[:20], run.stderr[-4000:])
    counts = run.counts()
    assert counts["steps"] == steps and counts["violations"] == 0, counts
    assert counts["ok"] + counts["warned"] + counts["held"] == steps, counts
    missing = [k for k in (*STEP_KINDS, *FMU_KINDS) if counts.get(k, 0) == 0]
    assert not missing, (missing, counts)
    assert counts["invalid_params"] == 0, counts
    return counts


@pytest.mark.parametrize("key", FMU_KEYS)
def test_fmu_under_sanitizers(fmu_asan_runs: dict[str, Run], key: str) -> None:
    check_fmu_run(fmu_asan_runs[key], FMU_ASAN_STEPS)


@pytest.mark.parametrize("key", FMU_VALGRIND_KEYS)
def test_fmu_under_valgrind(fmu_valgrind_runs: dict[str, Run], key: str) -> None:
    check_fmu_run(fmu_valgrind_runs[key], FMU_VALGRIND_STEPS)


# --- the checks can fail: deliberate bugs are caught --------------------------------------------


@pytest.mark.parametrize(
    ("sabotage", "message"),
    [
        (1, "held step: q_cmd is not the previous command"),
        (2, "step taken (not held) but output y not finite"),
    ],
)
def test_driver_catches_a_broken_step(
    capsules: dict[str, Capsule], sabotage: int, message: str
) -> None:
    exe = build_driver(capsules["cylinder"], sanitized=False, sabotage=sabotage)
    (run,) = run_parallel([[exe, "1", "3000"]])
    assert run.returncode == 1, run.stdout
    assert message in run.stderr and run.counts()["violations"] > 0, run.stderr[-2000:]


@pytest.mark.parametrize(
    ("sabotage", "message"),
    [
        (1, "held step: q_cmd is not the previous command"),
        (2, "step taken (not held) but an output is not finite"),
    ],
)
def test_fmu_driver_catches_a_broken_step(
    fmus: dict[str, Fmu],
    fmu_asan_built: dict[str, tuple[Path, Path]],
    sabotage: int,
    message: str,
) -> None:
    fmu = fmus["cylinder"]
    _, so = fmu_asan_built["cylinder"]
    exe = compile_fmu_driver(fmu, True, fmu.folder / "tree_asan", sabotage)
    (run,) = run_parallel([[exe, "1", "3000", so]], env=sanitizer_env())
    assert run.returncode == 1 and not reports(run.stderr), run.stderr[-2000:]
    assert message in run.stderr and run.counts()["violations"] > 0, run.stderr[-2000:]


CONTROL_BUGS = {
    "asan": {"ok": False, "overflow": True, "leak": True, "signed": True},
    "valgrind": {"ok": False, "overflow": True, "uninit": True, "leak": True},
}


@pytest.mark.parametrize("tool", list(CONTROL_BUGS))
def test_harness_catches_memory_errors(tmp_path: Path, tool: str) -> None:
    """tests/c/harness_control.c: each deliberate bug gives a non-zero exit and a report."""
    vg = valgrind()
    if tool == "valgrind" and vg is None:
        pytest.skip("valgrind is not installed")
    exe = tmp_path / f"control_{tool}"
    sanitized = tool == "asan"
    config = CConfig(optimize=("-O0",), warnings=("-Wall", "-Werror"))
    extra = list(SANITIZE_FLAGS) if sanitized else ["-g"]
    build_executable([DRIVERS / "harness_control.c"], exe, config, extra)
    modes = list(CONTROL_BUGS[tool])
    prefix = [] if sanitized else [str(vg), "-q", *VALGRIND_FLAGS]
    runs = run_parallel([[*prefix, exe, mode] for mode in modes], env=sanitizer_env())
    for mode, run in zip(modes, runs, strict=True):
        bug = CONTROL_BUGS[tool][mode]
        assert (run.returncode != 0) == bug, (mode, run.returncode, run.stderr[-2000:])
        assert bool(reports(run.stderr)) == bug, (mode, run.stderr[-2000:])
