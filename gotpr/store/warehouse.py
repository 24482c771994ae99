"""The warehouse: Parquet per table and city partition, DuckDB views over them.

A city's partitions live in its build generation
(``<root>/cities/<city>/gen-<n>/tables/<table>/part-0.parquet``, see
:mod:`gotpr.store.generations`); a partition that belongs to no city (the
cross-city ``report``, partition ``all``) and cities built before generations
existed use ``<root>/parquet/<table>/city=<city>/part-0.parquet``. Plots go under
``<root>/artifacts/<city>/``; ``gotpr.duckdb`` holds views only (refreshed once per
build by :func:`gotpr.store.sql.refresh_views`, not by each write). Each partition is written into a
uniquely named temporary sibling folder and swapped in with a rename under the
partition's lock, so readers and parallel runs never see a half-written
partition, and a failed write leaves the previous partition in place. Siblings
that a killed writer left (``.city=X.tmp-<pid>-*``, ``.city=X.old-<pid>-*``)
are removed at the next write of that partition.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from gotpr import settings
from gotpr.errors import NotBuiltError, WarehouseError
from gotpr.store import generations, locks, schema
from gotpr.store.atomic import atomic_dir

#: How long a partition write waits for another writer's swap (a rename or two).
SWAP_WAIT_S = 120.0


def root(path: Path | None = None) -> Path:
    return Path(path) if path is not None else settings.warehouse_dir()


#: The one Parquet file of a city partition; only the store and the IO manager name it.
PART_FILE = "part-0.parquet"


def partition_dir(table: str, city: str, warehouse: Path | None = None) -> Path:
    """The folder of one city partition: in the city's generation (the one this context
    pinned, the staging one of a build running here, else the current one), or in the
    legacy ``parquet/`` layout for a city without generations."""
    base = root(warehouse)
    gen = generations.resolve(base, city)
    if gen is None:
        return base / "parquet" / table / f"city={city}"
    return gen / generations.TABLES_DIR / table


def pinned(city: str, warehouse: Path | None = None, *, folder: Path | None = None):
    """Context manager: every read of ``city`` inside it goes to one generation (``folder``,
    a generation an earlier pin yielded, or the one resolved now)."""
    return generations.pinned(root(warehouse), city, folder)


def hold(folder: Path | None) -> generations.Hold | None:
    """Hold a generation ``pinned`` yielded so that pruning leaves it (None: a city in the
    legacy layout, which has no generations)."""
    return None if folder is None else generations.hold(folder)


def partition_file(table: str, city: str, warehouse: Path | None = None) -> Path:
    """The Parquet file of one city partition of ``table`` (it may not exist yet)."""
    return partition_dir(table, city, warehouse) / PART_FILE


def artifact_dir(city: str, warehouse: Path | None = None) -> Path:
    path = root(warehouse) / "artifacts" / generations.check_city_name(city)
    path.mkdir(parents=True, exist_ok=True)
    return path


def lock_path(name: str, warehouse: Path | None = None) -> Path:
    """The lock file called ``name`` (a city build, a partition, the views file)."""
    return root(warehouse) / "locks" / f"{name}.lock"


def partition_lock(table: str, city: str, warehouse: Path | None = None,
                   wait_s: float = SWAP_WAIT_S) -> locks.FileLock:
    """The lock serialising swaps (and leftover removal) of one partition."""
    return locks.FileLock(lock_path(f"{table}.city={city}", warehouse),
                          f"partition {table}/city={city}", wait_s=wait_s)


def leftovers(warehouse: Path | None = None, *, city: str | None = None,
              stale_only: bool = True, only_copies: bool = False) -> list[Path]:
    """Temporary and moved-aside siblings under ``parquet/`` and ``artifacts/``.

    Parameters
    ----------
    city
        Only those of this city's partitions and artifacts; None for all.
    stale_only
        Keep only those whose writer is gone (see :func:`gotpr.store.locks.is_stale`).
    only_copies
        Also list moved-aside folders that are the only copy of their target
        (:func:`only_copy`); they are never to be removed.
    """
    base = root(warehouse)
    found = []
    for top in (base / "parquet", base / "artifacts", base / "cities"):
        if not top.exists():
            continue
        for parent, dirs, files in os.walk(top):
            for name in [*dirs, *files]:
                if locks.is_leftover_name(name):
                    found.append(Path(parent) / name)
            dirs[:] = [d for d in dirs if not locks.is_leftover_name(d)]
    if city is not None:
        found = [p for p in found if _belongs_to(p.relative_to(base), city)]
    return sorted(p for p in found if (not stale_only or locks.is_stale(p))
                  and (only_copies or not only_copy(p)))


def only_copy(path: Path) -> bool:
    """Whether a moved-aside ``.<name>.old-*`` folder is all that is left of ``<name>``
    (a writer killed between its two renames): it is kept, never removed as a leftover."""
    match = re.match(r"^\.(?P<name>.+)\.old-(?:\d+-)?[0-9a-f]{6,32}(?:\.\w+)?$", path.name)
    return bool(match) and not (path.parent / match["name"]).exists()


def _belongs_to(relative: Path, city: str) -> bool:
    parts = relative.parts
    if parts[0] in ("artifacts", "cities"):
        return len(parts) > 2 and parts[1] == city
    # parquet/<table>/.city=<city>.tmp-* or parquet/<table>/city=<city>/.<file>
    return len(parts) > 2 and (parts[2] == f"city={city}"
                               or parts[2].startswith(f".city={city}."))


def remove_path(path: Path) -> None:
    """Remove a file or a folder tree; already gone is fine."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _remove_stale_siblings(final: Path) -> list[Path]:
    stale = [p for p in final.parent.glob(f".{final.name}.*")
             if locks.is_leftover_name(p.name) and locks.is_stale(p) and not only_copy(p)]
    if final.exists():  # files a killed writer left inside the partition (label cache)
        stale += [p for p in final.glob(".*") if locks.is_stale(p)]
    for path in stale:
        remove_path(path)
    return stale


