"""SIGTERM as Ctrl-C for the commands that run long (``study``, ``daq run``), for their duration only."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["sigterm_as_interrupt"]


def _interrupt(signum, frame):
    raise KeyboardInterrupt


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While the block runs, SIGTERM raises KeyboardInterrupt (the command's own stop path); the previous
    handler comes back after, so a process that runs a command in itself (a test, a notebook) keeps its own:
    a handler left behind is inherited by every process it forks later, which then ignore a pool's SIGTERM
    (a multiprocessing pool's terminate hung on that). Outside the main thread, signals are left alone."""
    try:
        previous = signal.signal(signal.SIGTERM, _interrupt)
    except ValueError:
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
