"""Write a backend's output into a staging folder beside ``out``; swap it into place when complete.

The swap is one ``renameat2(RENAME_EXCHANGE)`` (or ``RENAME_NOREPLACE`` when ``out`` does not
exist yet): at every moment ``out`` is absent (before the first compile) or one complete
output, never a half-written or missing one, also when several compiles finish at once (the
last swap wins, each loser's folder is removed). Where the kernel or file system cannot
exchange, the old pair of renames runs under an ``flock`` of the parent folder, which makes
concurrent compiles safe among themselves.

``out`` is checked before anything is written: a path that is a file, or has a file as a
parent, or a folder holding files that are not a compiler output (no ``manifest.json``), is a
:class:`~itasc_spec.errors.SpecError` and is left untouched. A previous output is removed with
its manifest.json last. The staging folder is made with ``mkdir(0o777)``, so the output gets
the user's umask. SIGINT, and SIGTERM under the CLI (``itasc_spec.cli.main``), raise in the
main thread and remove the staging folder; the swap and the clean-up run with both signals
blocked.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import os
import secrets
import shutil
import signal
import stat
import threading
from collections.abc import Iterator
from pathlib import Path

from itasc_spec.errors import Location, SpecError

_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_SIGNALS = {signal.SIGINT, signal.SIGTERM}
MANIFEST = "manifest.json"  # every backend writes one: a folder with it is a compiler output
_VALID = "a folder that does not exist yet, an empty one, or a previous output of this compiler"


def _refuse(out: Path, message: str) -> SpecError:
    return SpecError(Location("<command line>"), f"--out {out}", message, _VALID)


def check_out(out: str | Path) -> Path:
    """``out`` as an absolute path (a symbolic link to a folder: that folder), or a SpecError
    if writing there would hide or destroy something that is not a compiler output."""
    path = Path(os.path.abspath(out))
    try:
        return _checked(path)
    except OSError as exc:
        raise _refuse(path, f"cannot be used ({exc.strerror})") from None


def _checked(path: Path) -> Path:
    # one system call per question: concurrent compiles swap folders at ``path`` meanwhile
    if path.is_symlink():
        if not path.exists():
            raise _refuse(path, "is a broken symbolic link")
        path = Path(os.path.realpath(path))
    for parent in reversed(path.parents):
        try:
            is_dir = stat.S_ISDIR(os.stat(parent).st_mode)
        except FileNotFoundError:
            break  # nor any below it
        if not is_dir:
            raise _refuse(path, f"its parent {parent} is a file, not a folder")
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)  # one folder, even if swapped now
    except FileNotFoundError:
        return path
    except NotADirectoryError:
        raise _refuse(path, "names an existing file (left as it is)") from None
    try:
        names = os.listdir(fd)
    finally:
        os.close(fd)
    if names and MANIFEST not in names:
        raise _refuse(path, "is a folder with files that are not a compiler output")
    return path


def _remove_output(folder: Path) -> None:
    """``rm -r folder`` with its manifest.json last, so that a folder being removed never looks
    like one that is not a compiler output."""
    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in sorted(names, key=lambda n: n == MANIFEST):
        path = folder / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
        else:
            with contextlib.suppress(OSError):
                path.unlink()
    with contextlib.suppress(OSError):
        folder.rmdir()


@contextlib.contextmanager
def staged_dir(out: str | Path) -> Iterator[Path]:
    """Yield an empty staging folder beside ``out``; on success it replaces ``out`` at once.

    On any error (or KeyboardInterrupt, SystemExit) the staging folder is removed and ``out``
    is left as it was.
    """
    out = check_out(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = _make_staging(out)
    except OSError as exc:
        raise _refuse(out, f"cannot be created ({exc.strerror})") from None
    try:
        yield tmp
        with _signals_blocked():
            check_out(out)  # again: another process may have put something there meanwhile
            _commit(tmp, out)
    except BaseException:
        with _signals_blocked():
            shutil.rmtree(tmp, ignore_errors=True)
        raise


def _make_staging(out: Path) -> Path:
    """An empty folder ``.NAME.XXXXXXXX.staging`` beside ``out``, mode 0o777 less the umask."""
    for _ in range(100):
        tmp = out.parent / f".{out.name}.{secrets.token_hex(4)}.staging"
        try:
            tmp.mkdir(0o777)
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(errno.EEXIST, "no free staging folder name", str(out.parent))


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """SIGINT and SIGTERM held back (delivered on exit) in the main thread."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``; False if the kernel or file system does not support it;
    OSError (FileExistsError, FileNotFoundError, …) for any other failure."""
    func = getattr(_libc(), "renameat2", None)
    if func is None:
        return False
    if func(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(dst))


_LIBC: list[ctypes.CDLL] = []


def _libc() -> ctypes.CDLL:
    if not _LIBC:
        _LIBC.append(ctypes.CDLL(None, use_errno=True))
    return _LIBC[0]


def _commit(tmp: Path, out: Path) -> None:
    """Put the complete folder ``tmp`` at ``out``; the previous ``out``, if any, is removed."""
    for _ in range(100):
        try:
            if not _renameat2(tmp, out, _RENAME_NOREPLACE):
                break
            return
        except FileExistsError:
            pass
        try:
            if not _renameat2(tmp, out, _RENAME_EXCHANGE):
                break
        except FileNotFoundError:
            continue  # out was removed in between: try the first case again
        _remove_output(tmp)  # it holds the previous output now
        return
    _commit_locked(tmp, out)


def _commit_locked(tmp: Path, out: Path) -> None:
    """The fallback: the previous output moved aside, ``tmp`` renamed, both under an exclusive
    ``flock`` of the parent folder (so only concurrent compiles are kept apart)."""
    fd = os.open(out.parent, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        old = None
        if out.exists():
            old = out.parent / f".{out.name}.{secrets.token_hex(4)}.old"
            out.rename(old)
        tmp.rename(out)
        if old is not None:
            _remove_output(old)
    finally:
        os.close(fd)  # releases the lock
