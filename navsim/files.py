"""Safe file output: atomic writes and one writer per output directory.

Every file a kill could leave half-written (checkpoints, config, metrics summaries, campaign manifests and
chunks, figure data) is written to a temporary name in the same directory and moved into place with
``os.replace``, which is atomic on POSIX and Windows: a reader sees the old file or the new one, never a
part. A process killed mid-write leaves at most a ``*.tmp-PID`` file; the next writer that takes the
directory's lock, once it has accepted the directory as navsim's own, removes such leftovers of the names its
layout writes (:func:`remove_stale_temporaries`). A target that exists and is not a regular file (a FIFO, a
device, a directory, a symbolic link) is refused (:class:`OutputError`); a write that fails (a full disk, a
read-only directory) is an :class:`OutputWriteError` naming the file, and the file is left as it was.

A :class:`DirectoryLock` makes a run or campaign directory single-writer: it holds an OS-level lock
(``filelock``, i.e. ``fcntl.flock`` on POSIX) on ``DIR/.navsim.lock`` and writes the holder's pid to
``DIR/.navsim.lock.pid``. The operating system releases the lock when its process dies, however it dies, so
a lock left by a killed process never blocks the next run. The marker, the layouts and the clearing of a
directory navsim made are in :mod:`navsim.output_dirs`; see docs/output_safety.md.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Protocol

from navsim.errors import NavsimError

__all__ = ["BOOKKEEPING_NAMES", "DirectoryLock", "DirectoryLockedError", "LOCK_NAME", "MARKER_NAME", "OutputError",
           "OutputWriteError", "WrittenNames", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "check_not_input", "check_output_file", "directory_entries", "remove_stale_temporaries", "temporary_name",
           "temporary_of", "write_failed"]

LOCK_NAME = ".navsim.lock"
PID_NAME = LOCK_NAME + ".pid"
#: the marker file navsim writes in every output directory it makes (:mod:`navsim.output_dirs`)
MARKER_NAME = ".navsim-dir.json"
#: names in every navsim directory: the lock, its pid file and the marker
BOOKKEEPING_NAMES = (LOCK_NAME, PID_NAME, MARKER_NAME)
_TEMPORARY_NAME = re.compile(r"^(.*)\.tmp-(\d+)(\.[^.]*)?$")


class WrittenNames(Protocol):
    """The names one kind of output directory holds (:class:`navsim.output_dirs.Layout`)."""

    def matches(self, relative: str) -> bool: ...

    def is_subdirectory(self, name: str) -> bool: ...

    def is_nested(self, name: str) -> bool: ...


class DirectoryLockedError(NavsimError):
    """Another live process is writing to this directory."""


class OutputError(NavsimError):
    """An output navsim refuses to write: a special file, one of the command's inputs, or a directory it did not
    make."""


class OutputWriteError(OutputError, OSError):
    """A write that failed (a full disk, a read-only or unwritable directory); the target is left as it was."""


def write_failed(path: str | os.PathLike[str], exc: OSError, action: str = "cannot write") -> OutputWriteError:
    """The one-line error for an OSError while writing ``path``: ``PATH: cannot write (No space left on device)``."""
    reason = exc.strerror or (os.strerror(exc.errno) if exc.errno else type(exc).__name__)
    code = errno.errorcode.get(exc.errno or 0)
    return OutputWriteError(f"{path}: {action} ({reason}{', ' + code if code else ''}); nothing was replaced")


def _kind_of(mode: int) -> str:
    for test, name in ((stat.S_ISLNK, "symbolic link"), (stat.S_ISDIR, "directory"), (stat.S_ISFIFO, "FIFO"),
                       (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISSOCK, "socket")):
        if test(mode):
            return name
    return "special file"


def check_output_file(path: str | os.PathLike[str], what: str = "output file") -> Path:
    """``path`` as a Path when it is missing or a regular file; else :class:`OutputError` (a FIFO, a device, a
    directory or a symbolic link is never replaced)."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise write_failed(path, exc, "cannot inspect the output") from None
    if not stat.S_ISREG(mode):
        raise OutputError(f"{path}: is a {_kind_of(mode)}, not a regular file; navsim writes a {what} only as a "
                          f"regular file (written whole, then moved into place): give another path")
    return path


