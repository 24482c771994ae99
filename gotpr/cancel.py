"""Cancellation that long loops check, independent of whoever owns the signal handlers.

Dagster installs its own SIGINT/SIGTERM handlers during a run and turns a signal
into an exception raised wherever Python happens to be. When that is inside a
garbage-collector callback (SQLAlchemy registers some) the exception is
"ignored" and the signal is lost, so a build would run on for minutes. The
wake-up file descriptor that :func:`signal.set_wakeup_fd` fills is written by
the interpreter itself for every signal, whichever handler runs, so
:func:`check` sees a SIGINT/SIGTERM even when the handler's exception was lost.
"""

from __future__ import annotations

import os
import signal
import threading
from contextlib import contextmanager

_STOP = {signal.SIGINT, signal.SIGTERM}
_read_fd: int | None = None
_seen: list[int] = []


@contextmanager
def watching():
    """Record SIGINT/SIGTERM for :func:`check` while the block runs (main thread only)."""
    global _read_fd
    if threading.current_thread() is not threading.main_thread() or _read_fd is not None:
        yield
        return
    read_fd, write_fd = os.pipe()
    os.set_blocking(read_fd, False)
    os.set_blocking(write_fd, False)
    previous = signal.set_wakeup_fd(write_fd, warn_on_full_buffer=False)
    _read_fd = read_fd
    _seen.clear()
    try:
        yield
    finally:
        signal.set_wakeup_fd(previous)
        _read_fd = None
        _seen.clear()
        os.close(read_fd)
        os.close(write_fd)


def _requested() -> int | None:
    """The first stop signal received inside :func:`watching`, or None."""
    if _read_fd is not None:
        try:
            _seen.extend(b for b in os.read(_read_fd, 512) if b in _STOP)
        except (BlockingIOError, OSError):
            pass
    return _seen[0] if _seen else None


def check() -> None:
    """Raise :class:`KeyboardInterrupt` if a stop signal arrived; cheap, call it often."""
    signum = _requested()
    if signum is not None:
        raise KeyboardInterrupt(signal.Signals(signum).name)
