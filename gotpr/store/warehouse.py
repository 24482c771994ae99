"""The warehouse: Parquet per table and city partition, DuckDB views over them.

Layout: ``<root>/parquet/<table>/city=<city>/part-0.parquet`` plus artifacts
(indexes, plots) under ``<root>/artifacts/<city>/`` and ``gotpr.duckdb`` (views
only, rewritten after every partition write). Each partition is written into a
uniquely named temporary sibling folder and swapped in with a rename under the
partition's lock, so readers and parallel runs never see a half-written
partition, and a failed write leaves the previous partition in place. Siblings
that a killed writer left (``.city=X.tmp-<pid>-*``, ``.city=X.old-<pid>-*``)
are removed at the next write of that partition.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from gotpr import settings
from gotpr.errors import NotBuiltError, WarehouseError
from gotpr.store import locks, schema
from gotpr.store.atomic import atomic_dir

#: How long a partition write waits for another writer's swap (a rename or two).
SWAP_WAIT_S = 120.0


def root(path: Path | None = None) -> Path:
    return Path(path) if path is not None else settings.warehouse_dir()


#: The one Parquet file of a city partition; only the store and the IO manager name it.
PART_FILE = "part-0.parquet"


def partition_dir(table: str, city: str, warehouse: Path | None = None) -> Path:
    return root(warehouse) / "parquet" / table / f"city={city}"


def partition_file(table: str, city: str, warehouse: Path | None = None) -> Path:
    """The Parquet file of one city partition of ``table`` (it may not exist yet)."""
    return partition_dir(table, city, warehouse) / PART_FILE


def artifact_dir(city: str, warehouse: Path | None = None) -> Path:
    path = root(warehouse) / "artifacts" / city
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
              stale_only: bool = True) -> list[Path]:
    """Temporary and moved-aside siblings under ``parquet/`` and ``artifacts/``.

    Parameters
    ----------
    city
        Only those of this city's partitions and artifacts; None for all.
    stale_only
        Keep only those whose writer is gone (see :func:`gotpr.store.locks.is_stale`).
    """
    base = root(warehouse)
    found = []
    for top in (base / "parquet", base / "artifacts"):
        if not top.exists():
            continue
        for parent, dirs, files in os.walk(top):
            for name in [*dirs, *files]:
                if locks.is_leftover_name(name):
                    found.append(Path(parent) / name)
            dirs[:] = [d for d in dirs if not locks.is_leftover_name(d)]
    if city is not None:
        found = [p for p in found if _belongs_to(p.relative_to(base), city)]
    return sorted(p for p in found if not stale_only or locks.is_stale(p))


def _belongs_to(relative: Path, city: str) -> bool:
    parts = relative.parts
    if parts[0] == "artifacts":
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
             if locks.is_leftover_name(p.name) and locks.is_stale(p)]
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
    with partition_lock(table, city, warehouse):
        _remove_stale_siblings(final)
    # Written into a unique hidden sibling, swapped in under the partition's lock.
    with atomic_dir(final, swap_lock=partition_lock(table, city, warehouse)) as tmp:
        target = tmp / PART_FILE
        # geopandas is imported only where a GeoDataFrame can exist: importing it is a
        # large share of a one-off `gotpr locate`, and the query never needs it.
        if type(frame).__name__ == "GeoDataFrame":
            frame.to_parquet(target, index=False, compression="zstd")
        else:
            pq.write_table(_to_arrow(table, frame), target, compression="zstd")
    _refresh_views(warehouse)
    return final / PART_FILE


def _refresh_views(warehouse: Path | None) -> None:
    from gotpr.store.sql import refresh_views  # sql imports this module

    refresh_views(warehouse)


def read_table(table: str, city: str, warehouse: Path | None = None) -> pd.DataFrame:
    """One city partition as a DataFrame (GeoDataFrame for ``osm_features``)."""
    path = partition_file(table, city, warehouse)
    if not path.exists():
        raise NotBuiltError(
            f"table {table!r} has no partition for city {city!r} at {path}; "
            f"materialize the {table!r} asset for {city!r} first (gotpr build {city})"
        )
    if table == "osm_features":
        import geopandas as gpd

        return gpd.read_parquet(path)
    return pq.read_table(path).to_pandas()


def has_table(table: str, city: str, warehouse: Path | None = None) -> bool:
    return partition_file(table, city, warehouse).exists()


def drop_partition(table: str, city: str, warehouse: Path | None = None) -> None:
    with partition_lock(table, city, warehouse):
        shutil.rmtree(partition_dir(table, city, warehouse), ignore_errors=True)
    _refresh_views(warehouse)


def partition_bytes(table: str, city: str, warehouse: Path | None = None) -> int:
    folder = partition_dir(table, city, warehouse)
    return sum(p.stat().st_size for p in folder.glob("*.parquet")) if folder.exists() else 0


def tables(warehouse: Path | None = None) -> list[str]:
    base = root(warehouse) / "parquet"
    return sorted(p.name for p in base.iterdir() if p.is_dir()) if base.exists() else []
