"""Environment factories that fail inside an Ape-X actor process (importable by a spawned child: light imports)."""

from __future__ import annotations

import os


def failing_env(*args, **kwargs):
    """An environment that cannot be built: the same exception at every start."""
    raise RuntimeError("this environment cannot be built")


def vanishing_env(*args, **kwargs):
    """The process ends at once without a word (as if killed)."""
    os._exit(9)