def _to_arrow(table: str, frame: pd.DataFrame) -> pa.Table:
    target = schema.TABLES.get(table)
    if target is None:
        return pa.Table.from_pandas(frame, preserve_index=False)
    missing = [n for n in target.names if n not in frame.columns]
    if missing:
        raise WarehouseError(f"table {table!r}: frame lacks columns {missing}")
    return pa.Table.from_pandas(frame[target.names], schema=target, preserve_index=False)


def write_table(table: str, city: str, frame: pd.DataFrame, warehouse: Path | None = None) -> Path:
    """Write one city partition atomically; returns the Parquet file path.

    GeoDataFrames are written as GeoParquet (geometry as WKB with its metadata).
    Frames of a table named in :mod:`gotpr.store.schema` are cast to its columns.
    """
    final = partition_dir(table, city, warehouse)
    final.parent.mkdir(parents=True, exist_ok=True)
    # Written into a unique hidden sibling, swapped in under the partition's lock.
    with atomic_dir(final, swap_lock=partition_lock(table, city, warehouse)) as tmp:
        target = tmp / PART_FILE
        # geopandas is imported only where a GeoDataFrame can exist: importing it is a
        # large share of a one-off `gotpr locate`, and the query never needs it.
        if type(frame).__name__ == "GeoDataFrame":
            frame.to_parquet(target, index=False, compression="zstd")
        else:
            pq.write_table(_to_arrow(table, frame), target, compression="zstd")
    # After the swap: a moved-aside folder a killed writer left is no longer the only copy.
    with partition_lock(table, city, warehouse):
        _remove_stale_siblings(final)
    return final / PART_FILE


def read_table(table: str, city: str, warehouse: Path | None = None) -> pd.DataFrame:
    """One city partition as a DataFrame (GeoDataFrame for ``osm_features``)."""
    path = _built_partition(table, city, warehouse)
    try:
        if table == "osm_features":
            import geopandas as gpd

            return gpd.read_parquet(path)
        return pq.read_table(path).to_pandas()
    except (OSError, pa.ArrowException, ValueError) as exc:  # truncated or not Parquet
        reason = " ".join(str(exc).split())[:200]
        raise WarehouseError(f"table {table!r} of city {city!r} is unreadable at {path} "
                             f"({reason}); rebuild it (gotpr build {city})") from exc


def read_columns(table: str, city: str, columns: list[str],
                 warehouse: Path | None = None) -> pa.Table:
    """Some columns of one city partition as an Arrow table, read with pyarrow alone.

    Geometry stays WKB bytes (no geopandas import): what a reader on the query
    path wants, such as the map features (:mod:`gotpr.store.features`).

    Raises
    ------
    NotBuiltError
        When the city has no partition of ``table``.
    """
    return pq.read_table(_built_partition(table, city, warehouse), columns=columns)


def _built_partition(table: str, city: str, warehouse: Path | None) -> Path:
    """The Parquet file of one city partition, or :class:`NotBuiltError` saying what to
    build when it is not there."""
    path = partition_file(table, city, warehouse)
    if not path.exists():
        raise NotBuiltError(
            f"table {table!r} has no partition for city {city!r} at {path}; "
            f"materialize the {table!r} asset for {city!r} first (gotpr build {city})"
        )
    return path


def has_table(table: str, city: str, warehouse: Path | None = None) -> bool:
    return partition_file(table, city, warehouse).exists()


def drop_partition(table: str, city: str, warehouse: Path | None = None) -> None:
    with partition_lock(table, city, warehouse):
        shutil.rmtree(partition_dir(table, city, warehouse), ignore_errors=True)


def partition_bytes(table: str, city: str, warehouse: Path | None = None) -> int:
    folder = partition_dir(table, city, warehouse)
    return sum(p.stat().st_size for p in folder.glob("*.parquet")) if folder.exists() else 0


def tables(warehouse: Path | None = None) -> list[str]:
    """Every table with a partition: in a current generation or in the legacy layout."""
    base = root(warehouse)
    names = set()
    if (base / "parquet").exists():
        names.update(p.name for p in (base / "parquet").iterdir() if p.is_dir())
    for city in generations.cities(base):
        folder = generations.resolve(base, city) / generations.TABLES_DIR
        if folder.is_dir():
            names.update(p.name for p in folder.iterdir() if (p / "part-0.parquet").is_file())
    return sorted(names)


def partition_files(table: str, warehouse: Path | None = None) -> list[Path]:
    """The Parquet file of ``table`` for each city that has one (current generations, and
    the legacy layout for partitions of no city with a generation), sorted by path."""
    base = root(warehouse)
    with_gen = set(generations.cities(base))
    files = [p for p in sorted((base / "parquet" / table).glob("city=*/part-0.parquet"))
             if p.parent.name.removeprefix("city=") not in with_gen]
    for city in sorted(with_gen):
        part = generations.resolve(base, city) / generations.TABLES_DIR / table / "part-0.parquet"
        if part.is_file():
            files.append(part)
    return files
