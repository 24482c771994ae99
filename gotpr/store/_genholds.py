"""Readers' holds on published generations: a held generation is never pruned."""

from __future__ import annotations

import fcntl
import os
import shutil
from pathlib import Path

from gotpr.errors import WarehouseError
from gotpr.store._genpaths import HOLDS_DIR


class Hold:
    """A process's shared lock on one published generation: :func:`prune` leaves a held
    generation alone. Released by :meth:`release`, when the object is collected, or when
    the process ends (the kernel drops the lock)."""

    def __init__(self, gen: Path, fd: int | None):
        self.generation = gen
        self._fd: int | None = fd

    def release(self) -> None:
        fd, self._fd = self._fd, None
        if fd is not None:
            os.close(fd)

    def __del__(self) -> None:
        self.release()


def _hold_file(gen: Path) -> Path:
    return gen.parent / HOLDS_DIR / gen.name


def hold(gen: Path) -> Hold:
    """Hold the published generation ``gen`` for as long as the returned :class:`Hold`
    lives: a reader that reads some of its files later (a server's map features) keeps
    them, however many generations are published meanwhile.

    A process that may not write the city's folder (a read-only warehouse) holds
    nothing: it cannot keep a pruner out.

    Raises
    ------
    WarehouseError
        ``gen`` was removed before the hold was taken (open the city again).
    """
    path = _hold_file(Path(gen))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:  # a warehouse this process may only read: no hold, as before holds
        return Hold(Path(gen), None)
    try:
        # Waits for a prune that is removing this very generation, then sees it gone.
        fcntl.flock(fd, fcntl.LOCK_SH)
        if not Path(gen).is_dir():
            raise WarehouseError(f"generation {Path(gen).name} of city "
                                 f"{Path(gen).parent.name!r} was removed while it was "
                                 "opened; open the city again")
    except BaseException:
        os.close(fd)
        raise
    return Hold(Path(gen), fd)


def remove_unheld(gen: Path) -> bool:
    """Remove ``gen`` unless some process holds it (:func:`hold`); whether it was removed."""
    path = _hold_file(gen)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            return False
        shutil.rmtree(gen, ignore_errors=True)
        path.unlink(missing_ok=True)
        return True
    finally:
        os.close(fd)
