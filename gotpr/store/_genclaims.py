"""The build claim of a city (``BUILD.json``): which run builds it, whether that run lives."""

from __future__ import annotations

import json
import multiprocessing
import os
import socket
import time
from pathlib import Path

from gotpr.errors import LockedError, WarehouseError
from gotpr.store import locks
from gotpr.store._genpaths import CLAIM, city_root
from gotpr.store.atomic import atomic_file


def claim_lock(base: Path, city: str) -> locks.FileLock:
    return locks.FileLock(Path(base) / "locks" / f"claim.city={city}.lock",
                          f"the build claim of city {city!r}", wait_s=60)


def read_claim(base: Path, city: str) -> dict | None:
    try:
        return json.loads((city_root(base, city) / CLAIM).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def write_claim(base: Path, city: str, claim: dict) -> None:
    with atomic_file(city_root(base, city) / CLAIM) as tmp:
        tmp.write_text(json.dumps(claim, indent=1, default=str), encoding="utf-8")


def owner_pids() -> list[int]:
    """This process, and the process that started it when it is a step worker."""
    pids = [os.getpid()]
    parent = multiprocessing.parent_process()
    if parent is not None and parent.pid:
        pids.append(parent.pid)
    return pids


def claim_live(claim: dict | None, instance=None) -> bool:
    """Whether the run holding a claim may still be writing.

    Dead when it failed, when the Dagster instance knows the run as finished, or when
    it ran on this host and none of the processes that took part in it lives.
    """
    if not claim or claim.get("failed"):
        return False
    if instance is not None:
        try:
            run = instance.get_run_by_id(claim["run_id"])
        except Exception:  # noqa: BLE001  an instance that cannot answer says nothing
            run = None
        if run is not None and run.is_finished:
            return False
    if claim.get("host") != socket.gethostname():
        return True
    return any(locks.pid_alive(int(p)) for p in claim.get("pids", []))


def busy_message(city: str, claim: dict) -> str:
    pids = claim.get("pids") or ["?"]
    since = max(0.0, time.time() - float(claim.get("since", time.time())))
    return (f"city {city!r} is being built by pid {pids[0]} on {claim.get('host', '?')} "
            f"(run {str(claim.get('run_id', '?'))[:8]}) for {since:.0f} s; wait for it to "
            f"finish")


def check_free(base: Path, city: str, instance=None) -> None:
    """Raise :class:`LockedError` when a live build holds ``city``."""
    claim = read_claim(base, city)
    if claim_live(claim, instance):
        raise LockedError(busy_message(city, claim))


def update_claim(base: Path, city: str, run_id: str, **fields) -> None:
    """Record ``fields`` in the claim of run ``run_id`` (the snapshot a refresh starts)."""
    with claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or claim.get("run_id") != run_id:
            raise WarehouseError(f"city {city!r} is not being built by run {run_id[:8]}")
        claim.update(fields)
        write_claim(base, city, claim)


def fail(base: Path, city: str, run_id: str) -> dict | None:
    """Mark the build of run ``run_id`` failed: nothing of it will be published, and the
    next build may start at once. Returns the claim, or None when it was not this run's."""
    with claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or claim.get("run_id") != run_id:
            return None
        claim["failed"] = True
        write_claim(base, city, claim)
        return claim


def release(base: Path, city: str, *, pid: int | None = None) -> bool:
    """Drop a claim this process took part in (the CLI, after its in-process run)."""
    pid = os.getpid() if pid is None else pid
    with claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or pid not in claim.get("pids", []):
            return False
        (city_root(base, city) / CLAIM).unlink(missing_ok=True)
        return True
