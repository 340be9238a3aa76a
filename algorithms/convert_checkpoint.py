"""One-off conversion of a version-1 checkpoint into the safe version-2 format.

    python -m algorithms.convert_checkpoint OLD.pt NEW.pt --trust

Earlier navsim releases wrote checkpoints (version 1) with full pickling: numpy arrays as pickled numpy objects
and FQI's Extra-Trees as a pickle of the scikit-learn objects. Unpickling such a file runs whatever code the
file names, so navsim no longer reads them (:func:`algorithms.runner.load_checkpoint` uses
``torch.load(weights_only=True)`` only). This module reads one the unsafe way, once, and only with ``--trust``:
use it for a file you trust (one you trained yourself with an earlier release), never for one from an unknown
source. It writes the checkpoint again as tensors and plain data (FQI's forests as arrays), checks that the new
file loads safely, and is never called by navsim itself. ``NEW.pt`` may be ``OLD.pt``: the original is then kept
as ``OLD.pt.v1``.
"""

from __future__ import annotations

import argparse
import pickle
import shutil
import sys
from pathlib import Path
from typing import Any

from algorithms.checkpoints import CHECKPOINT_VERSION, CheckpointError, load_checkpoint

__all__ = ["convert"]


def convert(src: str | Path, dst: str | Path, *, trust: bool = False) -> Path:
    """Convert the version-1 checkpoint ``src`` into ``dst`` (version 2); ``trust=True`` is required because
    reading ``src`` unpickles it (it can run arbitrary code)."""
    src, dst = Path(src), Path(dst)
    if not trust:
        raise CheckpointError(f"refusing to read {str(src)!r}: converting a version-1 checkpoint unpickles it, which "
                              f"can run arbitrary code; pass --trust only for a file you trust")
    if not src.is_file():
        raise CheckpointError(f"checkpoint {str(src)!r} does not exist")
    try:
        load_checkpoint(src)
    except CheckpointError:
        pass
    else:
        raise CheckpointError(f"checkpoint {str(src)!r} is already in the safe format (version {CHECKPOINT_VERSION})")
    import torch

    try:
        data = torch.load(src, map_location="cpu", weights_only=False)  # trusted by the caller, see --trust
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"checkpoint {str(src)!r} is corrupt or unreadable ({type(exc).__name__}: {exc})") \
            from None
    if not isinstance(data, dict) or data.get("version") != 1 or not isinstance(data.get("learner"), dict):
        raise CheckpointError(f"{str(src)!r} is not a version-1 navsim checkpoint")
    payload = {**data, "version": CHECKPOINT_VERSION, "learner": _convert_learner(data.get("algo"), data["learner"])}
    from algorithms.common import checkpoint_codec

    if dst.resolve() == src.resolve():
        shutil.copy2(src, src.with_name(src.name + ".v1"))
    try:
        checkpoint_codec.save(dst, payload)
    except checkpoint_codec.CodecError as exc:
        raise CheckpointError(f"cannot convert {str(src)!r}: {exc}") from None
    load_checkpoint(dst)  # the result must load the safe way
    return dst


def _convert_learner(algo: Any, state: dict) -> dict:
    """Version 1 -> 2 learner state: only FQI's pickled regressors change form (to arrays)."""
    if algo == "fqi" and isinstance(state.get("models"), bytes):
        from algorithms.fqi import model_state

        models = pickle.loads(state["models"])  # noqa: S301 - trusted by the caller, see --trust
        return {**state, "models": [model_state(m) for m in models]}
    return state


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m algorithms.convert_checkpoint", description=__doc__.split("\n")[0])
    parser.add_argument("old", help="the version-1 checkpoint (read with full unpickling)")
    parser.add_argument("new", help="where to write the version-2 checkpoint (may be OLD itself)")
    parser.add_argument("--trust", action="store_true",
                        help="I trust OLD: unpickling it can run arbitrary code, so it is read only with this flag")
    args = parser.parse_args(argv)
    from channels.errors import NavsimError

    try:
        out = convert(args.old, args.new, trust=args.trust)
    except NavsimError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"converted {args.old} -> {out} (checkpoint version {CHECKPOINT_VERSION})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
