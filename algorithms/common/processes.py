"""Helper processes of a training run (Ape-X actors, the background evaluator): their signal policy."""

from __future__ import annotations

import os
import signal


def ignore_interrupts() -> None:
    """In a helper process: ignore Ctrl-C (a terminal sends it to the whole process group). The training
    process decides when to stop (at an iteration boundary, which may still wait for a helper's work) and stops
    its helpers itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ParentWatch:
    """Whether the process that started this one is still there (a parent killed with kill -9 never stops its
    helpers: they see it gone and end instead of running on as orphans)."""

    def __init__(self) -> None:
        self.parent = os.getppid()

    def parent_gone(self) -> bool:
        return os.getppid() != self.parent
