"""Output directories navsim made: the marker, the layouts, and clearing only navsim's own files.

Every output directory navsim creates holds a marker, ``.navsim-dir.json`` (:data:`navsim.files.MARKER_NAME`),
naming the kind of directory (:class:`Layout`). Only a directory with that marker (or, made before the marker, one
that its layout recognises and that holds nothing but its layout's names) is ever cleared, and clearing removes
only the layout's own names (:func:`clear_own_files`): any other file is kept and reported. See
docs/output_safety.md.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from fnmatch import fnmatchcase
from pathlib import Path
from typing import Any

from navsim.errors import NavsimError
from navsim.files import (
    BOOKKEEPING_NAMES,
    MARKER_NAME,
    atomic_write_text,
    directory_entries,
    temporary_of,
    write_failed,
)

__all__ = ["Layout", "clear_own_files", "describe_entries", "directory_state", "foreign_entries", "read_marker",
           "refuse_unless_accepted", "unrecognised_entries", "write_marker"]

MARKER_FORMAT = "navsim-output-directory"
MARKER_VERSION = 1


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
        if len(parts) == 1 and parts[0] in BOOKKEEPING_NAMES:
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
    """Create ``directory`` if needed (a named error when it cannot be) and write its marker naming
    ``layout.kind`` (kept when it already says so)."""
    try:
        Path(directory).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_failed(directory, exc, f"cannot create the {layout.kind}") from None
    marker = read_marker(directory)
    path = Path(directory) / MARKER_NAME
    if marker is not None and marker["kind"] == layout.kind:
        return path
    return atomic_write_text(path, json.dumps({"format": MARKER_FORMAT, "version": MARKER_VERSION,
                                               "kind": layout.kind, "made_unix": round(time.time(), 3)}, indent=1))


def foreign_entries(directory: str | os.PathLike[str], layout: Layout) -> list[Path]:
    """What ``directory`` holds that its layout does not write (nested navsim outputs aside)."""
    directory = Path(directory)
    foreign = []
    for entry in directory_entries(directory):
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
    return directory_entries(directory)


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
    if not directory_entries(directory):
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

    for entry in directory_entries(directory):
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
