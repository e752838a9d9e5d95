"""Writing outputs so that nothing is ever left half-written, whatever stops the run.

Every output file of the toolkit goes through :func:`write_atomic`: the content is
written to a temporary file in the target's directory (``.NAME.PID.XXXX.tmp``), made
readable (0644; ``mkstemp`` creates 0600), and renamed into place with ``os.replace`` —
atomic on POSIX. If anything fails, the temporary file is removed and the target is
untouched; an ``OSError`` (disk full, read-only file system, permission denied, ...)
becomes one :class:`~synthesis.errors.OutputError` naming the file and the cause (for
a full disk, the free space). A temporary file that a killed process left behind
(its PID is not running) is removed by the next write of the same file.

Output *directories* (``synthesis design --out DIR``) are staged in a hidden
:class:`PartialDir` beside ``DIR`` (``.DIR.partial-PID-XXXX``), which its run holds
locked (``flock``) until it is published or removed. A partial directory whose run is
dead — killed by SIGKILL, which no handler sees — is recognised by its free lock and
removed by the next run into the same ``DIR`` (or, if the run died while publishing,
its publication is completed); a live run's is never touched.

:func:`signals_as_exceptions` turns SIGTERM and SIGHUP (and SIGINT) into
:class:`~synthesis.errors.Interrupted`, a ``KeyboardInterrupt``, so that the clean-up
written for Ctrl-C runs for them too; :func:`publish_files` defers them while it moves
files into place, so that a publication is never cut in half by a signal.

>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_text(d / "a.txt", "hello").read_text()
'hello'
"""
from __future__ import annotations

import errno as _errno
import json
import os
import shutil
import signal
import tempfile
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Callable, Iterable

from .errors import ConcurrentRunError, Interrupted, OutputError

try:  # POSIX; elsewhere liveness falls back to the PID alone
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

FILE_MODE = 0o644
#: The file a partial directory holds while it is being published (the plan, for a roll-forward).
PUBLISH_MARKER = ".publishing.json"


# -- the one writer ------------------------------------------------------------------------
def write_atomic(path, write: Callable[[Path], None], *, mode: int = FILE_MODE, make_dirs: bool = True,
                 durable: bool = False) -> Path:
    """Call ``write(tmp_path)`` on a temporary file beside ``path``, then rename it to ``path``.

    ``durable``: also ``fsync`` the file and its directory, so that the rename survives a
    power cut (used for checkpoints). An ``OSError`` raises :class:`OutputError`.
    """
    return write_atomic_many([(path, write)], mode=mode, make_dirs=make_dirs, durable=durable)[0]