def check_not_input(output: str | os.PathLike[str], inputs: Iterable[str | os.PathLike[str] | None],
                    what: str = "output") -> None:
    """:class:`OutputError` when ``output`` is one of ``inputs`` (the same file or directory, by inode or by
    resolved path): a command never writes over what it reads."""
    out = Path(output)
    for given in inputs:
        if given is None:
            continue
        source = Path(given)
        same = False
        with contextlib.suppress(OSError):
            same = out.exists() and source.exists() and os.path.samefile(out, source)
        if same or out.resolve() == source.resolve():
            raise OutputError(f"{out}: the {what} is also an input of this command ({source}); write it elsewhere")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path`` atomically.

    On an exception the temporary file is removed and ``path`` is left as it was; an OSError (a full disk, a
    read-only directory) becomes :class:`OutputWriteError` naming ``path``. A ``path`` that exists and is not a
    regular file is refused first (:func:`check_output_file`). The temporary name keeps the final suffix
    (``name.tmp-PID.npz``) because some writers (``np.savez``, matplotlib) choose the format from it.
    """
    path = check_output_file(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(path.parent, exc, "cannot create the directory") from None
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    except OutputError:
        raise
    except OSError as exc:
        raise write_failed(path, exc) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def temporary_name(path: Path, pid: int | None = None) -> Path:
    """The temporary name :func:`atomic_path` writes ``path`` under: ``stem.tmp-PID.suffix``."""
    return path.with_name(f"{path.stem}.tmp-{os.getpid() if pid is None else pid}{path.suffix}")


def temporary_of(name: str) -> tuple[str, int] | None:
    """(the name a temporary ``name`` stands for, its writer's pid), or None when ``name`` is not a temporary."""
    match = _TEMPORARY_NAME.match(name)
    if match is None:
        return None
    return match.group(1) + (match.group(3) or ""), int(match.group(2))


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (flushed to disk before the rename)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


# ------------------------------------------------------------------ stale temporaries
def directory_entries(directory: Path) -> list[Path]:
    """The entries of ``directory`` but the lock, its pid file and the marker (none for a missing directory)."""
    try:
        return sorted(p for p in directory.iterdir() if p.name not in BOOKKEEPING_NAMES)
    except FileNotFoundError:
        return []
    except NotADirectoryError:
        raise OutputError(f"{directory}: is a file, not a directory") from None
    except OSError as exc:
        raise write_failed(directory, exc, "cannot list the directory") from None


def remove_stale_temporaries(directory: str | os.PathLike[str], layout: WrittenNames) -> list[Path]:
    """Remove the ``*.tmp-PID`` files other processes left in ``directory`` for names ``layout`` writes; return
    what was removed. Any other file, a temporary of another name included, is kept.

    Call it only while holding the directory's :class:`DirectoryLock`, after the directory was accepted as
    navsim's own: every other writer is then dead, so its temporaries can never be moved into place. This
    process's own temporaries are kept.
    """
    directory = Path(directory)
    removed: list[Path] = []
    own = os.getpid()
    places = [("", directory)] + [(entry.name, entry) for entry in directory_entries(directory)
                                  if entry.is_dir() and not entry.is_symlink() and layout.is_subdirectory(entry.name)
                                  and not layout.is_nested(entry.name)]
    for head, place in places:
        for path in sorted(place.iterdir()):
            temporary = temporary_of(path.name)
            if temporary is None or temporary[1] == own or path.is_symlink() or not path.is_file():
                continue
            if not layout.matches(f"{head}/{temporary[0]}" if head else temporary[0]):
                continue
            with contextlib.suppress(FileNotFoundError):
                path.unlink()
                removed.append(path)
    return removed


class DirectoryLock:
    """Exclusive, non-blocking writer lock on a directory (created if missing).

    ``with DirectoryLock(run_dir, what="run directory", layout=..., check=...):`` raises
    :class:`DirectoryLockedError` naming the holder's pid when another live process holds it. ``check()`` (it
    raises to refuse the directory) runs before anything is created and again under the lock; only then, given a
    ``layout``, are the stale temporaries of its names removed. Without ``layout`` nothing is removed.
    Re-entrant within one process is not supported.
    """

    def __init__(self, directory: str | os.PathLike[str], what: str = "directory", *,
                 layout: WrittenNames | None = None, check: Callable[[], None] | None = None):
        self.directory = Path(directory)
        self.what = what
        self.layout = layout
        self.check = check
        self._lock = None

    @property
    def lock_path(self) -> Path:
        return self.directory / LOCK_NAME

    @property
    def pid_path(self) -> Path:
        return self.directory / PID_NAME

    def _check_lock_file(self) -> None:
        try:
            mode = os.lstat(self.lock_path).st_mode
        except FileNotFoundError:
            return
        except OSError as exc:
            raise write_failed(self.lock_path, exc, "cannot inspect the lock file") from None
        if not stat.S_ISREG(mode):
            raise OutputError(f"{self.lock_path}: the lock file is a {_kind_of(mode)}, not a regular file; navsim "
                              f"takes its lock only on a regular file it creates: remove it and run again")

    def acquire(self) -> DirectoryLock:
        import filelock

        if self.check is not None:
            self.check()  # before anything is created in the directory
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise OutputError(f"{self.directory}: is a file, not a {self.what}") from None
        except OSError as exc:
            raise write_failed(self.directory, exc, "cannot create the directory") from None
        self._check_lock_file()
        lock = filelock.FileLock(str(self.lock_path), timeout=0)
        try:
            lock.acquire()
        except filelock.Timeout:
            holder = "another process"
            with contextlib.suppress(OSError, ValueError):
                holder = f"process {int(self.pid_path.read_text().strip())}"
            raise DirectoryLockedError(
                f"{self.directory}: this {self.what} is in use by {holder}; wait for it to finish or stop it "
                f"(a lock left by a killed process is released by the operating system)") from None
        except OSError as exc:
            raise write_failed(self.lock_path, exc, "cannot create the lock file") from None
        self._lock = lock
        try:
            self._check_lock_file()  # a link made while the lock was taken
            if self.check is not None:
                self.check()  # again: the directory may have changed before the lock was held
            with contextlib.suppress(OSError):
                atomic_write_text(self.pid_path, f"{os.getpid()}\n")
            if self.layout is not None:
                remove_stale_temporaries(self.directory, self.layout)
        except BaseException:
            self.release()
            raise
        return self

    def release(self) -> None:
        if self._lock is not None:
            with contextlib.suppress(OSError):
                self.pid_path.unlink()
            self._lock.release()
            self._lock = None

    def __enter__(self) -> DirectoryLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
