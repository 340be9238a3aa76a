"""One error policy for every command: a NavsimError becomes one line on stderr and exit code 2."""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
from collections.abc import Iterator

import click

from channels.errors import NavsimError


def reports_errors(fn):
    """Decorator: turn a NavsimError into ``error: <message>`` on stderr and exit code 2."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except NavsimError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)

    return wrapper


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def interrupts_as_keyboard_interrupt() -> Iterator[None]:
    """SIGINT (Ctrl-C), SIGTERM and SIGHUP raise KeyboardInterrupt inside the block, so every long command
    stops the same way: keep what finished, say how to resume, exit 130."""
    names = [name for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)]
    # SIGINT too: a process started with SIGINT ignored (a background job of a script) still stops on Ctrl-C
    previous = {name: signal.signal(getattr(signal, name), _raise_keyboard_interrupt) for name in names}
    try:
        yield
    finally:
        for name, handler in previous.items():
            signal.signal(getattr(signal, name), handler)
