"""Lock files: one writer per city partition, and unique, recognisable temp names.

A lock is a file holding its holder's pid, host and start time, locked with
``flock``. The kernel drops an ``flock`` when its holder dies, so a lock left
by a killed process is stale by construction and the next taker simply
overwrites the pid it finds; the pid in the file is there for the message
that names who holds a live lock.
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import socket
import time
import uuid
from pathlib import Path

from gotpr.errors import LockedError

#: Reads of a busy lock's holder before its message says "another process" (0.05 s apart).
_HOLDER_READS = 20

#: ``.<name>.tmp-<pid>-<hex>`` and ``.<name>.old-<pid>-<hex>`` (ours; the pid says whether it
#: is stale; older writers left no pid), and ``.<name>.<pid>.<hex>.tmp`` (the label cache's).
_SIBLING = (
    re.compile(r"^\..+\.(?:tmp|old)-(?:(?P<pid>\d+)-)?[0-9a-f]{6,32}(?:\.\w+)?$"),
    re.compile(r"^\..+\.(?P<pid>\d+)\.[0-9a-f]{32}\.tmp$"),
)

#: A leftover without a pid in its name (written before pids were) is stale after this long.
LEGACY_STALE_S = 600.0


def unique_suffix(kind: str = "tmp") -> str:
    """``.tmp-<pid>-<hex>``: unique across processes and threads, and names its writer."""
    return f".{kind}-{os.getpid()}-{uuid.uuid4().hex[:12]}"


def temp_sibling(path: Path, kind: str = "tmp") -> Path:
    """A hidden sibling of ``path`` with a unique name, keeping its suffix (``.png``)."""
    path = Path(path)
    return path.with_name(f".{path.name}{unique_suffix(kind)}{path.suffix}")


def pid_alive(pid: int) -> bool:
    """Whether a process with ``pid`` exists on this host (a zombie counts as gone)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # exists, owned by someone else
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return True


def is_stale(path: Path, now: float | None = None) -> bool:
    """Whether a ``.tmp-*``/``.old-*`` leftover belongs to no running writer."""
    match = _match(Path(path).name)
    if match is None:
        return False
    if match["pid"] is not None:
        return not pid_alive(int(match["pid"]))
    try:
        age = (now or time.time()) - Path(path).lstat().st_mtime
    except FileNotFoundError:
        return False
    return age > LEGACY_STALE_S


def _match(name: str) -> re.Match | None:
    return next((m for m in (rx.match(name) for rx in _SIBLING) if m), None)


def is_leftover_name(name: str) -> bool:
    """Whether ``name`` looks like a temporary or moved-aside sibling of ours."""
    return _match(name) is not None


class FileLock:
    """An exclusive, process-level lock on ``path``.

    Parameters
    ----------
    path
        The lock file (created with its folder).
    what
        What is locked, for messages: ``"city 'kitti'"``.
    wait_s
        How long :meth:`acquire` waits for a live holder; 0 fails at once.
    doing
        What the holder is doing, for messages: ``"built"``.
    """

    def __init__(self, path: Path, what: str, wait_s: float = 0.0,
                 doing: str = "written") -> None:
        self.path = Path(path)
        self.what = what
        self.wait_s = wait_s
        self.doing = doing
        self._fd: int | None = None

    def holder(self) -> dict:
        """What the lock file says about its (last) holder; empty when unreadable."""
        try:
            return json.loads(self.path.read_text(encoding="utf-8") or "{}")
        except (OSError, ValueError):
            return {}

    def acquire(self) -> FileLock:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        deadline = time.monotonic() + self.wait_s
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except BlockingIOError:
                if time.monotonic() >= deadline:
                    os.close(fd)
                    raise LockedError(self._busy_message()) from None
                time.sleep(0.05)
        # Whatever a dead holder left in the file is overwritten: that is the stale break.
        info = {"pid": os.getpid(), "host": socket.gethostname(), "since": time.time()}
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps(info).encode(), 0)
        self._fd = fd
        return self

    def _busy_message(self) -> str:
        # The holder writes who it is just after taking the lock: a refusal in that moment
        # waits briefly for the name rather than saying "another process".
        info = self.holder()
        for _ in range(_HOLDER_READS):
            if "pid" in info:
                break
            time.sleep(0.05)
            info = self.holder()
        who = f"pid {info['pid']}" if "pid" in info else "another process"
        if "host" in info:
            who += f" on {info['host']}"
        since = ""
        if "since" in info:
            since = f" for {max(0.0, time.time() - float(info['since'])):.0f} s"
        waited = f" (waited {self.wait_s:g} s)" if self.wait_s else ""
        return (f"{self.what} is being {self.doing} by {who}{since}{waited}; wait for it to "
                f"finish "
                f"(lock file {self.path})")

    def release(self) -> None:
        if self._fd is None:
            return
        # The file stays: unlinking a flock file lets a waiter lock an orphaned inode.
        os.ftruncate(self._fd, 0)
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None

    def __enter__(self) -> FileLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
