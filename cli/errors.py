"""One error policy for every command: a NavsimError becomes one line on stderr and exit code 2."""

from __future__ import annotations

import functools
import sys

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
