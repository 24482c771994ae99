"""Child processes the project's own tools start (a ``gotpr serve`` under test or under
a benchmark): stopped as a user would, then for sure."""

from __future__ import annotations

import os
import signal
import subprocess


def stop_process(proc: subprocess.Popen, *, grace_s: float = 30.0) -> None:
    """Stop ``proc`` if it still runs: SIGTERM (a server shuts down gracefully), then
    SIGKILL after ``grace_s`` seconds; returns once it has exited."""
    if proc.poll() is not None:
        return
    os.kill(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=grace_s)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=grace_s)
