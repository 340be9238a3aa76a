"""One error policy for every command: a NavsimError becomes one line on stderr and exit code 2; an interruption
(Ctrl-C, SIGTERM, SIGHUP) one line and exit code 130."""

from __future__ import annotations

import contextlib
import functools
import signal
import sys
import threading
from collections.abc import Iterator

import click

from channels.errors import NavsimError

#: the exit code of a command stopped by a signal (128 + SIGINT, the shell's convention for Ctrl-C)
INTERRUPTED_EXIT_CODE = 130


def reports_errors(fn):
    """Decorator: turn a NavsimError into ``error: <message>`` on stderr and exit code 2, and an interruption
    (KeyboardInterrupt; SIGTERM and SIGHUP raise it too while the command runs) into ``interrupted`` on stderr
    and exit code 130, never click's ``Aborted!`` (exit 1) or the signal's default death. A command that can
    keep or resume work catches KeyboardInterrupt itself and says how (train, campaign, figures)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            with interrupts_as_keyboard_interrupt():
                return fn(*args, **kwargs)
        except NavsimError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(2)
        except KeyboardInterrupt as exc:
            click.echo(f"interrupted{f' ({exc.args[0]})' if exc.args else ''}: the command did not finish", err=True)
            sys.exit(INTERRUPTED_EXIT_CODE)

    return wrapper


def _raise_keyboard_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")


@contextlib.contextmanager
def interrupts_as_keyboard_interrupt() -> Iterator[None]:
    """SIGINT (Ctrl-C), SIGTERM and SIGHUP raise KeyboardInterrupt inside the block, so every long command
    stops the same way: keep what finished, say how to resume, exit 130. Outside the main thread (where Python
    cannot install handlers) the block runs with the handlers it has."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = [name for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name)]
    # SIGINT too: a process started with SIGINT ignored (a background job of a script) still stops on Ctrl-C
    previous = {name: signal.signal(getattr(signal, name), _raise_keyboard_interrupt) for name in names}
    try:
        yield
    finally:
        for name, handler in previous.items():
            signal.signal(getattr(signal, name), handler)
