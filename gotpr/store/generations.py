"""City generations: one build's tables and index, published together by one rename.

Layout under the warehouse root::

    cities/<city>/CURRENT                      "gen-000007": the generation readers open
    cities/<city>/gen-000007/                  published; never written again
        MANIFEST.json                          what it holds (tables, index, snapshot)
        tables/<table>/part-0.parquet          every city table, label vectors included
        cell_index/                            the FAISS index and its attachments
    cities/<city>/.gen-000008.staging-<run>/   the build in progress (a copy by hard links)
    cities/<city>/BUILD.json                   the claim: which run builds the city

A build *joins* its city (:func:`join`, from the pipeline's resources in every step):
the first step of a run claims the city (a second run of the same city is refused
while the claim's run lives), removes stagings that dead builds left, and seeds a
new staging generation with hard links to the current one, so tables a run does not
rebuild carry over. Every write and every read of the run's steps resolves to the
staging folder. :func:`publish` (the ``snapshots`` asset, after every blocking
check) checks the staging generation, renames it to ``gen-<n>`` and swaps
``CURRENT`` with an atomic rename: before that moment readers see the previous
generation whole, after it the new one whole. A failed or killed build leaves
``CURRENT`` as it was; its staging folder is recognisable by name and is removed by
the next build of the city (or ``gotpr doctor --fix``).

Readers outside a build resolve the current generation once (:func:`pinned`) and
keep it, so a publish between two of their reads cannot mix generations. A city
that was built before generations existed (``parquet/<table>/city=<c>/``) is read
in that layout until its first build here, which seeds its first generation from it.

Files of a generation are shared by hard links with the next staging, so nothing
may modify a warehouse file in place: every writer replaces files (write aside, then
rename; :mod:`gotpr.store.atomic`).
"""

from __future__ import annotations

import contextlib
import contextvars
import datetime as dt
import fcntl
import hashlib
import json
import multiprocessing
import os
import re
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from gotpr.errors import LockedError, WarehouseError
from gotpr.store import locks
from gotpr.store.atomic import atomic_file

CURRENT = "CURRENT"
CLAIM = "BUILD.json"
MANIFEST = "MANIFEST.json"
TABLES_DIR = "tables"
INDEX_DIR = "cell_index"
PART = "part-0.parquet"
#: Folder of a city holding one lock file per generation that readers hold (:func:`hold`).
HOLDS_DIR = "holds"
#: The tables of a refresh whose superseded versions stay queryable (``<table>_history``).
HISTORY_TABLES: tuple[str, ...] = (
    "osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_terms",
    "scene_node_geoms",
)

_GEN = re.compile(r"^gen-(\d{6})$")
_STAGING = re.compile(r"^\.gen-(\d{6})\.staging-([0-9A-Za-z-]+)$")
#: City names that can be folder names: no separators, no ``..``.
_CITY_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")

#: Staging folders of running builds in this process: (root, city) -> [folder, users].
_STAGED: dict[tuple[str, str], list] = {}
_STAGED_LOCK = threading.Lock()
#: Generations a reader pinned (see :func:`pinned`), per context.
_PINS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("gotpr_pins", default=None)


def check_city_name(city: str) -> str:
    """``city`` when it is a plain name; a :class:`WarehouseError` for ``../x`` and the like."""
    if not isinstance(city, str) or not _CITY_NAME.match(city) or ".." in city:
        raise WarehouseError(f"not a city name: {city!r} (letters, digits, '_', '-', '.')")
    return city


def city_root(base: Path, city: str) -> Path:
    return Path(base) / "cities" / check_city_name(city)


def _key(base: Path, city: str) -> tuple[str, str]:
    return str(Path(base).resolve()), city


def generation_number(folder: Path) -> int | None:
    match = _GEN.match(folder.name) or _STAGING.match(folder.name)
    return int(match[1]) if match else None


