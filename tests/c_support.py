"""What the tests of generated C share: the r = 0 spec variant, sanitizer and valgrind runs."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import itasc_spec
from itasc_spec.model import Model
from reference import numpy_controller as ref
from tests.conftest import CYLINDER_SPEC, ref_problem

# gcc flags of a driver built with AddressSanitizer + UBSan (the first error aborts)
SANITIZE_FLAGS = (
    "-fsanitize=address,undefined",
    "-fno-sanitize-recover=all",
    "-fno-omit-frame-pointer",
    "-g",
)
VALGRIND_FLAGS = ("--error-exitcode=1", "--leak-check=full")
# what sanitizers and valgrind write when they find something
_REPORT = re.compile(
    r"runtime error|Sanitizer|ERROR: |Invalid (read|write)|uninitialised|"
    r"definitely lost|indirectly lost|possibly lost|Mismatched free|Invalid free"
)


def sanitizer_env() -> dict[str, str]:
    """The environment of a sanitized run: leaks detected, stop at the first report."""
    env = dict(os.environ)
    env["ASAN_OPTIONS"] = "detect_leaks=1:halt_on_error=1:detect_stack_use_after_return=1"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1"
    return env


def reports(stderr: str) -> list[str]:
    """The lines of a sanitizer's or valgrind's stderr that report an error."""
    lines = [line for line in stderr.splitlines() if _REPORT.search(line)]
    # valgrind's summary says "ERROR SUMMARY: 0 errors ..." and "definitely lost: 0 bytes" on a
    # clean run; those are not reports
    return [
        line
        for line in lines
        if not re.search(r"ERROR SUMMARY: 0 errors|lost: 0 bytes|All heap blocks were freed", line)
    ]


def valgrind() -> str | None:
    return shutil.which("valgrind")


@dataclass
class Run:
    cmd: tuple[str, ...]
    returncode: int
    stdout: str
    stderr: str
    seconds: float

    def counts(self) -> dict[str, int]:
        """The driver's ``key value`` summary lines."""
        out: dict[str, int] = {}
        for line in self.stdout.splitlines():
            parts = line.split()
            if len(parts) == 2 and re.fullmatch(r"-?\d+", parts[1]):
                out[parts[0]] = int(parts[1])
        return out


def run_parallel(
    cmds: Sequence[Sequence[str | Path]],
    env: dict[str, str] | None = None,
    timeout: float = 600.0,
    jobs: int | None = None,
) -> list[Run]:
    """Run ``cmds`` (argument lists, no shell), at most ``jobs`` at a time (default: the CPUs)."""
    jobs = jobs or os.cpu_count() or 1
    pending = [tuple(str(a) for a in c) for c in cmds]
    results: dict[int, Run] = {}
    running: list[tuple[int, subprocess.Popen[str], float]] = []
    index = 0
    deadline = time.monotonic() + timeout
    while index < len(pending) or running:
        while index < len(pending) and len(running) < jobs:
            proc = subprocess.Popen(
                pending[index], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
            )
            running.append((index, proc, time.perf_counter()))
            index += 1
        i, proc, start = running.pop(0)
        try:
            out, err = proc.communicate(timeout=max(1.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            err += f"\n(killed after the {timeout} s timeout)"
        results[i] = Run(pending[i], proc.returncode, out, err, time.perf_counter() - start)
    return [results[i] for i in range(len(pending))]


def axis_model(folder: Path) -> Model:
    """The cylinder spec with the cylinder's axis through the tool at nominal_q: r = 0 there."""
    model = itasc_spec.load(CYLINDER_SPEC)
    t_w_o2, _ = ref.robot_pose_jacobian(ref_problem(model), np.array(model.spec.robot.nominal_q))
    x, y = (float(v) for v in t_w_o2[:2, 3])
    text = CYLINDER_SPEC.read_text(encoding="utf-8")
    old = "pose: {xyz: [-1, 0, 0.5], rpy: [0, 0, 0]}"
    assert old in text
    text = text.replace(old, f"pose: {{xyz: [{x!r}, {y!r}, 0.5], rpy: [0, 0, 0]}}")
    text = text.replace("name: cylinder_lwr", "name: cylinder_axis")
    path = folder / "cylinder_axis.yaml"
    path.write_text(text, encoding="utf-8")
    return itasc_spec.load(path)
