"""Reading input files: one TOML reader for every navsim file kind, and shared value checks for messages.

:func:`read_toml` turns every way reading a file can fail (missing, a directory, no permission, not UTF-8,
not TOML) into the caller's :class:`~channels.errors.NavsimError` subclass with a one-line message that
names the file. :func:`kind_hint` recognises the other navsim file kinds by their top-level keys, so a
reader given the wrong kind of file can say which one it got.
"""

from __future__ import annotations

import math
import os
import stat
import struct
import sys
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

from channels.errors import NavsimError
from channels.limits import MAX_INPUT_FILE_BYTES, MAX_NPZ_MEMBER_BYTES, MAX_NPZ_MEMBERS, MAX_NPZ_TOTAL_BYTES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: What opening a damaged NPZ (zip) archive or reading one of its members raises in numpy and zipfile: a bad
#: header or CRC, an unsupported compression method or zip version, an encrypted member, a cut-short stream.
ARCHIVE_ERRORS = (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError,
                  struct.error, OverflowError, MemoryError)

__all__ = ["ARCHIVE_ERRORS", "check_regular_file", "open_regular", "read_bytes", "read_toml", "parse_toml",
           "read_text", "kind_hint", "is_number", "finite_float", "describe", "read_npz", "decode_utf8"]

_UTF8_BOM = b"\xef\xbb\xbf"
_NPY_MAGIC = b"\x93NUMPY"

#: File kinds by the top-level keys that only they have: (kind, keys, the command that reads them).
_KINDS = (
    ("campaign file", {"campaign", "grid", "randomisation", "acceptance"}, "navsim campaign --grid"),
    ("channel file", {"geometry", "tidal_current", "provenance"}, "navsim channels check"),
    ("scenario file", {"scenario"}, "navsim scenarios --file"),
    ("vessel file", {"particulars", "added_mass", "hull", "propeller", "rudder", "engine"},
     "navsim maneuver --vessel"),
    ("run configuration", {"algo_config", "algo", "run"}, "navsim train --config"),
)


class _RefusedError(Exception):
    """Why a file cannot be opened for reading (the problem, without the path)."""


def _file_kind(mode: int) -> str:
    """What a non-regular file is, for messages: ``a FIFO (named pipe)``, ``a character device``, ..."""
    for test, kind in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "a special file"


def _a(what: str) -> str:
    """``what`` with its indefinite article: ``a channel file``, ``an NPZ archive``."""
    return f"an {what}" if what[:1].lower() in "aeiou" or what.startswith(("NPZ", "SVG", "MP4")) else f"a {what}"