def current(base: Path, city: str) -> Path | None:
    """The published generation ``CURRENT`` names, or None (never built, or it is gone)."""
    folder = city_root(base, city)
    try:
        name = (folder / CURRENT).read_text(encoding="utf-8").strip()
    except FileNotFoundError:
        return None
    if not _GEN.match(name):
        return None
    gen = folder / name
    return gen if gen.is_dir() else None


def current_name(base: Path, city: str) -> str | None:
    """What ``CURRENT`` says, whether or not that folder exists."""
    try:
        return (city_root(base, city) / CURRENT).read_text(encoding="utf-8").strip() or None
    except FileNotFoundError:
        return None


def resolve(base: Path, city: str) -> Path | None:
    """The generation folder a read or write of ``city`` goes to, or None (legacy layout).

    The staging folder of a build running in this process first (its steps read what
    they wrote, and a build never writes into a published generation), then a pin of
    this context (:func:`pinned`), then the current generation.
    """
    key = _key(base, check_city_name(city))
    staged = _STAGED.get(key)
    if staged is not None:
        return staged[0]
    pins = _PINS.get()
    if pins and key in pins:
        return pins[key]
    return current(base, city)


@contextlib.contextmanager
def pinned(base: Path, city: str, folder: Path | None = None) -> Iterator[Path | None]:
    """Resolve ``city``'s generation once (or take ``folder``, one resolved before); every
    read inside the block goes there."""
    key = _key(base, check_city_name(city))
    folder = folder if folder is not None else resolve(base, city)
    pins = dict(_PINS.get() or {})
    pins[key] = folder
    token = _PINS.set(pins)
    try:
        yield folder
    finally:
        _PINS.reset(token)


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


def _remove_unheld(gen: Path) -> bool:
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


def cities(base: Path) -> list[str]:
    """Cities with a current generation."""
    top = Path(base) / "cities"
    if not top.is_dir():
        return []
    return sorted(p.name for p in top.iterdir()
                  if p.is_dir() and _CITY_NAME.match(p.name) and current(base, p.name))


def generations(base: Path, city: str) -> list[Path]:
    """Published generation folders of ``city``, oldest first."""
    folder = city_root(base, city)
    if not folder.is_dir():
        return []
    return sorted((p for p in folder.iterdir() if _GEN.match(p.name) and p.is_dir()),
                  key=lambda p: p.name)


def stagings(base: Path, city: str) -> list[Path]:
    folder = city_root(base, city)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if _STAGING.match(p.name))


def published_path(path: Path) -> Path:
    """Where a file written in a staging generation lies once the generation is published
    (``.gen-000008.staging-<run>/x`` -> ``gen-000008/x``); other paths unchanged."""
    parts = list(Path(path).parts)
    for i, part in enumerate(parts):
        match = _STAGING.match(part)
        if match:
            parts[i] = f"gen-{match[1]}"
    return Path(*parts)