def write_atomic_many(items, *, mode: int = FILE_MODE, make_dirs: bool = True, durable: bool = False) -> list[Path]:
    """:func:`write_atomic` for several files that belong together (``items``: ``(path, write)``):
    every file is written to its temporary file first, and only when all of them are written
    are they renamed into place, so that a failure (a full disk) replaces none of them."""
    items = [(Path(p), w) for p, w in items]
    temps: list[str] = []
    path = items[0][0] if items else Path(".")
    try:
        for path, write in items:
            parent = path.parent if str(path.parent) else Path(".")
            if make_dirs:
                parent.mkdir(parents=True, exist_ok=True)
            remove_stale_temps(parent, path.name)
            fd, tmp = tempfile.mkstemp(dir=parent, prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp")
            os.close(fd)
            temps.append(tmp)
            write(Path(tmp))
            os.chmod(tmp, mode)
            if durable:
                _fsync(tmp)
        for k, (path, _) in enumerate(items):
            os.replace(temps[k], path)
            temps[k] = ""
            if durable:
                _fsync(path.parent if str(path.parent) else Path("."), directory=True)
    except OSError as exc:
        raise output_error(path, exc) from exc
    finally:
        for tmp in temps:
            if tmp:
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
    return [p for p, _ in items]


def write_text(path, text: str, **kw) -> Path:
    """Write UTF-8 text (newlines as given) atomically."""
    return write_atomic(path, lambda p: p.write_text(text, encoding="utf-8", newline=""), **kw)


def write_bytes(path, data: bytes, **kw) -> Path:
    """Write bytes atomically."""
    return write_atomic(path, lambda p: p.write_bytes(data), **kw)


def _fsync(path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def human_bytes(n: float) -> str:
    """``1536`` -> ``'1.5 KiB'``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB"):
        if abs(n) < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n:.1f} TiB"  # pragma: no cover


_CAUSES = {
    _errno.ENOSPC: "no space left on device",
    _errno.EDQUOT: "disk quota exceeded",
    _errno.EROFS: "read-only file system",
    _errno.EACCES: "permission denied",
    _errno.EPERM: "operation not permitted",
    _errno.EFBIG: "file too large",
}
_FIXES = {
    _errno.ENOSPC: "free some space or write elsewhere",
    _errno.EDQUOT: "free some space or write elsewhere",
    _errno.EROFS: "write to a writable file system",
    _errno.EACCES: "write to a directory you may write to",
    _errno.EPERM: "write to a directory you may write to",
}


def os_error_cause(exc: OSError, path=None) -> str:
    """What an ``OSError`` says, in words and with its errno name (``no space left on device
    (12.0 KiB free of 1.0 MiB) [ENOSPC]``); for a full disk, the free space where ``path`` is."""
    code = exc.errno
    cause = _CAUSES.get(code) or (exc.strerror or type(exc).__name__).lower()
    if code in (_errno.ENOSPC, _errno.EDQUOT) and path is not None:
        path = Path(path)
        where = next((p for p in (path.parent, *path.parents) if p.exists()), Path("."))
        try:
            usage = shutil.disk_usage(where)
            cause += f" ({human_bytes(usage.free)} free of {human_bytes(usage.total)})"
        except OSError:  # pragma: no cover
            pass
    name = _errno.errorcode.get(code, "") if code is not None else ""
    return f"{cause} [{name}]" if name else cause


def output_error(path, exc: OSError) -> OutputError:
    """One-line :class:`OutputError` for an ``OSError`` met while writing ``path``: the file,
    the cause (for a full disk, the free space left on that file system) and what to do."""
    path = Path(path)
    fix = _FIXES.get(exc.errno, "check the path and try again")
    return OutputError(f"cannot write {str(path)!r}: {os_error_cause(exc, path)}; {fix}", path=path, errno=exc.errno)


# -- liveness and locks ------------------------------------------------------------------------
def pid_alive(pid: int) -> bool:
    """Whether a process with this PID runs on this machine (another user's counts)."""
    if pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    except OSError:  # pragma: no cover
        return False
    return True


def _pid_after(name: str, prefix: str) -> int | None:
    """The PID in ``name`` = ``prefix`` + PID + ``-`` + anything, or None (another name)."""
    pid, sep, _ = name[len(prefix):].partition("-")
    return int(pid) if sep and pid.isdigit() else None


def _temp_pid(entry: str) -> int | None:
    """The writer's PID in a temporary file name ``.NAME.PID.XXXX.tmp`` of :func:`write_atomic`, or None."""
    if not (entry.startswith(".") and entry.endswith(".tmp")):
        return None
    parts = entry[: -len(".tmp")].rsplit(".", 2)
    return int(parts[1]) if len(parts) == 3 and parts[1].isdigit() else None


def remove_stale_temps(directory, name: str | None = None) -> list[Path]:
    """Remove the temporary files of :func:`write_atomic` in ``directory`` (of the file ``name``,
    or of any file) whose writer is dead; returns them."""
    removed = []
    try:
        entries = os.listdir(directory)
    except OSError:
        return removed
    for entry in entries:
        if name is not None and not entry.startswith(f".{name}."):
            continue
        pid = _temp_pid(entry)
        if pid is None or pid_alive(pid):
            continue
        try:
            os.unlink(Path(directory) / entry)
            removed.append(Path(directory) / entry)
        except OSError:
            pass
    return removed


def _open_dir(path) -> int:
    return os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))


def _flock(fd: int, blocking: bool) -> bool:
    """Take an exclusive ``flock`` on ``fd``; False when another holds it (only when not ``blocking``)."""
    if fcntl is None:  # pragma: no cover
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if blocking else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    except OSError as exc:  # a file system without flock: fall back to the PID checks
        if exc.errno in (_errno.ENOLCK, _errno.EINVAL, _errno.ENOTSUP, _errno.EOPNOTSUPP):
            return True
        raise
    return True


def lock_is_free(path) -> bool:
    """Whether nobody holds an exclusive lock on the directory ``path`` (False if it vanished)."""
    try:
        fd = _open_dir(path)
    except OSError:
        return False
    try:
        return _flock(fd, blocking=False)
    except OSError:  # cannot tell: treat it as held, so that nothing live is ever removed
        return False
    finally:
        os.close(fd)


@contextmanager
def locked_directory(path, *, blocking: bool = True, what: str = "run"):
    """Hold an exclusive lock on the directory ``path`` (created if missing) for the block.

    Not ``blocking``: :class:`ConcurrentRunError` when another process holds it. The lock
    is checked to be on the directory that ``path`` still names after it was taken (one
    that was removed and made anew while we waited is taken again).
    """
    path = Path(path)
    while True:
        try:
            path.mkdir(parents=True, exist_ok=True)
            fd = _open_dir(path)
        except OSError as exc:
            raise output_error(path, exc) from exc
        try:
            if not _flock(fd, blocking):
                raise ConcurrentRunError(f"{str(path)!r} is in use by another {what}; wait for it to finish "
                                         "or write elsewhere")
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
        except BaseException:
            os.close(fd)
            raise
        if same:
            break
        os.close(fd)
    try:
        yield path
    finally:
        os.close(fd)


# -- signals ----------------------------------------------------------------------------------
class _SignalState:
    """Process-wide, as signals are: whether one was raised already, and what came while deferred."""

    raised = False
    deferring = 0
    pending: int | None = None


_SIG = _SignalState()
SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


def _on_signal(signum, frame):
    if _SIG.raised:  # a second signal while the first one's clean-up runs: let it finish
        return
    if _SIG.deferring:
        if _SIG.pending is None:
            _SIG.pending = signum
        return
    _SIG.raised = True
    raise Interrupted(signum)


@contextmanager
def signals_as_exceptions(signals: Iterable[int] = SIGNALS):
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (once; a second
    signal during the clean-up is ignored). Outside the main thread, does nothing."""
    try:
        previous = {s: signal.signal(s, _on_signal) for s in signals}
    except ValueError:  # not the main thread
        yield
        return
    _SIG.raised, _SIG.pending = False, None
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        _SIG.raised, _SIG.pending = False, None


@contextmanager
def deferred_signals():
    """Hold back the signals of :func:`signals_as_exceptions` for the block; raise after it."""
    _SIG.deferring += 1
    try:
        yield
    finally:
        _SIG.deferring -= 1
    if not _SIG.deferring and _SIG.pending is not None and not _SIG.raised:
        signum, _SIG.pending = _SIG.pending, None
        _SIG.raised = True
        raise Interrupted(signum)


# -- output directories ------------------------------------------------------------------------
def _move(src: Path, dst: Path) -> None:
    if src.is_dir() and not src.is_symlink():
        if dst.is_dir() and not dst.is_symlink():
            shutil.rmtree(dst)
        os.rename(src, dst)
    else:
        os.replace(src, dst)


def _run_plan(tmp: Path, out: Path, order: list[str], remove: list[str], moved: list | None = None) -> None:
    for n in order:
        if os.path.lexists(tmp / n):
            _move(tmp / n, out / n)
            if moved is not None:
                moved.append(n)
    for n in remove:
        if "/" not in n and "\\" not in n and n not in order and (out / n).is_file():
            (out / n).unlink()


def publish_files(tmp: Path, out: Path, order: list[str], remove: Iterable[str] = ()) -> None:
    """Move ``tmp``'s entries ``order`` into the existing directory ``out`` in that order, then
    delete ``remove`` (file names in ``out``), then ``tmp`` itself.

    The plan is first written into ``tmp`` (:data:`PUBLISH_MARKER`), so that if the process
    is killed half-way the next run completes it (:meth:`PartialDir.remove_stale`). Call it
    within :func:`deferred_signals`, so that no signal cuts it in half.
    """
    tmp, out = Path(tmp), Path(out)
    write_text(tmp / PUBLISH_MARKER, json.dumps({"order": list(order), "remove": list(remove)}), make_dirs=False)
    moved: list[str] = []
    try:
        _run_plan(tmp, out, list(order), list(remove), moved)
    except OSError as exc:
        if not moved:  # nothing changed in ``out``: nothing for a later run to complete
            os.unlink(tmp / PUBLISH_MARKER)
        name = Path(exc.filename).name if exc.filename else ""
        raise output_error(out / name, exc) from exc
    os.unlink(tmp / PUBLISH_MARKER)
    tmp.rmdir()


class PartialDir:
    """The hidden directory beside ``target`` in which one run stages its outputs.

    Named ``.TARGET.partial-PID-XXXX`` and held locked (``flock``) by its run while it
    lives; :meth:`create` first removes the partial directories of dead runs.
    """

    def __init__(self, target: Path, path: Path, fd: int):
        self.target, self.path, self._fd = target, path, fd

    @staticmethod
    def prefix(target: Path) -> str:
        return f".{target.name or 'out'}.partial-"

    @classmethod
    def create(cls, target) -> "PartialDir":
        target = Path(target)
        parent = target.parent if str(target.parent) else Path(".")
        cls.remove_stale(target)
        path = fd = None
        try:
            path = Path(tempfile.mkdtemp(prefix=f"{cls.prefix(target)}{os.getpid()}-", dir=parent))
            os.chmod(path, 0o755)
            fd = _open_dir(path)
            _flock(fd, blocking=False)  # a fresh name: nobody else can hold it
        except OSError as exc:
            if fd is not None:
                os.close(fd)
            if path is not None:
                shutil.rmtree(path, ignore_errors=True)
            raise output_error(target, exc) from exc
        except BaseException:
            if path is not None:
                shutil.rmtree(path, ignore_errors=True)
            raise
        return cls(target, path, fd)

    @classmethod
    def stale(cls, target) -> list[Path]:
        """The partial directories of ``target`` whose run is dead (no live PID, lock free)."""
        target = Path(target)
        parent = target.parent if str(target.parent) else Path(".")
        pre = cls.prefix(target)
        try:
            entries = sorted(os.listdir(parent))
        except OSError:
            return []
        out = []
        for entry in entries:
            p = parent / entry
            if not entry.startswith(pre) or not p.is_dir() or p.is_symlink():
                continue
            pid = _pid_after(entry, pre)
            if pid is not None and pid_alive(pid):
                continue
            if lock_is_free(p):
                out.append(p)
        return out

    @classmethod
    def remove_stale(cls, target, *, parent_locked: bool = False) -> list[Path]:
        """Remove the partial directories of dead runs into ``target`` (under the lock of its
        parent directory, which the caller may hold already); one that died while publishing
        has its publication completed first. Returns them."""
        target = Path(target)
        if not cls.stale(target):
            return []
        parent = target.parent if str(target.parent) else Path(".")
        with (nullcontext() if parent_locked else locked_directory(parent)):
            gone = cls.stale(target)
            for p in gone:
                plan = p / PUBLISH_MARKER
                if plan.is_file() and target.is_dir():
                    try:
                        doc = json.loads(plan.read_text(encoding="utf-8"))
                        _run_plan(p, target, [str(n) for n in doc["order"]], [str(n) for n in doc["remove"]])
                    except (OSError, ValueError, KeyError, TypeError):
                        pass
                shutil.rmtree(p, ignore_errors=True)
        return gone

    def close(self) -> None:
        """Release the lock and remove the directory if it is still there (not published)."""
        if self._fd is None:
            return
        try:
            if self.path.is_dir() and not (self.path / PUBLISH_MARKER).exists():
                shutil.rmtree(self.path, ignore_errors=True)
        finally:
            os.close(self._fd)
            self._fd = None


__all__ = ["write_atomic", "write_atomic_many", "write_text", "write_bytes", "output_error", "os_error_cause",
           "human_bytes", "FILE_MODE",
           "pid_alive", "remove_stale_temps", "lock_is_free", "locked_directory", "signals_as_exceptions",
           "deferred_signals", "publish_files", "PartialDir", "PUBLISH_MARKER", "SIGNALS"]
