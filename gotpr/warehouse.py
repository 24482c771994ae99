"""The warehouse: Parquet per table and city partition, DuckDB views over them.

Layout: ``<root>/parquet/<table>/city=<city>/part-0.parquet`` plus artifacts
(indexes, plots) under ``<root>/artifacts/<city>/``. Each partition is written
into a temporary sibling folder and swapped in with a rename, so readers and
parallel city runs never see a half-written partition, and a failed write
leaves the previous partition in place.
"""

from __future__ import annotations

import os
import shutil
import uuid
from pathlib import Path

import geopandas as gpd
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from gotpr import schema, settings
from gotpr.errors import NotBuiltError, WarehouseError


def root(path: Path | None = None) -> Path:
    return Path(path) if path is not None else settings.warehouse_dir()


def partition_dir(table: str, city: str, warehouse: Path | None = None) -> Path:
    return root(warehouse) / "parquet" / table / f"city={city}"


def artifact_dir(city: str, warehouse: Path | None = None) -> Path:
    path = root(warehouse) / "artifacts" / city
    path.mkdir(parents=True, exist_ok=True)
    return path


def _swap_in(tmp: Path, final: Path) -> None:
    """Replace ``final`` by ``tmp``; the old folder is moved aside first, then removed."""
    old = final.with_name(f".{final.name}.old-{uuid.uuid4().hex[:8]}")
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    shutil.rmtree(old, ignore_errors=True)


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
    Frames of a table named in :mod:`gotpr.schema` are cast to its columns.
    """
    final = partition_dir(table, city, warehouse)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.tmp-{uuid.uuid4().hex[:8]}")
    tmp.mkdir()
    try:
        target = tmp / "part-0.parquet"
        if isinstance(frame, gpd.GeoDataFrame):
            frame.to_parquet(target, index=False, compression="zstd")
        else:
            pq.write_table(_to_arrow(table, frame), target, compression="zstd")
        _swap_in(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final / "part-0.parquet"


def read_table(table: str, city: str, warehouse: Path | None = None) -> pd.DataFrame:
    """One city partition as a DataFrame (GeoDataFrame for ``osm_features``)."""
    path = partition_dir(table, city, warehouse) / "part-0.parquet"
    if not path.exists():
        raise NotBuiltError(
            f"table {table!r} has no partition for city {city!r} at {path}; "
            f"materialize the {table!r} asset for {city!r} first (gotpr build {city})"
        )
    if table == "osm_features":
        return gpd.read_parquet(path)
    return pq.read_table(path).to_pandas()


def has_table(table: str, city: str, warehouse: Path | None = None) -> bool:
    return (partition_dir(table, city, warehouse) / "part-0.parquet").exists()


def drop_partition(table: str, city: str, warehouse: Path | None = None) -> None:
    shutil.rmtree(partition_dir(table, city, warehouse), ignore_errors=True)


def partition_bytes(table: str, city: str, warehouse: Path | None = None) -> int:
    folder = partition_dir(table, city, warehouse)
    return sum(p.stat().st_size for p in folder.glob("*.parquet")) if folder.exists() else 0


def tables(warehouse: Path | None = None) -> list[str]:
    base = root(warehouse) / "parquet"
    return sorted(p.name for p in base.iterdir() if p.is_dir()) if base.exists() else []
