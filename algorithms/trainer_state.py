"""What a training call keeps beside its loop: the driver's progress (:class:`TrainerState`, a checkpoint's
``driver`` entry), the call's :class:`TrainResult`, the :class:`StopRequest` of its signal handlers, and its
TensorBoard and progress-bar outputs."""

from __future__ import annotations

import collections
import math
import os
import signal
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

#: Episodes in the running means reward_mean_100 and episode_len_mean_100.
WINDOW_EPISODES = 100
#: TrainerState fields a checkpoint's driver entry holds only once they are set.
SET_LATER = ("best_eval", "best_select", "adopted_at_env_steps", "adopted_at_wall_s")


def _window() -> collections.deque:
    return collections.deque(maxlen=WINDOW_EPISODES)


@dataclass
class TrainerState:
    """Progress of a run since its start, kept across resumes.

    ``wall_s``: training time, s. ``returns`` / ``lengths``: the last 100 episodes' returns and lengths
    (steps). ``last_eval`` / ``best_eval``: fraction of the channel reached by the greedy policy in the eval
    scenario (0-1; NaN / None before the first evaluation); ``best_select``: the best selection evaluation
    (:data:`SELECT_COLUMN`), the one best.pt follows. ``adopted_at_*``: when an evaluation first reached
    ADOPTION_FRACTION.
    ``extra``: keys of a checkpoint's driver entry that this version does not know, written back unchanged.
    """

    iteration: int = 0
    env_steps: int = 0
    wall_s: float = 0.0
    episodes: int = 0
    returns: collections.deque = field(default_factory=_window)
    lengths: collections.deque = field(default_factory=_window)
    last_eval: float = math.nan
    best_eval: float | None = None
    best_select: float | None = None
    adopted_at_env_steps: int | None = None
    adopted_at_wall_s: float | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The checkpoint's ``driver`` entry (plain data; the ``SET_LATER`` keys only once set)."""
        entry: dict[str, Any] = {"iteration": self.iteration, "env_steps": self.env_steps, "wall_s": self.wall_s,
                                 "episodes": self.episodes, "returns": list(self.returns),
                                 "lengths": list(self.lengths), "last_eval": self.last_eval}
        entry.update({key: getattr(self, key) for key in SET_LATER if getattr(self, key) is not None})
        return {**entry, **self.extra}

    @classmethod
    def from_dict(cls, entry: dict[str, Any]) -> TrainerState:
        """The state of a checkpoint's ``driver`` entry (missing keys take the values of a new run)."""
        known = {f.name for f in fields(cls)} - {"extra", "returns", "lengths"}
        state = cls(**{k: v for k, v in entry.items() if k in known},
                    extra={k: v for k, v in entry.items() if k not in known | {"returns", "lengths"}})
        state.returns.extend(entry.get("returns", ()))
        state.lengths.extend(entry.get("lengths", ()))
        return state


@dataclass
class TrainResult:
    run_dir: Path
    iterations: int
    env_steps: int
    wall_s: float
    interrupted: bool = False
    last_eval_fraction: float = math.nan
    metrics_path: Path = field(default=Path())
    #: an interrupted call: the iteration of checkpoints/latest.pt, the one a resume continues from (None: no
    #: checkpoint yet, a resume starts the run again from its first iteration)
    resume_iteration: int | None = None
    #: an interrupted call: whether the run directory holds a run to resume (False: interrupted before its
    #: config.toml was written; the command can be given again)
    resumable: bool = True


def open_tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except Exception:  # noqa: BLE001 - tensorboard is optional
        return None
    return SummaryWriter(str(out / "tb"))


def open_progress(total: int, initial: int):
    if os.environ.get("CI") or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="step", unit_scale=True, dynamic_ncols=True)


#: the signals that stop a run: Ctrl-C, ``kill`` (SIGTERM) and a closed terminal
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class StopRequest:
    """The signal handlers of one training call (a context manager; installed only in the main thread).

    While ``graceful`` (the iterations), the first signal only asks the loop to stop at the next iteration
    boundary, so the checkpoint holds a state an uninterrupted run passes through (exact resume); a second one,
    and any signal while not ``graceful`` (start-up, the final evaluation), raises KeyboardInterrupt at once.
    """

    def __init__(self) -> None:
        self.graceful = False
        self.requested: int | None = None  # the signal that asked for a stop
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> StopRequest:
        import threading

        if threading.current_thread() is threading.main_thread():
            self._previous = {sig: signal.signal(sig, self._handle) for sig in STOP_SIGNALS}
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)
        self._previous = {}

    def _handle(self, signum: int, frame: object) -> None:
        if self.graceful and self.requested is None:
            self.requested = signum
            # os.write, not print: a handler may run in the middle of another write to stderr
            os.write(2, f"\n{_signal_name(signum)}: stopping after the current iteration (signal again to stop at "
                        f"once; the resume then starts from the last checkpoint)\n".encode())
            return
        raise KeyboardInterrupt(f"signal {_signal_name(signum)}")


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"