def read_manifest(gen: Path) -> dict:
    try:
        return json.loads((Path(gen) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


# --------------------------------------------------------------------------- fingerprints


def cells_fingerprint(cells_file: Path) -> str | None:
    """A hash of a cells table's ids and positions: an index belongs to exactly these cells."""
    import numpy as np
    import pyarrow.parquet as pq

    if not Path(cells_file).is_file():
        return None
    table = pq.read_table(cells_file, columns=["cell_id", "lat", "lon"])
    digest = hashlib.sha256()
    for name in ("cell_id", "lat", "lon"):
        column = table.column(name).combine_chunks().to_numpy(zero_copy_only=False)
        digest.update(np.ascontiguousarray(column).tobytes())
    return f"sha256:{digest.hexdigest()[:32]}"


def _index_ids(index: Path) -> list | None:
    import numpy as np

    try:
        return np.load(index / "ids.npy", allow_pickle=False).tolist()
    except (OSError, ValueError):
        return None


def problems(gen: Path) -> list[str]:
    """What is wrong with a generation: missing files its manifest lists, an index of
    other cells than its table. Empty when it is whole (a staging folder has no manifest
    yet: only its index is checked against its cells)."""
    import pyarrow.parquet as pq

    gen = Path(gen)
    found = []
    manifest = read_manifest(gen)
    for table in manifest.get("tables", {}):
        if not (gen / TABLES_DIR / table / PART).is_file():
            found.append(f"table {table} is missing ({gen / TABLES_DIR / table / PART})")
    index = gen / INDEX_DIR
    cells_file = gen / TABLES_DIR / "cells" / PART
    if manifest.get("cell_index") and not (index / "index.json").is_file():
        found.append(f"the cell index is missing ({index})")
    if (index / "index.json").is_file() and cells_file.is_file():
        ids = _index_ids(index)
        cells = pq.read_table(cells_file, columns=["cell_id"]).column("cell_id").to_pylist()
        if ids is None:
            found.append(f"the cell index's ids are unreadable ({index / 'ids.npy'})")
        elif sorted(ids) != sorted(cells):
            found.append(f"the cell index holds {len(ids)} cells, the cells table "
                         f"{len(cells)} (the index was built from other cells)")
        else:
            recorded = _index_fingerprint(index)
            if recorded is not None and recorded != cells_fingerprint(cells_file):
                found.append("the cell index was built from other cells than the cells table "
                             "(same ids, other positions)")
    return found


def _index_fingerprint(index: Path) -> str | None:
    try:
        meta = json.loads((index / "index.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return (meta.get("built_with") or {}).get("cells_fingerprint")


# --------------------------------------------------------------------------- the claim


def _claim_lock(base: Path, city: str) -> locks.FileLock:
    return locks.FileLock(Path(base) / "locks" / f"claim.city={city}.lock",
                          f"the build claim of city {city!r}", wait_s=60)


def read_claim(base: Path, city: str) -> dict | None:
    try:
        return json.loads((city_root(base, city) / CLAIM).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def _write_claim(base: Path, city: str, claim: dict) -> None:
    with atomic_file(city_root(base, city) / CLAIM) as tmp:
        tmp.write_text(json.dumps(claim, indent=1, default=str), encoding="utf-8")


def _owner_pids() -> list[int]:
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


def join(base: Path, city: str, run_id: str, *, instance=None) -> Path:
    """Take part in the build of ``city`` by run ``run_id``; returns its staging folder.

    The first call of a run claims the city and seeds the staging generation; later
    calls (other steps, other processes) find the claim theirs. Until :func:`leave`,
    reads and writes of ``city`` in this process go to the staging folder.

    Raises
    ------
    LockedError
        Another live run holds the city.
    WarehouseError
        This run already failed (its claim is marked so).
    """
    base = Path(base).resolve()
    folder = city_root(base, city)
    folder.mkdir(parents=True, exist_ok=True)
    with _claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is not None and claim.get("run_id") == run_id:
            if claim.get("failed"):
                raise WarehouseError(f"run {run_id[:8]} of city {city!r} already failed; "
                                     "what it wrote is not published")
            staging = folder / claim["staging"]
            new = [p for p in _owner_pids() if p not in claim["pids"]]
            if new:
                claim["pids"] = [*claim["pids"], *new]
                _write_claim(base, city, claim)
        else:
            if claim_live(claim, instance):
                raise LockedError(busy_message(city, claim))
            discard_abandoned(base, city)
            numbers = [generation_number(p) or 0 for p in folder.iterdir()]
            n = max(numbers, default=0) + 1
            staging = folder / f".gen-{n:06d}.staging-{run_id[:8]}"
            _seed(staging, current(base, city), base, city)
            _write_claim(base, city, {
                "run_id": run_id, "staging": staging.name, "generation": n,
                "pids": _owner_pids(), "host": socket.gethostname(), "since": time.time(),
            })
    with _STAGED_LOCK:
        entry = _STAGED.setdefault(_key(base, city), [staging, 0])
        entry[0] = staging
        entry[1] += 1
    return staging


def leave(base: Path, city: str) -> None:
    """The end of one :func:`join` in this process."""
    with _STAGED_LOCK:
        key = _key(base, city)
        entry = _STAGED.get(key)
        if entry is not None:
            entry[1] -= 1
            if entry[1] <= 0:
                del _STAGED[key]


def update_claim(base: Path, city: str, run_id: str, **fields) -> None:
    """Record ``fields`` in the claim of run ``run_id`` (the snapshot a refresh starts)."""
    with _claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or claim.get("run_id") != run_id:
            raise WarehouseError(f"city {city!r} is not being built by run {run_id[:8]}")
        claim.update(fields)
        _write_claim(base, city, claim)


def fail(base: Path, city: str, run_id: str) -> dict | None:
    """Mark the build of run ``run_id`` failed: nothing of it will be published, and the
    next build may start at once. Returns the claim, or None when it was not this run's."""
    with _claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or claim.get("run_id") != run_id:
            return None
        claim["failed"] = True
        _write_claim(base, city, claim)
        return claim


def release(base: Path, city: str, *, pid: int | None = None) -> bool:
    """Drop a claim this process took part in (the CLI, after its in-process run)."""
    pid = os.getpid() if pid is None else pid
    with _claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or pid not in claim.get("pids", []):
            return False
        (city_root(base, city) / CLAIM).unlink(missing_ok=True)
        return True


def discard_abandoned(base: Path, city: str, instance=None) -> list[Path]:
    """Remove the staging folders of builds that no longer run (and published
    generations newer than ``CURRENT``, whose publish was cut short). Never the current
    generation or an older one."""
    claim = read_claim(base, city)
    live = claim.get("staging") if claim_live(claim, instance) else None
    name = current_name(base, city)
    removed = []
    for path in stagings(base, city):
        if path.name != live:
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    if name and _GEN.match(name) and current(base, city) is not None:
        for gen in generations(base, city):
            if gen.name > name:
                shutil.rmtree(gen, ignore_errors=True)
                removed.append(gen)
    return removed


def _seed(staging: Path, gen: Path | None, base: Path, city: str) -> None:
    """Fill ``staging`` with hard links to ``gen`` (or to the legacy partitions)."""
    tmp = staging.with_name(staging.name + ".seeding")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        if gen is not None:
            for item in (TABLES_DIR, INDEX_DIR):
                if (gen / item).is_dir():
                    _link_tree(gen / item, tmp / item)
        else:
            for part in sorted((Path(base) / "parquet").glob(f"*/city={city}/{PART}")):
                _link_file(part, tmp / TABLES_DIR / part.parent.parent.name / PART)
            legacy_index = Path(base) / "artifacts" / city / INDEX_DIR
            if legacy_index.is_dir():
                _link_tree(legacy_index, tmp / INDEX_DIR)
        os.replace(tmp, staging)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _link_tree(src: Path, dst: Path) -> None:
    for parent, dirs, files in os.walk(src):
        dirs[:] = [d for d in dirs if not locks.is_leftover_name(d)]
        rel = Path(parent).relative_to(src)
        for name in files:
            if not locks.is_leftover_name(name):
                _link_file(Path(parent) / name, dst / rel / name)


def _link_file(src: Path, dst: Path) -> None:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        os.link(src, dst)
    except OSError:  # a file system without hard links: copy
        shutil.copy2(src, dst)


# --------------------------------------------------------------------------- publishing


def publish(base: Path, city: str, run_id: str, *, snapshot_id: str | None = None,
            keep: int = 4) -> dict:
    """Make the staging generation of run ``run_id`` the current one.

    A cell index that was carried over from an earlier generation but no longer fits
    the cells (a run that rebuilt the scene tables without the retrieval group) is left
    out, so the generation never pairs cells with another build's index.

    Returns
    -------
    dict
        The manifest, with ``dropped`` (what was left out) and ``pruned`` (old
        generations removed).

    Raises
    ------
    WarehouseError
        The city is not being built by this run, or the index does not fit and was
        built in this very run.
    """
    import pyarrow.parquet as pq

    base = Path(base).resolve()
    folder = city_root(base, city)
    with _claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is None or claim.get("run_id") != run_id or claim.get("failed"):
            raise WarehouseError(f"city {city!r} is not being built by run {run_id[:8]}; "
                                 "nothing to publish")
        staging = folder / claim["staging"]
        dropped = []
        bad = problems(staging)
        if bad and (staging / INDEX_DIR).is_dir():
            shutil.rmtree(staging / INDEX_DIR)
            dropped.append(INDEX_DIR)
            bad = problems(staging)
        if bad:
            raise WarehouseError(f"city {city!r}: the new generation is inconsistent: "
                                 + "; ".join(bad))
        tables = {}
        for part in sorted((staging / TABLES_DIR).glob(f"*/{PART}")):
            tables[part.parent.name] = {"rows": pq.ParquetFile(part).metadata.num_rows,
                                        "bytes": part.stat().st_size}
        index = staging / INDEX_DIR
        n = int(claim["generation"])
        manifest = {
            "city": city, "generation": n, "run_id": run_id,
            "published_at": dt.datetime.now(dt.UTC).isoformat(),
            "snapshot_id": snapshot_id, "tables": tables,
            "cell_index": ({"cells": len(_index_ids(index) or []),
                            "cells_fingerprint": _index_fingerprint(index)}
                           if (index / "index.json").is_file() else None),
        }
        with atomic_file(staging / MANIFEST) as tmp:
            tmp.write_text(json.dumps(manifest, indent=1), encoding="utf-8")
        gen = folder / f"gen-{n:06d}"
        os.replace(staging, gen)
        # The one step that publishes: readers see the old generation or the new one.
        with atomic_file(folder / CURRENT) as tmp:
            tmp.write_text(gen.name + "\n", encoding="utf-8")
        (folder / CLAIM).unlink(missing_ok=True)
    with _STAGED_LOCK:
        entry = _STAGED.get(_key(base, city))
        if entry is not None:
            entry[0] = gen
    manifest["dropped"] = dropped
    manifest["pruned"] = [p.name for p in prune(base, city, keep=keep)]
    return manifest


def prune(base: Path, city: str, *, keep: int) -> list[Path]:
    """Remove generations older than ``CURRENT`` beyond the newest ``keep`` of them that
    hold distinct snapshots (the newest generation of each snapshot is the one kept),
    except those a live reader holds (:func:`hold`); returns those removed."""
    name = current_name(base, city)
    older = [g for g in generations(base, city) if name and g.name < name]
    seen: set = {read_manifest(current(base, city)).get("snapshot_id")} if name else set()
    keep_these = []
    for gen in reversed(older):
        sid = read_manifest(gen).get("snapshot_id")
        if sid not in seen and len(keep_these) < keep:
            keep_these.append(gen)
            seen.add(sid)
    return [g for g in older if g not in keep_these and _remove_unheld(g)]


def kept(base: Path, city: str) -> list[tuple[str, Path]]:
    """``(snapshot_id, generation)`` of the superseded snapshots kept, oldest first."""
    cur = current(base, city)
    if cur is None:
        return []
    current_sid = read_manifest(cur).get("snapshot_id")
    found: dict[str, Path] = {}
    for gen in generations(base, city):
        sid = read_manifest(gen).get("snapshot_id")
        if gen.name < cur.name and sid and sid != current_sid:
            found[sid] = gen  # the newest generation of a snapshot wins
    return sorted(found.items(), key=lambda item: item[1].name)