def _regular_descriptor(path: Path, what: str, max_bytes: int | None) -> int:
    """A read-only descriptor of the regular file ``path`` (at most ``max_bytes`` bytes); else :class:`_RefusedError`.

    Opened with ``O_NONBLOCK`` (a FIFO opens at once instead of waiting for a writer) and checked with ``fstat``
    on the open descriptor, so no special file is ever read.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise _RefusedError(f"no such {what}") from None
    except IsADirectoryError:
        raise _RefusedError(f"is a directory, not {_a(what)}") from None
    except PermissionError:
        raise _RefusedError(f"cannot read the {what} (permission denied)") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL byte in the path
        raise _RefusedError(f"cannot read the {what} ({getattr(exc, 'strerror', None) or type(exc).__name__})"
                       ) from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise _RefusedError(f"is {_file_kind(info.st_mode)}, not {_a(what)}")
        if max_bytes is not None and info.st_size > max_bytes:
            raise _RefusedError(f"{info.st_size:,} bytes; {_a(what)} may have at most {max_bytes:,} bytes "
                           "(MAX_INPUT_FILE_BYTES)")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def open_regular(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str,
                 max_bytes: int | None = MAX_INPUT_FILE_BYTES) -> int:
    """A read-only descriptor of ``path``, a regular file of at most ``max_bytes`` bytes (None: any size).

    A FIFO, ``/dev/zero`` or another special file is refused at once, never read or waited on; a missing,
    unreadable, special or too large file raises ``error_cls`` (``PATH: no such WHAT``, ``PATH: is a FIFO
    (named pipe), not a WHAT``, ...). The caller closes the descriptor.
    """
    try:
        return _regular_descriptor(Path(path), what, max_bytes)
    except _RefusedError as exc:
        raise error_cls(f"{path}: {exc}") from None


def check_regular_file(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str,
                       max_bytes: int | None = None) -> None:
    """Raise ``error_cls`` unless ``path`` is a readable regular file (for readers that open it themselves)."""
    os.close(open_regular(path, error_cls, what, max_bytes))


def read_bytes(path: str | os.PathLike[str], error_cls: type[NavsimError], what: str,
               max_bytes: int = MAX_INPUT_FILE_BYTES) -> bytes:
    """The bytes of ``path``; a missing file, a directory, a special file (FIFO, device), an unreadable file or
    one of more than ``max_bytes`` bytes (MAX_INPUT_FILE_BYTES) raises ``error_cls``.

    ``what`` names the kind of file expected, e.g. ``"channel file"`` (message: ``PATH: no such channel file``).
    """
    path = Path(path)
    fd = open_regular(path, error_cls, what, max_bytes)
    try:
        with os.fdopen(fd, "rb", closefd=False) as handle:
            data = handle.read(max_bytes + 1)  # a file that grew since the check is still cut at the limit
    except OSError as exc:
        if isinstance(exc, IsADirectoryError):
            raise error_cls(f"{path}: is a directory, not {_a(what)}") from None
        raise error_cls(f"{path}: cannot read the {what} ({exc.strerror or type(exc).__name__})") from None
    finally:
        os.close(fd)
    if len(data) > max_bytes:
        raise error_cls(f"{path}: more than {max_bytes:,} bytes; {_a(what)} may have at most {max_bytes:,} bytes "
                        "(MAX_INPUT_FILE_BYTES)")
    return data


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


def _npz_member_problem(archive: zipfile.ZipFile, info: zipfile.ZipInfo, max_member_bytes: int,
                        max_elements: int | None) -> str | None:
    """Why member ``info`` of an NPZ archive must not be loaded (None: it may): its decompressed size in the zip
    directory, or the shape and dtype of its .npy header, read without decompressing the data."""
    import numpy as np

    name = info.filename
    if info.file_size > max_member_bytes:
        return (f"member {name!r} decompresses to {info.file_size:,} bytes, above the limit of "
                f"{max_member_bytes:,} (MAX_NPZ_MEMBER_BYTES)")
    if not name.endswith(".npy"):
        return None  # numpy loads it as raw bytes, at most file_size of them
    with archive.open(info) as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(member)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(member)
        else:  # 3.0 (UTF-8 field names): the same header, no public reader
            shape, _, dtype = np.lib.format._read_array_header(member, version)
        header_bytes = member.tell()
    elements = math.prod(shape)
    label = name[:-4]
    if max_elements is not None and elements > max_elements:
        return (f"array {label!r} has shape {tuple(shape)}: {elements:,} values, above the limit of "
                f"{max_elements:,} (MAX_GRID_CELLS)")
    data_bytes = elements * dtype.itemsize
    if data_bytes > max_member_bytes:
        return (f"array {label!r} has shape {tuple(shape)} of {dtype}: {data_bytes:,} bytes, above the limit of "
                f"{max_member_bytes:,} (MAX_NPZ_MEMBER_BYTES)")
    if header_bytes + data_bytes > info.file_size:
        return (f"array {label!r}: its header declares shape {tuple(shape)} of {dtype} ({data_bytes:,} bytes) but "
                f"the member holds {info.file_size - header_bytes:,} bytes of data")
    return None


def read_npz(path: str | os.PathLike[str], fail: Callable[[str], NavsimError], *,
             max_member_bytes: int = MAX_NPZ_MEMBER_BYTES, max_elements: int | None = None) -> dict[str, Any]:
    """Every array of the NPZ archive ``path`` (no pickles); ``fail(problem)`` builds the error raised when the
    file cannot be opened, is not a regular file, is a single .npy array or holds a damaged member. The file is
    always closed.

    Bounds, checked from the zip directory and each member's .npy header before anything is decompressed: every
    member decompresses to at most ``max_member_bytes`` bytes and holds at most ``max_elements`` values (None:
    no count limit), so an archive with a huge member, used or not, is refused without reading it.
    """
    import numpy as np

    try:
        fd = _regular_descriptor(Path(path), "NPZ archive", None)
    except _RefusedError as exc:
        raise fail(str(exc)) from None
    try:
        with os.fdopen(fd, "rb") as handle:
            if handle.read(len(_NPY_MAGIC)) == _NPY_MAGIC:
                raise fail("holds a single .npy array, not an NPZ archive")
            handle.seek(0)
            with zipfile.ZipFile(handle) as archive:
                members = archive.infolist()
                if len(members) > MAX_NPZ_MEMBERS:
                    raise fail(f"{len(members):,} members, above the limit of {MAX_NPZ_MEMBERS:,} (MAX_NPZ_MEMBERS)")
                for info in members:  # the declared sizes first: one huge member is named
                    if info.file_size > max_member_bytes:
                        raise fail(f"member {info.filename!r} decompresses to {info.file_size:,} bytes, above the "
                                   f"limit of {max_member_bytes:,} (MAX_NPZ_MEMBER_BYTES)")
                total = sum(info.file_size for info in members)
                if total > MAX_NPZ_TOTAL_BYTES:
                    raise fail(f"its members decompress to {total:,} bytes together, above the limit of "
                               f"{MAX_NPZ_TOTAL_BYTES:,} (MAX_NPZ_TOTAL_BYTES)")
                for info in members:
                    problem = _npz_member_problem(archive, info, max_member_bytes, max_elements)
                    if problem is not None:
                        raise fail(problem)
            handle.seek(0)
            loaded = np.load(handle, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise fail("holds a single .npy array, not an NPZ archive")
            with loaded:
                return {k: loaded[k] for k in loaded.files}
    except NavsimError:  # fail(...) above (some error classes are ValueErrors too)
        raise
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
