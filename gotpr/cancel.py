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
import time
from contextlib import contextmanager

_STOP = {signal.SIGINT, signal.SIGTERM}
_local = threading.local()


class Cancelled(Exception):  # noqa: N818  (a stop, not an error of the work itself)
    """The work's :class:`Token` was cancelled (its client went away) or ran past its
    deadline; ``reason`` says which."""

    def __init__(self, reason: str):
        super().__init__(reason)
        self.reason = reason


class Token:
    """A request's budget: a deadline and a flag the request's owner may set.

    Work that runs under :func:`scope` sees it through :func:`check`, which long loops
    (GED pairs, joint-model batches) call between steps.
    """

    def __init__(self, budget_s: float | None = None):
        self.deadline = None if budget_s is None else time.monotonic() + budget_s
        self.budget_s = budget_s
        self._event = threading.Event()
        self.reason = ""

    def cancel(self, reason: str) -> None:
        if not self._event.is_set():
            self.reason = reason
            self._event.set()

    def remaining(self) -> float:
        return float("inf") if self.deadline is None else self.deadline - time.monotonic()

    @property
    def cancelled(self) -> bool:
        if not self._event.is_set() and self.remaining() <= 0:
            self.cancel(f"over its time budget of {self.budget_s:g} s")
        return self._event.is_set()

    def check(self) -> None:
        if self.cancelled:
            raise Cancelled(self.reason)

    def acquire(self, lock: threading.Lock, poll_s: float = 0.05) -> None:
        """Take ``lock``, giving up (:class:`Cancelled`) when the token is cancelled."""
        while not lock.acquire(timeout=max(0.001, min(poll_s, self.remaining()))):
            self.check()


@contextmanager
def scope(token: Token):
    """Make ``token`` this thread's current one for :func:`check`."""
    previous = getattr(_local, "token", None)
    _local.token = token
    try:
        yield token
    finally:
        _local.token = previous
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
    """Raise :class:`KeyboardInterrupt` if a stop signal arrived, :class:`Cancelled` if this
    thread's :class:`Token` was cancelled; cheap, call it often."""
    token = getattr(_local, "token", None)
    if token is not None:
        token.check()
    signum = _requested()
    if signum is not None:
        raise KeyboardInterrupt(signal.Signals(signum).name)
