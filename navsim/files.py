"""Safe file output: atomic writes, one writer per output directory, and directories navsim made.

Every file a kill could leave half-written (checkpoints, config, metrics summaries, campaign manifests and
chunks, figure data) is written to a temporary name in the same directory and moved into place with
``os.replace``, which is atomic on POSIX and Windows: a reader sees the old file or the new one, never a
part. A process killed mid-write leaves at most a ``*.tmp-PID`` file; the next writer that takes the
directory's lock, once it has accepted the directory as navsim's own, removes such leftovers of the names its
layout writes (:func:`remove_stale_temporaries`). A target that exists and is not a regular file (a FIFO, a
device, a directory, a symbolic link) is refused (:class:`OutputError`); a write that fails (a full disk, a
read-only directory) is an :class:`OutputWriteError` naming the file, and the file is left as it was.

Every output directory navsim creates holds a marker, ``.navsim-dir.json`` (:data:`MARKER_NAME`), naming the
kind of directory (:class:`Layout`). Only a directory with that marker (or, made before the marker, one that
its layout recognises and that holds nothing but its layout's names) is ever cleared, and clearing removes only
the layout's own names (:func:`clear_own_files`): any other file is kept and reported. See docs/output_safety.md.

A :class:`DirectoryLock` makes a run or campaign directory single-writer: it holds an OS-level lock
(``filelock``, i.e. ``fcntl.flock`` on POSIX) on ``DIR/.navsim.lock`` and writes the holder's pid to
``DIR/.navsim.lock.pid``. The operating system releases the lock when its process dies, however it dies, so
a lock left by a killed process never blocks the next run.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import stat
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from navsim.errors import NavsimError

__all__ = ["DirectoryLock", "DirectoryLockedError", "Layout", "LOCK_NAME", "MARKER_NAME", "OutputError",
           "OutputWriteError", "atomic_path", "atomic_write_bytes", "atomic_write_text", "check_not_input",
           "check_output_file", "clear_own_files", "describe_entries", "directory_state", "foreign_entries",
           "read_marker", "refuse_unless_accepted", "remove_stale_temporaries", "temporary_name", "temporary_of",
           "unrecognised_entries", "write_failed", "write_marker"]

LOCK_NAME = ".navsim.lock"
PID_NAME = LOCK_NAME + ".pid"
#: the marker file navsim writes in every output directory it makes
MARKER_NAME = ".navsim-dir.json"
MARKER_FORMAT = "navsim-output-directory"
MARKER_VERSION = 1
#: names in every navsim directory: the lock, its pid file and the marker
_BOOKKEEPING = (LOCK_NAME, PID_NAME, MARKER_NAME)
_TEMPORARY_NAME = re.compile(r"^(.*)\.tmp-(\d+)(\.[^.]*)?$")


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


# ------------------------------------------------------------------ directories navsim made
@dataclass(frozen=True)
class Layout:
    """The names navsim writes in one kind of output directory.

    ``files``: glob patterns (``fnmatch``, one per path part, at most ``dir/name``) of the files it writes;
    ``nested``: patterns of subdirectories that hold other navsim outputs (a run's ``campaign-*``), never
    removed; ``recognise``: whether a directory made before the marker existed is this kind (given its path),
    from a file only navsim writes (a run's config.toml, a campaign's manifest.json).
    """

    kind: str
    files: tuple[str, ...]
    nested: tuple[str, ...] = ()
    recognise: Callable[[Path], bool] | None = None

    def matches(self, relative: str) -> bool:
        """Whether ``relative`` (``name`` or ``dir/name``) is one of the layout's files (or a bookkeeping name)."""
        parts = relative.split("/")
        if len(parts) == 1 and parts[0] in _BOOKKEEPING:
            return True
        for pattern in self.files:
            wanted = pattern.split("/")
            if len(wanted) == len(parts) and all(fnmatchcase(a, b) for a, b in zip(parts, wanted, strict=True)):
                return True
        return False

    def matches_or_temporary(self, relative: str) -> bool:
        """:meth:`matches`, or a temporary of such a name (``metrics.tmp-123.csv``)."""
        head, _, name = relative.rpartition("/")
        temporary = temporary_of(name)
        if temporary is not None and self.matches(f"{head}/{temporary[0]}" if head else temporary[0]):
            return True
        return self.matches(relative)

    def subdirectories(self) -> tuple[str, ...]:
        """The subdirectory patterns the layout writes files into (``checkpoints``, ``chunks``)."""
        return tuple(dict.fromkeys(p.split("/")[0] for p in self.files if "/" in p))

    def is_subdirectory(self, name: str) -> bool:
        return any(fnmatchcase(name, d) for d in self.subdirectories())

    def is_nested(self, name: str) -> bool:
        return any(fnmatchcase(name, d) for d in self.nested)


def read_marker(directory: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The marker of ``directory`` (a JSON object naming its ``kind``), or None when it has none (or a damaged one)."""
    path = Path(directory) / MARKER_NAME
    try:
        if not stat.S_ISREG(os.lstat(path).st_mode) or path.stat().st_size > 65536:
            return None
        marker = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    if isinstance(marker, dict) and marker.get("format") == MARKER_FORMAT and isinstance(marker.get("kind"), str):
        return marker
    return None


def write_marker(directory: str | os.PathLike[str], layout: Layout) -> Path:
    """Write ``directory``'s marker naming ``layout.kind`` (kept when it already says so)."""
    marker = read_marker(directory)
    path = Path(directory) / MARKER_NAME
    if marker is not None and marker["kind"] == layout.kind:
        return path
    return atomic_write_text(path, json.dumps({"format": MARKER_FORMAT, "version": MARKER_VERSION,
                                               "kind": layout.kind, "made_unix": round(time.time(), 3)}, indent=1))


def _entries(directory: Path) -> list[Path]:
    """The entries of ``directory`` but the lock, its pid file and the marker (none for a missing directory)."""
    try:
        return sorted(p for p in directory.iterdir() if p.name not in _BOOKKEEPING)
    except FileNotFoundError:
        return []
    except NotADirectoryError:
        raise OutputError(f"{directory}: is a file, not a directory") from None
    except OSError as exc:
        raise write_failed(directory, exc, "cannot list the directory") from None


def foreign_entries(directory: str | os.PathLike[str], layout: Layout) -> list[Path]:
    """What ``directory`` holds that its layout does not write (nested navsim outputs aside)."""
    directory = Path(directory)
    foreign = []
    for entry in _entries(directory):
        real_dir = entry.is_dir() and not entry.is_symlink()
        if real_dir and layout.is_nested(entry.name):
            continue
        if real_dir and layout.is_subdirectory(entry.name):
            foreign.extend(sub for sub in sorted(entry.iterdir())
                           if not (_plain_file(sub) and layout.matches_or_temporary(f"{entry.name}/{sub.name}")))
        elif not (_plain_file(entry) and layout.matches_or_temporary(entry.name)):
            foreign.append(entry)
    return foreign


def unrecognised_entries(directory: str | os.PathLike[str], layout: Layout) -> list[Path]:
    """The entries that keep ``directory`` from being navsim's: :func:`foreign_entries` of a directory the layout
    recognises, every entry of one it does not (a ``config.toml`` some other program wrote is not a run's)."""
    directory = Path(directory)
    if read_marker(directory) is not None or (layout.recognise is not None and layout.recognise(directory)):
        return foreign_entries(directory, layout)
    return _entries(directory)


def _plain_file(path: Path) -> bool:
    """A regular file or a symbolic link (removing a link never touches its target)."""
    return path.is_symlink() or path.is_file()


def directory_state(directory: str | os.PathLike[str], layout: Layout) -> str:
    """What ``directory`` is to ``layout``: ``"empty"`` (missing, or only a lock and a marker), ``"own"`` (its marker
    names this kind), ``"legacy"`` (no marker, recognised by the layout and holding only its names),
    ``"other:KIND"`` (a navsim directory of another kind) or ``"foreign"`` (anything else: never cleared)."""
    directory = Path(directory)
    marker = read_marker(directory) if directory.is_dir() else None
    if marker is not None:
        return "own" if marker["kind"] == layout.kind else f"other:{marker['kind']}"
    if not _entries(directory):
        return "empty"
    if layout.recognise is not None and layout.recognise(directory) and not foreign_entries(directory, layout):
        return "legacy"
    return "foreign"


def refuse_unless_accepted(directory: Path, layout: Layout, state: str, error_cls: type[NavsimError],
                           advice: str) -> None:
    """Raise ``error_cls`` when ``state`` (:func:`directory_state`) is a navsim directory of another kind or a
    directory navsim did not make; ``advice`` ends the message (what ``--out`` may be)."""
    if state.startswith("other:"):
        raise error_cls(f"refusing to use {directory}: it is a {state[6:]} navsim made, not a {layout.kind}; choose "
                        f"another --out")
    if state == "foreign":
        found = describe_entries(unrecognised_entries(directory, layout), directory)
        raise error_cls(f"refusing to use {directory}: it is not empty and navsim did not make it (it holds {found}); "
                        f"choose another --out ({advice})")


def describe_entries(paths: Iterable[Path], root: Path, limit: int = 5) -> str:
    """``a, b/, c (and 3 more)``: entries relative to ``root`` for a one-line message."""
    names = [str(p.relative_to(root)) + ("/" if p.is_dir() and not p.is_symlink() else "") for p in paths]
    shown = ", ".join(names[:limit])
    return shown + (f" (and {len(names) - limit} more)" if len(names) > limit else "")


def clear_own_files(directory: str | os.PathLike[str], layout: Layout) -> list[Path]:
    """Remove the layout's own files from ``directory`` (and its subdirectories left empty); return what was kept
    (every entry the layout does not write). The lock, its pid file and the marker stay. Call it only on a
    directory :func:`directory_state` accepted, while holding its :class:`DirectoryLock`."""
    directory = Path(directory)
    kept: list[Path] = []

    def remove(path: Path) -> None:
        try:
            path.unlink()
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise write_failed(path, exc, "cannot remove") from None

    for entry in _entries(directory):
        real_dir = entry.is_dir() and not entry.is_symlink()
        if real_dir and layout.is_subdirectory(entry.name) and not layout.is_nested(entry.name):
            for sub in sorted(entry.iterdir()):
                if _plain_file(sub) and layout.matches_or_temporary(f"{entry.name}/{sub.name}"):
                    remove(sub)
                else:
                    kept.append(sub)
            with contextlib.suppress(OSError):
                entry.rmdir()  # only when empty
        elif not real_dir and _plain_file(entry) and layout.matches_or_temporary(entry.name):
            remove(entry)
        else:
            kept.append(entry)
    return kept


def remove_stale_temporaries(directory: str | os.PathLike[str], layout: Layout) -> list[Path]:
    """Remove the ``*.tmp-PID`` files other processes left in ``directory`` for names ``layout`` writes; return
    what was removed. Any other file, a temporary of another name included, is kept.

    Call it only while holding the directory's :class:`DirectoryLock`, after the directory was accepted as
    navsim's own: every other writer is then dead, so its temporaries can never be moved into place. This
    process's own temporaries are kept.
    """
    directory = Path(directory)
    removed: list[Path] = []
    own = os.getpid()
    places = [("", directory)] + [(entry.name, entry) for entry in _entries(directory)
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

    def __init__(self, directory: str | os.PathLike[str], what: str = "directory", *, layout: Layout | None = None,
                 check: Callable[[], None] | None = None):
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
