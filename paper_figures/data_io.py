"""The data files beside the figures: CSV tables with a commented header, and NPZ archives with metadata.

Every figure of :mod:`paper_figures.figures` is drawn from the file written here, never from values held
in memory, so a reader can redraw or re-analyse it from the file alone.

CSV layout::

    # figure: fig13_reward
    # caption: Ape-X DQN vs PPO, ...
    algo,env_steps,mean,std,n_seeds
    apex-dqn,0,0.5,0.1,3
    ...

Metadata lines come first (``# key: value``, one line each, values without newlines); then a header and
one row per record. A column whose every value parses as a number is read back as float64, any other as
str. NPZ archives hold arrays plus a ``meta_json`` entry (a JSON object of strings and numbers).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from channels.errors import NavsimError
from channels.files import read_npz as _read_npz_arrays
from channels.files import read_text
from navsim.files import atomic_path


class DataFileError(NavsimError, ValueError):
    """A figure data file (CSV table or NPZ archive) that is missing, damaged or not in the layout written here."""


@dataclass
class Table:
    """Equal-length named columns and the metadata lines of a CSV data file."""

    columns: dict[str, np.ndarray]
    meta: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def where(self, name: str, value: Any) -> Table:
        """The rows whose column ``name`` equals ``value`` (same metadata)."""
        keep = self.columns[name] == value
        return Table({k: v[keep] for k, v in self.columns.items()}, dict(self.meta))

    def unique(self, name: str) -> list:
        """Distinct values of column ``name`` in order of first appearance."""
        seen: dict = {}
        for value in self.columns[name].tolist():
            seen.setdefault(value, None)
        return list(seen)


def _format(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return "nan" if math.isnan(value) else f"{float(value):.9g}"
    if isinstance(value, (np.integer, int)) and not isinstance(value, bool):
        return str(int(value))
    return str(value)


def write_table(path: str | Path, columns: Mapping[str, Sequence | np.ndarray], meta: Mapping[str, Any]) -> Path:
    """Write ``columns`` (equal lengths) with ``meta`` as commented header lines; returns the path."""
    path = Path(path)
    lengths = {name: len(values) for name, values in columns.items()}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"{path.name}: columns of different lengths {lengths}")
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        for key, value in meta.items():
            text = str(value).replace("\n", " ")
            fh.write(f"# {key}: {text}\n")
        writer = csv.writer(fh)
        names = list(columns)
        writer.writerow(names)
        arrays = [list(columns[name]) for name in names]
        for row in zip(*arrays, strict=True):
            writer.writerow([_format(v) for v in row])
    return path


def _column(values: list[str]) -> np.ndarray:
    try:
        return np.array([float(v) if v != "" else math.nan for v in values], dtype=np.float64)
    except ValueError:
        return np.array(values, dtype=str)


def read_table(path: str | Path) -> Table:
    """Read a file written by :func:`write_table`."""
    path = Path(path)
    meta: dict[str, str] = {}
    lines = read_text(path, DataFileError, "figure data table", "CSV").splitlines()
    k = 0
    while k < len(lines) and lines[k].startswith("#"):
        key, _, value = lines[k][1:].strip().partition(":")
        meta[key.strip()] = value.strip()
        k += 1
    try:
        rows = list(csv.reader(lines[k:]))
    except csv.Error as exc:
        raise DataFileError(f"{path}: not readable as CSV ({exc})") from None
    if not rows:
        raise DataFileError(f"{path}: no header line")
    header, body = rows[0], rows[1:]
    for n, row in enumerate(body):
        if len(row) != len(header):
            raise DataFileError(f"{path}: line {k + n + 2}: {len(row)} fields, the header has {len(header)}")
    columns = {name: _column([r[i] for r in body]) for i, name in enumerate(header)}
    return Table(columns, meta)


def write_npz(path: str | Path, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> Path:
    """Write ``arrays`` and ``meta`` (JSON-serialisable) to a compressed NPZ; returns the path."""
    path = Path(path)
    if "meta_json" in arrays:
        raise ValueError("'meta_json' is reserved for the metadata")
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, meta_json=np.array(json.dumps(dict(meta))),
                            **{k: np.asarray(v) for k, v in arrays.items()})
    return path


def read_npz(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a file written by :func:`write_npz`: (arrays, meta)."""
    path = Path(path)
    arrays = _read_npz_arrays(path, lambda problem: DataFileError(f"{path}: {problem}"))
    text = str(arrays.pop("meta_json", "{}"))
    try:
        meta = json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise DataFileError(f"{path}: meta_json: not valid JSON") from None
    if not isinstance(meta, dict):
        raise DataFileError(f"{path}: meta_json: expected a JSON object, got {type(meta).__name__}")
    return arrays, meta


def pack_ragged(parts: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Concatenate 2-D arrays of equal width (rows vary): (values, offsets of len(parts) + 1)."""
    if not parts:
        return np.zeros((0, 2)), np.zeros(1, dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum([len(p) for p in parts])]).astype(np.int64)
    return np.concatenate([np.asarray(p, dtype=np.float64) for p in parts]), offsets


def unpack_ragged(values: np.ndarray, offsets: np.ndarray) -> list[np.ndarray]:
    """Inverse of :func:`pack_ragged`."""
    return [values[offsets[i]:offsets[i + 1]] for i in range(len(offsets) - 1)]
