"""Safe file output: atomic writes and one writer per output directory.

Every file a kill could leave half-written (checkpoints, config, metrics summaries, campaign manifests and
chunks, figure data) is written to a temporary name in the same directory and moved into place with
``os.replace``, which is atomic on POSIX and Windows: a reader sees the old file or the new one, never a
part. A process killed mid-write leaves at most a ``*.tmp-PID`` file; the next writer that takes the
directory's lock removes such leftovers (:func:`remove_stale_temporaries`).

A :class:`DirectoryLock` makes a run or campaign directory single-writer: it holds an OS-level lock
(``filelock``, i.e. ``fcntl.flock`` on POSIX) on ``DIR/.navsim.lock`` and writes the holder's pid to
``DIR/.navsim.lock.pid``. The operating system releases the lock when its process dies, however it dies, so
a lock left by a killed process never blocks the next run.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterator
from pathlib import Path

from navsim.errors import NavsimError

__all__ = ["DirectoryLock", "DirectoryLockedError", "atomic_path", "atomic_write_bytes", "atomic_write_text",
           "remove_stale_temporaries", "temporary_name", "LOCK_NAME"]

LOCK_NAME = ".navsim.lock"
_TEMPORARY_NAME = re.compile(r"\.tmp-(\d+)(\.[^.]*)?$")


class DirectoryLockedError(NavsimError):
    """Another live process is writing to this directory."""


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success move it onto ``path`` atomically.

    On an exception the temporary file is removed and ``path`` is left as it was. The temporary name keeps
    the final suffix (``name.tmp-PID.npz``) because some writers (``np.savez``, matplotlib) choose the
    format from it.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_name(path)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def temporary_name(path: Path, pid: int | None = None) -> Path:
    """The temporary name :func:`atomic_path` writes ``path`` under: ``stem.tmp-PID.suffix``."""
    return path.with_name(f"{path.stem}.tmp-{os.getpid() if pid is None else pid}{path.suffix}")


def remove_stale_temporaries(directory: str | os.PathLike[str]) -> list[Path]:
    """Remove the ``*.tmp-PID`` files other processes left under ``directory``; return what was removed.

    Call it only while holding the directory's :class:`DirectoryLock`: every other writer is then dead, so
    its temporaries can never be moved into place. This process's own temporaries are kept.
    """
    removed: list[Path] = []
    own = os.getpid()
    for path in Path(directory).rglob("*.tmp-*"):
        match = _TEMPORARY_NAME.search(path.name)
        if match is None or int(match.group(1)) == own or not path.is_file():
            continue
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
            removed.append(path)
    return removed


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


class DirectoryLock:
    """Exclusive, non-blocking writer lock on a directory (created if missing).

    ``with DirectoryLock(run_dir, what="run directory"):`` raises :class:`DirectoryLockedError` naming the
    holder's pid when another live process holds it. Re-entrant within one process is not supported.
    """

    def __init__(self, directory: str | os.PathLike[str], what: str = "directory"):
        self.directory = Path(directory)
        self.what = what
        self._lock = None

    @property
    def lock_path(self) -> Path:
        return self.directory / LOCK_NAME

    @property
    def pid_path(self) -> Path:
        return self.directory / (LOCK_NAME + ".pid")

    def acquire(self) -> DirectoryLock:
        import filelock

        self.directory.mkdir(parents=True, exist_ok=True)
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
        self._lock = lock
        with contextlib.suppress(OSError):
            atomic_write_text(self.pid_path, f"{os.getpid()}\n")
        remove_stale_temporaries(self.directory)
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
