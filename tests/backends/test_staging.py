"""``compile --out``: nothing hidden, nothing half-written (issue 12, item 5).

A bad ``--out`` is one line and exit 2 with the path untouched; many commits racing for one
``--out`` leave one complete output and no debris, and readers never see a partial or missing
one; SIGTERM and SIGINT during gcc remove the staging folder; outputs get the user's umask.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from itasc_spec.backends import staging
from itasc_spec.errors import SpecError
from tests.conftest import CYLINDER_SPEC, ROOT, run_cli

FILES = ("a.txt", "b.txt", "manifest.json")  # what each racing writer puts in its folder


def _one_line_refusal(proc: subprocess.CompletedProcess[str], *words: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_out_naming_a_file_is_refused_and_the_file_untouched(tmp_path: Path) -> None:
    target = tmp_path / "precious.txt"
    target.write_text("do not touch\n")
    os.chmod(target, 0o640)
    before = target.stat()
    proc = run_cli("compile", str(CYLINDER_SPEC), "--target", "casadi", "--out", str(target))
    _one_line_refusal(proc, str(target), "existing file", "valid:")
    after = target.stat()
    assert target.read_text() == "do not touch\n"
    assert (after.st_ino, after.st_mode, after.st_mtime_ns) == (
        before.st_ino,
        before.st_mode,
        before.st_mtime_ns,
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["precious.txt"]  # no debris


def test_out_below_a_file_is_refused(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    out = blocker / "sub" / "gen"
    proc = run_cli("compile", str(CYLINDER_SPEC), "--target", "c", "--out", str(out))
    _one_line_refusal(proc, str(blocker), "is a file")
    assert blocker.read_text() == "x" and sorted(p.name for p in tmp_path.iterdir()) == ["file"]


def test_out_holding_other_files_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.md").write_text("mine")
    proc = run_cli("compile", str(CYLINDER_SPEC), "--out", str(out))
    _one_line_refusal(proc, "not a compiler output")
    assert [p.name for p in out.iterdir()] == ["notes.md"]


def test_out_that_cannot_be_created_is_one_line(tmp_path: Path) -> None:
    too_long = tmp_path / ("x" * 300) / "gen"  # ENAMETOOLONG, for root too
    proc = run_cli("compile", str(CYLINDER_SPEC), "--out", str(too_long))
    _one_line_refusal(proc, "File name too long")
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    try:
        if not os.access(locked, os.W_OK):  # not as root
            proc = run_cli("compile", str(CYLINDER_SPEC), "--out", str(locked / "gen"))
            _one_line_refusal(proc, "cannot be created", "Permission denied")
    finally:
        locked.chmod(0o700)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["locked"]


def test_symlink_out_replaces_the_folder_it_names(tmp_path: Path) -> None:
    real = tmp_path / "real"
    link = tmp_path / "link"
    link.symlink_to(real.name)
    real.mkdir()
    with staging.staged_dir(link) as tmp:
        (tmp / "manifest.json").write_text("{}")
    assert link.is_symlink() and (real / "manifest.json").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_outputs_get_the_umask(tmp_path: Path, mask: int) -> None:
    out = tmp_path / "gen"
    old = os.umask(mask)
    try:
        with staging.staged_dir(out) as tmp:
            (tmp / "manifest.json").write_text("{}")
            (tmp / "sub").mkdir()
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o777 & ~mask
    assert stat.S_IMODE((out / "sub").stat().st_mode) == 0o777 & ~mask
    assert stat.S_IMODE((out / "manifest.json").stat().st_mode) == 0o666 & ~mask


def test_compiled_library_gets_the_umask(tmp_path: Path) -> None:
    out = tmp_path / "c"
    cmd = [sys.executable, str(ROOT / "cli.py"), "compile", str(CYLINDER_SPEC), "--target", "c"]
    proc = subprocess.run(
        [*cmd, "--out", str(out)],
        capture_output=True,
        text=True,
        umask=0o027,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    modes = {p.name: stat.S_IMODE(p.stat().st_mode) for p in out.iterdir()}
    assert stat.S_IMODE(out.stat().st_mode) == 0o750
    assert modes["libcylinder_lwr.so"] == 0o750 and modes["cylinder_lwr.c"] == 0o640, modes


def test_an_error_while_staging_leaves_the_previous_output(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    with staging.staged_dir(out) as tmp:
        (tmp / "manifest.json").write_text("first")
    with pytest.raises(RuntimeError), staging.staged_dir(out) as tmp:
        (tmp / "manifest.json").write_text("second")
        raise RuntimeError("the build failed")
    assert (out / "manifest.json").read_text() == "first"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]


def test_check_out_refusals_are_spec_errors(tmp_path: Path) -> None:
    (tmp_path / "f").write_text("")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    for bad in ("f", "f/x", "dangling"):
        with pytest.raises(SpecError) as info:
            staging.check_out(tmp_path / bad)
        assert "\n" not in info.value.one_line()
    assert staging.check_out(tmp_path / "new") == tmp_path / "new"


# --- many writers, one --out --------------------------------------------------------------------


def _writer(out: str, token: str, commits: int, exchange: bool) -> None:
    if not exchange:  # the flock fallback, as on a file system without RENAME_EXCHANGE
        staging._renameat2 = lambda src, dst, flags: False  # type: ignore[assignment]
    for k in range(commits):
        with staging.staged_dir(out) as tmp:
            for name in FILES:
                (tmp / name).write_text(f"{token}-{k}\n" * 200)


def _reader(out: str, seconds: float, queue: multiprocessing.Queue) -> None:  # type: ignore[type-arg]
    """Reads ``out`` over and over; reports every view that is missing or mixed."""
    bad, seen = [], 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)  # one folder, even if swapped now
        except FileNotFoundError:
            bad.append("missing")
            continue
        try:
            texts = []
            for name in FILES:
                f = os.open(name, os.O_RDONLY, dir_fd=fd)
                texts.append(os.read(f, 1 << 20).decode())
                os.close(f)
            seen += 1
            if len(set(texts)) != 1 or texts[0].count("\n") != 200:
                bad.append("mixed or partial")
        except FileNotFoundError:
            pass  # the folder was swapped out and removed while read: not a view of out
        finally:
            os.close(fd)
    queue.put((seen, bad[:5], len(bad)))


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "flock"])
def test_racing_commits_leave_one_complete_output(tmp_path: Path, exchange: bool) -> None:
    out = tmp_path / "gen"
    writers, commits = 12, 25
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_writer, args=(str(out), f"w{i}", commits, exchange))
        for i in range(writers)
    ]
    with staging.staged_dir(out) as tmp:  # out exists, as most commits will find it
        for name in FILES:
            (tmp / name).write_text("w-1\n" * 200)
    reader = ctx.Process(target=_reader, args=(str(out), 3.0, queue))
    if exchange:
        reader.start()
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0] * writers
    texts = {(out / name).read_text() for name in FILES}
    assert len(texts) == 1 and next(iter(texts)).endswith(f"-{commits - 1}\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]  # no staging, no old folders
    assert sorted(p.name for p in out.iterdir()) == sorted(FILES)
    if exchange:
        reader.join(60)
        seen, examples, n_bad = queue.get(timeout=10)
        assert seen > 100 and n_bad == 0, (seen, n_bad, examples)


def test_concurrent_cli_compiles_to_one_out(tmp_path: Path) -> None:
    out = tmp_path / "gen"
    cmd = [sys.executable, str(ROOT / "cli.py"), "compile", str(CYLINDER_SPEC), "--out", str(out)]
    procs = [
        subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for _ in range(4)
    ]
    results = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0] * 4, [err for _, err in results]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"]
    assert sorted(p.name for p in out.iterdir()) == ["cylinder_lwr.casadi", "manifest.json"]


# --- signals during gcc -------------------------------------------------------------------------


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(c) for c in text.split()]


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_during_gcc_removes_the_staging_folder(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    if not Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists():
        pytest.skip("needs /proc/PID/task/TID/children to see when gcc runs")
    out = tmp_path / "gen"
    with staging.staged_dir(out) as tmp:
        (tmp / "manifest.json").write_text("previous")
    cmd = [sys.executable, str(ROOT / "cli.py"), "compile", str(CYLINDER_SPEC), "--target", "c"]
    proc = subprocess.Popen([*cmd, "--out", str(out)], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    gcc: list[int] = []
    while not gcc and proc.poll() is None and time.monotonic() < deadline:
        gcc = _children(proc.pid)  # the compiler processes (the only children it starts)
        time.sleep(0.005)
    assert gcc, "gcc was never seen running"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "Traceback" not in err, err
    assert all(not Path(f"/proc/{pid}").exists() for pid in gcc), "a compiler outlived the CLI"
    time.sleep(0.2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gen"], list(tmp_path.iterdir())
    assert [p.name for p in out.iterdir()] == ["manifest.json"]
    assert (out / "manifest.json").read_text() == "previous"
