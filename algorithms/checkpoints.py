"""Checkpoint files: written atomically, read with ``torch.load(weights_only=True)`` only (format version 2).

A checkpoint is ``{"version", "algo", "learner" | "policy", "driver", "config"}``: the learner's whole state
(``learner``: what a resume needs, replay memory included) or only what greedy acting needs (``policy``:
:meth:`Learner.policy_state`; best.pt and adopted.pt of the learners that can export it, since those are chosen
policies, never resumed from), the training driver's state (:class:`algorithms.trainer.TrainerState`) and the
run's resolved settings.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from algorithms.base import Learner, NoPolicyExportError
from algorithms.run_config import ResolvedConfig
from channels.errors import NavsimError

#: 2: tensors and plain data only, read with torch.load(weights_only=True) (algorithms.common.checkpoint_codec);
#: 1: pickled numpy / scikit-learn objects (earlier releases), refused: convert with CONVERT_COMMAND
CHECKPOINT_VERSION = 2
CONVERT_COMMAND = "python -m algorithms.convert_checkpoint OLD.pt NEW.pt --trust"


class CheckpointError(NavsimError):
    pass


def save_checkpoint(path: Path, learner: Learner, driver_state: dict, resolved: ResolvedConfig, *,
                    policy_only: bool = False, policy: dict | None = None) -> None:
    """Write atomically (temporary file + rename), so a crash mid-write never destroys the last checkpoint.

    ``policy_only``: store :meth:`Learner.policy_state` instead of the whole state when the learner can export it
    (a full Ape-X state holds the 4.8e5-experience replay: about 40 MB a file, 0.05 s to write, measured), else the
    whole state. ``policy``: a :meth:`Learner.policy_state` taken earlier (a snapshot), stored as it is.

    The payload is encoded to tensors and plain data (:mod:`algorithms.common.checkpoint_codec`), so that
    :func:`load_checkpoint` can read it with ``weights_only=True``; a state that holds anything else is refused.
    """
    from algorithms.common import checkpoint_codec

    state = None if policy is None else {"policy": policy}
    if policy_only and state is None:
        try:
            state = {"policy": learner.policy_state()}
        except NoPolicyExportError:
            state = None
    payload = {"version": CHECKPOINT_VERSION, "algo": resolved.algo, **(state or {"learner": learner.state_dict()}),
               "driver": driver_state, "config": resolved.to_toml_dict()}
    try:
        checkpoint_codec.save(Path(path), payload)
    except checkpoint_codec.CodecError as exc:
        raise CheckpointError(f"cannot save checkpoint {str(path)!r}: {exc}") from None


def _refused_message(path: Path, exc: Exception) -> str:
    """Why ``torch.load(weights_only=True)`` refused ``path``; torch's own advice (allow-list the global, or load
    with weights_only=False) is deliberately not repeated."""
    import re

    found = re.search(r"GLOBAL ([\w.]+)", str(exc))
    name = found.group(1) if found else None
    if name is None:  # an opcode the restricted unpickler does not accept, or not a pickle at all
        detail = re.search(r"WeightsUnpickler error:\s*([^\n]+)", str(exc))
        return (f"checkpoint {str(path)!r} is corrupt or holds objects other than tensors and plain data"
                f"{f' ({detail.group(1).strip()})' if detail else ''} and was refused; nothing in it was run")
    message = (f"checkpoint {str(path)!r} holds objects other than tensors and plain data ({name}) and was "
               f"refused; nothing in it was run")
    if name and name.split(".")[0] in ("numpy", "sklearn"):
        message += (f". It looks like a checkpoint written by an earlier navsim release (version 1) with unsafe "
                    f"pickling: only if you trust where it came from, convert it once with `{CONVERT_COMMAND}`")
    return message


def load_checkpoint(path: Path) -> dict:
    """A checkpoint's payload, read with ``torch.load(weights_only=True)`` only, so a crafted file cannot run
    code; arrays are decoded back to numpy. Raises CheckpointError on anything but a well-formed version-2
    navsim checkpoint."""
    import pickle

    import torch

    from algorithms.common import checkpoint_codec

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {str(path)!r} does not exist")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:  # weights_only refused a global or an opcode: never retried unsafely
        raise CheckpointError(_refused_message(path, exc)) from None
    except Exception as exc:  # noqa: BLE001 - any other failure means the file is unusable
        raise CheckpointError(f"checkpoint {str(path)!r} is corrupt or unreadable ({type(exc).__name__})") from None
    version = data.get("version") if isinstance(data, dict) else None
    if type(version) is not int:
        raise CheckpointError(f"{str(path)!r} is not a navsim checkpoint (no version)")
    if version == 1:
        raise CheckpointError(f"checkpoint {str(path)!r} was written by an earlier navsim release (version 1) with "
                              f"unsafe pickling and is no longer loaded; only if you trust where it came from, "
                              f"convert it once with `{CONVERT_COMMAND}`")
    if version != CHECKPOINT_VERSION:
        raise CheckpointError(f"checkpoint {str(path)!r} has version {version}; this navsim reads version "
                              f"{CHECKPOINT_VERSION}")
    if isinstance(data.get("learner"), dict) == isinstance(data.get("policy"), dict):
        raise CheckpointError(f"checkpoint {str(path)!r} is malformed: it must hold exactly one of a 'learner' "
                              f"state and a 'policy' state")
    for key, kind in (("algo", str), ("driver", dict), ("config", dict)):
        if not isinstance(data.get(key), kind):
            raise CheckpointError(f"checkpoint {str(path)!r} is malformed: {key!r} is missing or not a {kind.__name__}")
    for key in ("iteration", "env_steps"):
        value = data["driver"].get(key)
        if type(value) is not int or value < 0:
            raise CheckpointError(f"checkpoint {str(path)!r} is malformed: driver {key!r} is {value!r}, not a count")
    try:
        return checkpoint_codec.decode(data)
    except checkpoint_codec.CodecError as exc:
        raise CheckpointError(f"checkpoint {str(path)!r} is malformed: {exc}") from None


def restore_learner(learner: Learner, data: dict, path: Path, *, for_resume: bool = False) -> None:
    """Load checkpoint ``data``'s learner (or policy) state into ``learner``; a state that does not fit raises
    CheckpointError, and so does a policy-only checkpoint ``for_resume`` (it has no replay, optimiser or counters)."""
    if "learner" not in data:
        if for_resume:
            raise CheckpointError(f"checkpoint {path} holds a chosen policy only (no replay memory, optimiser or "
                                  f"counters) and cannot be resumed from; training resumes from checkpoints/latest.pt")
        load_fitting(lambda: learner.load_policy_state(data["policy"]), CheckpointError,
                     f"checkpoint {path} does not fit this learner")
        return
    load_fitting(lambda: learner.load_state_dict(data["learner"]), CheckpointError,
                 f"checkpoint {path} does not fit this learner")


def load_fitting(load: Callable[[], None], error_cls: type[NavsimError], message: str) -> None:
    """Run ``load`` (a learner's state loader); a navsim error passes through, any other failure (a state of other
    shapes or keys) becomes ``error_cls(message (TYPE: detail))``."""
    try:
        load()
    except NavsimError:
        raise
    except Exception as exc:  # noqa: BLE001 - the state does not fit: report it, never a traceback
        raise error_cls(f"{message} ({type(exc).__name__}: {exc})") from None
