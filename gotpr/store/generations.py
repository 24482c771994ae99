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

This module is the build's life cycle (join, publish, prune) and the readers'
resolution; the layout's names and folders, readers' holds, the checks of a generation
and the build claim live in private modules beside it (``_genpaths``, ``_genholds``,
``_genchecks``, ``_genclaims``), and every public name is importable from here.
"""

from __future__ import annotations

import contextlib
import contextvars
import datetime as dt
import json
import os
import shutil
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

from gotpr.errors import LockedError, WarehouseError
from gotpr.store import locks
from gotpr.store._genchecks import cells_fingerprint, index_fingerprint, index_ids, problems
from gotpr.store._genclaims import (
    busy_message,
    check_free,
    claim_live,
    claim_lock,
    fail,
    owner_pids,
    read_claim,
    release,
    update_claim,
    write_claim,
)
from gotpr.store._genholds import Hold, hold, remove_unheld
from gotpr.store._genpaths import (
    CLAIM,
    CURRENT,
    GEN,
    HISTORY_TABLES,
    HOLDS_DIR,
    INDEX_DIR,
    MANIFEST,
    PART,
    TABLES_DIR,
    check_city_name,
    cities,
    city_root,
    current,
    current_name,
    generation_number,
    generations,
    published_path,
    read_manifest,
    stagings,
)
from gotpr.store.atomic import atomic_file

__all__ = [
    "CLAIM", "CURRENT", "HISTORY_TABLES", "HOLDS_DIR", "INDEX_DIR", "MANIFEST", "PART",
    "TABLES_DIR", "Hold", "busy_message", "cells_fingerprint", "check_city_name",
    "check_free", "cities", "city_root", "claim_live", "current", "current_name",
    "discard_abandoned", "fail", "generation_number", "generations", "hold", "join", "kept",
    "leave", "pinned", "problems", "prune", "publish", "published_path", "read_claim",
    "read_manifest", "release", "resolve", "stagings", "update_claim",
]

#: Staging folders of running builds in this process: (root, city) -> [folder, users].
_STAGED: dict[tuple[str, str], list] = {}
_STAGED_LOCK = threading.Lock()
#: Generations a reader pinned (see :func:`pinned`), per context.
_PINS: contextvars.ContextVar[dict | None] = contextvars.ContextVar("gotpr_pins", default=None)


def _key(base: Path, city: str) -> tuple[str, str]:
    return str(Path(base).resolve()), city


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
    with claim_lock(base, city):
        claim = read_claim(base, city)
        if claim is not None and claim.get("run_id") == run_id:
            if claim.get("failed"):
                raise WarehouseError(f"run {run_id[:8]} of city {city!r} already failed; "
                                     "what it wrote is not published")
            staging = folder / claim["staging"]
            new = [p for p in owner_pids() if p not in claim["pids"]]
            if new:
                claim["pids"] = [*claim["pids"], *new]
                write_claim(base, city, claim)
        else:
            if claim_live(claim, instance):
                raise LockedError(busy_message(city, claim))
            discard_abandoned(base, city)
            numbers = [generation_number(p) or 0 for p in folder.iterdir()]
            n = max(numbers, default=0) + 1
            staging = folder / f".gen-{n:06d}.staging-{run_id[:8]}"
            _seed(staging, current(base, city), base, city)
            write_claim(base, city, {
                "run_id": run_id, "staging": staging.name, "generation": n,
                "pids": owner_pids(), "host": socket.gethostname(), "since": time.time(),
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
    if name and GEN.match(name) and current(base, city) is not None:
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
    with claim_lock(base, city):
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
            "cell_index": ({"cells": len(index_ids(index) or []),
                            "cells_fingerprint": index_fingerprint(index)}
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
    return [g for g in older if g not in keep_these and remove_unheld(g)]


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
