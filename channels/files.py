"""Reading input files: one TOML reader for every navsim file kind, and shared value checks for messages.

:func:`read_toml` turns every way reading a file can fail (missing, a directory, no permission, not UTF-8,
not TOML) into the caller's :class:`~channels.errors.NavsimError` subclass with a one-line message that
names the file. :func:`kind_hint` recognises the other navsim file kinds by their top-level keys, so a
reader given the wrong kind of file can say which one it got.
"""

from __future__ import annotations

import math
import os
import struct
import sys
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from channels.errors import NavsimError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: What opening a damaged NPZ (zip) archive or reading one of its members raises in numpy and zipfile: a bad
#: header or CRC, an unsupported compression method or zip version, an encrypted member, a cut-short stream.
ARCHIVE_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError,
                  struct.error, OverflowError, MemoryError)

__all__ = ["ARCHIVE_ERRORS", "read_bytes", "read_toml", "parse_toml", "read_text", "kind_hint", "is_number",
           "finite_float", "describe", "read_npz", "decode_utf8"]

_UTF8_BOM = b"\xef\xbb\xbf"

#: File kinds by the top-level keys that only they have: (kind, keys, the command that reads them).
_KINDS = (
    ("campaign file", {"campaign", "grid", "randomisation", "acceptance"}, "navsim campaign --grid"),
    ("channel file", {"geometry", "tidal_current", "provenance"}, "navsim channels check"),
    ("scenario file", {"scenario"}, "navsim scenarios --file"),
    ("vessel file", {"particulars", "added_mass", "hull", "propeller", "rudder", "engine"},
     "navsim maneuver --vessel"),
    ("run configuration", {"algo_config", "algo", "run"}, "navsim train --config"),
)


def read_bytes(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str) -> bytes:
    """The bytes of ``path``; a missing file, a directory or an unreadable file raises ``error_cls``.

    ``what`` names the kind of file expected, e.g. ``"channel file"`` (message: ``PATH: no such channel file``).
    """
    path = Path(path)
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise error_cls(f"{path}: no such {what}") from None
    except IsADirectoryError:
        raise error_cls(f"{path}: is a directory, not a {what}") from None
    except PermissionError:
        raise error_cls(f"{path}: cannot read the {what} (permission denied)") from None
    except OSError as exc:
        if path.is_dir():
            raise error_cls(f"{path}: is a directory, not a {what}") from None
        raise error_cls(f"{path}: cannot read the {what} ({exc.strerror or type(exc).__name__})") from None


def decode_utf8(data: bytes, path: str | os.PathLike[str], error_cls: type[NavsimError], what: str,
                fmt: str) -> str:
    """``data`` decoded as UTF-8 (a leading byte-order mark is dropped); else ``error_cls`` naming the byte."""
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM):]
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise error_cls(f"{path}: UTF-16 text (byte-order mark {data[:2].hex(' ')}); a {what} is {fmt} in UTF-8, "
                        "save it as UTF-8")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error_cls(f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start}); "
                        f"a {what} is {fmt}") from None


def read_text(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str, fmt: str = "text") -> str:
    """The UTF-8 text of ``path`` (see :func:`read_bytes` and :func:`decode_utf8` for the errors)."""
    return decode_utf8(read_bytes(path, error_cls, what), path, error_cls, what, fmt)


def read_toml(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str) -> dict[str, Any]:
    """The parsed TOML document of ``path``; every failure raises ``error_cls`` with a message naming the file.

    ``what`` is the kind of file expected (``"channel file"``, ``"campaign file"``, ...), used in messages
    such as ``PATH: not UTF-8 text (byte 0x89 at offset 0); a channel file is TOML``.
    """
    return parse_toml(read_bytes(path, error_cls, what), path, error_cls, what)


def parse_toml(data: bytes, path: str | os.PathLike[str], error_cls: type[NavsimError], what: str) -> dict[str, Any]:
    """The TOML document in ``data`` (the bytes of ``path``, which labels the messages); see :func:`read_toml`."""
    text = decode_utf8(data, path, error_cls, what, "TOML")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error_cls(f"{path}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error_cls(f"{path}: not valid TOML: arrays or tables nested too deeply") from None


def read_npz(path: str | os.PathLike[str], fail: Callable[[str], NavsimError]) -> dict[str, Any]:
    """Every array of the NPZ archive ``path`` (no pickles); ``fail(problem)`` builds the error raised when the
    file cannot be opened, is a single .npy array or holds a damaged member. The file is always closed."""
    import numpy as np

    try:
        with open(path, "rb") as handle:
            loaded = np.load(handle, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise fail("holds a single .npy array, not an NPZ archive")
            with loaded:
                return {k: loaded[k] for k in loaded.files}
    except FileNotFoundError:
        raise fail("no such file") from None
    except IsADirectoryError:
        raise fail("is a directory, not an NPZ archive") from None
    except ARCHIVE_ERRORS as exc:
        text = " ".join(f"{type(exc).__name__}: {exc}".split())
        raise fail(f"not a readable NPZ archive ({text if len(text) <= 100 else text[:97] + '...'})") from None


def kind_hint(document: Any, expected: str) -> str:
    """``"; this looks like a campaign file (navsim campaign --grid)"`` when the top-level keys of
    ``document`` mark another navsim file kind than ``expected``, else ``""``."""
    if not isinstance(document, dict):
        return ""
    keys = set(document)
    if any(kind == expected and keys & marks for kind, marks, _ in _KINDS):
        return ""  # it has keys of the expected kind: a typo, not another kind of file
    for kind, marks, usage in _KINDS:
        if kind != expected and keys & marks:
            return f"; this looks like a {kind} ({usage})"
    return ""


def is_number(value: object) -> bool:
    """An int or float but not a bool (TOML's ``true`` is no number)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def finite_float(value: object) -> float | None:
    """``value`` as a finite float, or None when it is no number, NaN, infinite or too large for a float."""
    if not is_number(value):
        return None
    try:
        number = float(value)  # type: ignore[arg-type]
    except OverflowError:
        return None
    return number if math.isfinite(number) else None


def describe(value: object, limit: int = 40) -> str:
    """``type repr`` of a value for messages, the repr shortened to ``limit`` characters."""
    text = repr(value)
    return f"{type(value).__name__} {text if len(text) <= limit else text[:limit - 3] + '...'}"
