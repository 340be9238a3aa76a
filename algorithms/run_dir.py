"""The files of a run directory that are not checkpoints: clearing it, config.toml, meta.json, metrics.csv.

Layout: see :mod:`algorithms.runner`.
"""

from __future__ import annotations

import csv
import json
import platform
import shutil
import time
from pathlib import Path

from algorithms.run_config import ResolvedConfig, RunDirectoryError
from channels.files import read_text
from navsim.files import LOCK_NAME, atomic_path, atomic_write_text


def prepare_run_dir(out: Path, *, force: bool) -> None:
    """Create ``out``, or empty it with ``force`` (only a navsim run directory; the held lock stays)."""
    if out.exists() and any(not p.name.startswith(LOCK_NAME) for p in out.iterdir()):
        if not force:
            raise RunDirectoryError(f"run directory {out} exists and is not empty; use --resume {out} to continue "
                                    f"it or --force to overwrite it")
        if not (out / "config.toml").is_file():
            raise RunDirectoryError(f"refusing to --force over {out}: it is not a navsim run directory")
        for entry in out.iterdir():  # everything but the lock this process holds
            if entry.name.startswith(LOCK_NAME):
                continue
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    out.mkdir(parents=True, exist_ok=True)


def write_config(out: Path, resolved: ResolvedConfig) -> None:
    """``out/config.toml``: the resolved settings, enough to resume the run or load its policy."""
    import tomli_w

    atomic_write_text(out / "config.toml", tomli_w.dumps(resolved.to_toml_dict()))


def write_meta(out: Path, command: str | None = None) -> None:
    """``out/meta.json``: package versions, Python version, host, start time (Unix s) and the command that
    started the run (``navsim train ...``, when it came from the command line)."""
    import importlib.metadata as md

    versions = {}
    for pkg in ("navsim", "taichi", "torch", "numpy", "gymnasium", "scikit-learn"):
        try:
            versions[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            versions[pkg] = None
    meta = {"versions": versions, "python": platform.python_version(), "host": platform.node(),
            "started_unix": time.time(), "command": command}
    atomic_write_text(out / "meta.json", json.dumps(meta, indent=2))


def truncate_metrics(path: Path, last_iteration: int) -> None:
    """Keep the rows of metrics.csv up to ``last_iteration`` (the resumed checkpoint's), rewritten atomically;
    a last row that a kill cut short is dropped, a damaged file raises RunDirectoryError."""
    if not path.exists():
        return
    damaged = "the metrics file is damaged; restore it, or start the run again with --force"
    try:
        rows = list(csv.reader(read_text(path, RunDirectoryError, "metrics file", "CSV").splitlines()))
    except csv.Error as exc:
        raise RunDirectoryError(f"{path}: not readable as CSV ({exc}); {damaged}") from None
    if not rows:
        return
    header, body = rows[0], rows[1:]
    if header[:1] != ["iteration"]:
        raise RunDirectoryError(f"{path}: line 1: the header does not start with 'iteration'; {damaged}")
    keep = []
    for line, r in enumerate(body, start=2):
        if not r or (line == len(body) + 1 and len(r) != len(header)):  # empty, or a row a kill cut short
            continue
        try:
            iteration = int(r[0])
        except ValueError:
            raise RunDirectoryError(f"{path}: line {line}: iteration {r[0][:20]!r} is not an integer; "
                                    f"{damaged}") from None
        if iteration <= last_iteration:
            keep.append(r)
    with atomic_path(path) as tmp, tmp.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(keep)
