"""Snapshots of a city's warehouse tables: what was built from which data, and when.

A refresh of a city goes through three moments, each of them safe to interrupt:

1. :func:`begin` (in ``osm_features``, before anything is overwritten): the tables
   of the current snapshot are copied into ``<table>_history`` and a *pending*
   marker names the new snapshot and the one it replaces.
2. The new tables are written (each partition swapped in whole by
   :mod:`gotpr.store.warehouse`) and checked.
3. :func:`publish` (the ``snapshots`` asset, after the blocking checks passed)
   appends the new snapshot to the ``snapshots`` table and prunes the history;
   or :func:`rollback` (a failure hook on every step of the refresh) puts the
   previous snapshot's tables back.

Layout under the warehouse root::

    parquet/snapshots/city=<c>/part-0.parquet              one row per snapshot and table
    parquet/<table>_history/city=<c>/part-0.parquet         the kept versions + snapshot_id
    state/snapshots/<c>.pending.json                        the refresh in progress

The history partitions are ordinary warehouse tables, so ``cells_history``,
``scene_nodes_history``, ... are DuckDB views like any other.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import os
import uuid
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import shapely

from gotpr.cities import City
from gotpr.errors import WarehouseError
from gotpr.store import warehouse
from gotpr.store.atomic import atomic_file

#: The tables a snapshot covers: what one refresh of a city rewrites.
TABLES: tuple[str, ...] = (
    "osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_terms",
    "scene_node_geoms",
)
_SNAPSHOTS = "snapshots"
_HISTORY_SUFFIX = "_history"
#: Superseded snapshots kept per city (``$GOTPR_KEEP_SNAPSHOTS``): four weekly refreshes.
_DEFAULT_KEEP = 4

_COLUMNS = (
    "city", "snapshot_id", "table_name", "source", "data_timestamp", "content_hash",
    "config_hash", "rows", "bytes", "built_at", "code_versions", "previous_id",
)


def keep() -> int:
    """Superseded snapshots kept per city and table (at least one)."""
    value = os.environ.get("GOTPR_KEEP_SNAPSHOTS", str(_DEFAULT_KEEP))
    try:
        n = int(value)
    except ValueError:
        raise WarehouseError(f"GOTPR_KEEP_SNAPSHOTS must be an integer, got {value!r}") from None
    if n < 1:
        raise WarehouseError(f"GOTPR_KEEP_SNAPSHOTS must be >= 1 (one snapshot back), got {n}")
    return n


# --------------------------------------------------------------------------- hashing


def content_hash(features: pd.DataFrame) -> str:
    """SHA-256 of the features' content, independent of row order.

    Parameters
    ----------
    features
        An ``osm_features`` frame (``osm_type``, ``osm_id``, ``tags``, ``geometry``).

    Returns
    -------
    str
        ``"sha256:<hex>"``; equal for two frames with the same elements, tags and
        geometries, whatever their order or the file they were read from.
    """
    order = np.lexsort((features["osm_id"].to_numpy(), features["osm_type"].to_numpy()))
    frame = features.iloc[order]
    wkb = shapely.to_wkb(np.asarray(frame.geometry), output_dimension=2)
    digest = hashlib.sha256()
    for osm_type, osm_id, tags, geom in zip(
        frame["osm_type"], frame["osm_id"], frame["tags"], wkb, strict=True
    ):
        digest.update(f"{osm_type}\x1f{osm_id}\x1f{tags}\x1f".encode())
        digest.update(geom)
        digest.update(b"\x1e")
    return f"sha256:{digest.hexdigest()}"


def _config_hash(city: City) -> str:
    """Hash of the city settings that shape its cells (grid, radius, edges)."""
    skip = ("origin", "description")
    fields = {k: v for k, v in dataclasses.asdict(city).items() if k not in skip}
    blob = json.dumps(fields, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


# --------------------------------------------------------------------------- timestamps


def extract_timestamp(path: str | Path) -> dt.datetime | None:
    """The data's own timestamp of a local extract.

    The header's replication timestamp (``osmosis_replication_timestamp``) or
    ``timestamp`` when the file declares one, else the newest element edit in it:
    the data is current as of at least that edit. None when neither is present.
    """
    import osmium

    with osmium.io.Reader(str(path), osmium.osm.NOTHING) as reader:
        header = reader.header()
        for key in ("osmosis_replication_timestamp", "timestamp"):
            value = header.get(key)
            if value:
                return pd.Timestamp(value).tz_convert("UTC").to_pydatetime()

    class _Newest(osmium.SimpleHandler):
        def __init__(self) -> None:
            super().__init__()
            self.newest: dt.datetime | None = None

        def _seen(self, obj) -> None:
            stamp = obj.timestamp
            # osmium reports a missing timestamp as the epoch
            if stamp.year > 1970 and (self.newest is None or stamp > self.newest):
                self.newest = stamp

        node = way = relation = _seen

    handler = _Newest()
    handler.apply_file(str(path))
    return handler.newest


def overpass_timestamp(cache_dir: Path, since: float) -> dt.datetime | None:
    """Newest ``osm3s.timestamp_osm_base`` among Overpass answers cached since ``since``.

    None when the fetch was answered entirely from an older cache entry.
    """
    newest = None
    for path in Path(cache_dir).glob("*.json"):
        if path.stat().st_mtime < since:
            continue
        try:
            base = json.loads(path.read_text(encoding="utf-8"))["osm3s"]["timestamp_osm_base"]
        except (ValueError, KeyError, TypeError):
            continue
        stamp = pd.Timestamp(base).tz_convert("UTC").to_pydatetime()
        newest = stamp if newest is None or stamp > newest else newest
    return newest


# --------------------------------------------------------------------------- the table


def _snapshot_frame(rows: list[dict]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=list(_COLUMNS))
    for col in ("city", "snapshot_id", "table_name", "source", "content_hash", "config_hash",
                "code_versions", "previous_id"):
        # a column of None alone would be written with Arrow's null type
        frame[col] = frame[col].astype("string")
    for col in ("data_timestamp", "built_at"):
        frame[col] = pd.to_datetime(frame[col], utc=True).astype("datetime64[us, UTC]")
    frame["rows"] = frame["rows"].astype("int64")
    frame["bytes"] = frame["bytes"].astype("int64")
    return frame


def history(city: str, root: Path | None = None) -> pd.DataFrame:
    """The ``snapshots`` rows of ``city``, oldest first (empty when none)."""
    if not warehouse.has_table(_SNAPSHOTS, city, root):
        return _snapshot_frame([])
    frame = warehouse.read_table(_SNAPSHOTS, city, root)
    return frame.sort_values(["built_at", "snapshot_id"], kind="stable").reset_index(drop=True)


def latest(city: str, root: Path | None = None) -> dict | None:
    """The newest published snapshot of ``city`` as ``{field: value}``, with ``rows``
    and ``bytes`` per table under ``"tables"``; None when there is none."""
    frame = history(city, root)
    if frame.empty:
        return None
    newest = frame[frame["snapshot_id"] == frame["snapshot_id"].iloc[-1]]
    first = newest.iloc[0]
    record = {c: first[c] for c in _COLUMNS if c not in ("table_name", "rows", "bytes")}
    record["tables"] = {
        r.table_name: {"rows": int(r.rows), "bytes": int(r.bytes)} for r in newest.itertuples()
    }
    return {k: (None if v is pd.NA or v is pd.NaT else v) for k, v in record.items()}


def _new_id(when: dt.datetime, digest: str) -> str:
    """A snapshot id that sorts by build time: ``20261216T070124Z-<hash8>-<rand4>``."""
    short = digest.removeprefix("sha256:")[:8]
    return f"{when:%Y%m%dT%H%M%SZ}-{short}-{uuid.uuid4().hex[:4]}"


def _table_counts(city: str, root: Path | None) -> dict[str, dict[str, int]]:
    counts = {}
    for table in TABLES:
        path = warehouse.partition_dir(table, city, root) / "part-0.parquet"
        if path.exists():
            counts[table] = {"rows": pq.ParquetFile(path).metadata.num_rows,
                             "bytes": path.stat().st_size}
    return counts


def _append(record: dict, root: Path | None) -> pd.DataFrame:
    """Append one snapshot (one row per table) to the city's ``snapshots`` partition."""
    rows = [
        {**{c: record.get(c) for c in _COLUMNS}, "table_name": table, **count}
        for table, count in record["tables"].items()
    ]
    frame = pd.concat([history(record["city"], root), _snapshot_frame(rows)], ignore_index=True)
    warehouse.write_table(_SNAPSHOTS, record["city"], _snapshot_frame(frame.to_dict("records")),
                          root)
    return frame


# --------------------------------------------------------------------------- history files


def _history_table(table: str) -> str:
    """The warehouse table holding the kept versions of ``table``: ``<table>_history``."""
    return f"{table}{_HISTORY_SUFFIX}"


def _read_history(table: str, city: str, root: Path | None) -> pd.DataFrame | None:
    name = _history_table(table)
    if not warehouse.has_table(name, city, root):
        return None
    # read with pyarrow alone: osm_features geometry stays WKB bytes, as it is stored
    return pq.read_table(warehouse.partition_dir(name, city, root) / "part-0.parquet").to_pandas()


def _archive(table: str, city: str, snapshot_id: str, root: Path | None) -> bool:
    """Add the current partition of ``table`` to its history, tagged with ``snapshot_id``.

    One ``part-0.parquet`` per city holds every kept version, so the DuckDB view
    ``<table>_history`` sees them all. Returns False when there is nothing to add.
    """
    source = warehouse.partition_dir(table, city, root) / "part-0.parquet"
    kept = _read_history(table, city, root)
    if not source.exists() or (kept is not None and (kept["snapshot_id"] == snapshot_id).any()):
        return False
    current = pq.read_table(source).to_pandas()
    current["snapshot_id"] = snapshot_id
    frame = current if kept is None else pd.concat([kept, current], ignore_index=True)
    warehouse.write_table(_history_table(table), city, frame, root)
    return True


def read_version(table: str, city: str, snapshot_id: str, root: Path | None = None):
    """One kept version of a table, as it was (a GeoDataFrame for ``osm_features``).

    Raises
    ------
    WarehouseError
        When that snapshot of the table is not kept.
    """
    kept = _read_history(table, city, root)
    if kept is None or not (kept["snapshot_id"] == snapshot_id).any():
        raise WarehouseError(
            f"snapshot {snapshot_id!r} of table {table!r} for city {city!r} is not kept "
            f"(kept: {kept_ids(city, root) or 'none'})"
        )
    frame = kept[kept["snapshot_id"] == snapshot_id].drop(columns="snapshot_id")
    frame = frame.reset_index(drop=True)
    if table == "osm_features":
        import geopandas as gpd

        frame["geometry"] = gpd.GeoSeries.from_wkb(frame["geometry"], crs="EPSG:4326")
        return gpd.GeoDataFrame(frame, geometry="geometry", crs="EPSG:4326")
    return frame


def kept_ids(city: str, root: Path | None = None) -> list[str]:
    """Snapshot ids with at least one kept table version, oldest first."""
    ids: set[str] = set()
    for table in TABLES:
        path = warehouse.partition_dir(_history_table(table), city, root) / "part-0.parquet"
        if path.exists():
            ids.update(pq.read_table(path, columns=["snapshot_id"])["snapshot_id"].to_pylist())
    return sorted(ids)


def _prune(city: str, root: Path | None = None, n_keep: int | None = None) -> list[str]:
    """Drop all but the newest ``n_keep`` kept snapshots; returns the dropped ids."""
    n_keep = keep() if n_keep is None else n_keep
    dropped = kept_ids(city, root)[:-n_keep]
    if not dropped:
        return []
    for table in TABLES:
        kept = _read_history(table, city, root)
        if kept is None:
            continue
        left = kept[~kept["snapshot_id"].isin(dropped)].reset_index(drop=True)
        if left.empty:
            warehouse.drop_partition(_history_table(table), city, root)
        elif len(left) < len(kept):
            warehouse.write_table(_history_table(table), city, left, root)
    return dropped


# --------------------------------------------------------------------------- refresh


def _pending_path(city: str, root: Path | None) -> Path:
    return warehouse.root(root) / "state" / "snapshots" / f"{city}.pending.json"


def read_pending(city: str, root: Path | None = None) -> dict | None:
    path = _pending_path(city, root)
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None


def _write_json(path: Path, payload: dict) -> None:
    with atomic_file(path) as tmp:
        tmp.write_text(json.dumps(payload, indent=1, default=str), encoding="utf-8")


def _adopt(city: City, root: Path | None = None, code_versions: dict | None = None) -> dict | None:
    """Record tables built before snapshots existed as a snapshot, so they can be kept.

    Returns the recorded snapshot, or None when ``city`` has no ``osm_features`` yet
    or already has a snapshot.
    """
    if latest(city.name, root) is not None or not warehouse.has_table("osm_features", city.name,
                                                                       root):
        return None
    features = warehouse.read_table("osm_features", city.name, root)
    path = warehouse.partition_dir("osm_features", city.name, root) / "part-0.parquet"
    built = dt.datetime.fromtimestamp(path.stat().st_mtime, dt.UTC)
    digest = content_hash(features)
    record = {
        "city": city.name, "snapshot_id": _new_id(built, digest), "source": city.source,
        "data_timestamp": None, "content_hash": digest, "config_hash": _config_hash(city),
        "built_at": built, "code_versions": json.dumps(code_versions or {}, sort_keys=True),
        "previous_id": None, "tables": _table_counts(city.name, root),
    }
    _append(record, root)
    return record


def begin(
    city: City,
    digest: str,
    data_timestamp: dt.datetime | None,
    root: Path | None = None,
    code_versions: dict | None = None,
) -> dict:
    """Start a refresh: keep the current tables in the history, write the pending marker.

    Returns
    -------
    dict
        The pending snapshot: ``snapshot_id``, ``previous_id`` and what :func:`publish`
        records.
    """
    _adopt(city, root, code_versions)
    current = latest(city.name, root)
    previous_id = current["snapshot_id"] if current else None
    if previous_id:
        for table in TABLES:
            _archive(table, city.name, previous_id, root)
    now = dt.datetime.now(dt.UTC)
    pending = {
        "city": city.name, "snapshot_id": _new_id(now, digest), "previous_id": previous_id,
        "source": city.source, "content_hash": digest, "config_hash": _config_hash(city),
        "data_timestamp": data_timestamp.isoformat() if data_timestamp else None,
        "code_versions": json.dumps(code_versions or {}, sort_keys=True),
        "started_at": now.isoformat(),
    }
    _write_json(_pending_path(city.name, root), pending)
    return pending


def publish(city: City, root: Path | None = None) -> dict:
    """Record the refresh in progress as the city's newest snapshot and prune the history.

    Raises
    ------
    WarehouseError
        When no refresh is in progress (``osm_features`` did not run in this refresh).
    """
    pending = read_pending(city.name, root)
    if pending is None:
        raise WarehouseError(
            f"no refresh of city {city.name!r} is in progress (no pending snapshot at "
            f"{_pending_path(city.name, root)}); materialize osm_features with the scene tables"
        )
    record = {
        **{k: pending.get(k) for k in _COLUMNS if k in pending},
        "built_at": dt.datetime.now(dt.UTC),
        "tables": _table_counts(city.name, root),
    }
    _append(record, root)
    record["pruned"] = _prune(city.name, root)
    _pending_path(city.name, root).unlink(missing_ok=True)
    return record


def rollback(city: str, root: Path | None = None) -> dict | None:
    """Put back the tables of the snapshot a failed refresh was replacing.

    Safe to call from several failing steps at once: the first call claims the
    pending marker, the others find none and return None. A first build that fails
    leaves no tables (there is nothing previous to keep).

    Returns
    -------
    dict or None
        ``{"snapshot_id", "restored", "dropped"}``, or None when no refresh was pending.
    """
    marker = _pending_path(city, root)
    claimed = marker.with_name(f".{marker.name}.rollback-{uuid.uuid4().hex[:8]}")
    try:
        os.replace(marker, claimed)
    except FileNotFoundError:
        return None
    pending = json.loads(claimed.read_text(encoding="utf-8"))
    previous = pending.get("previous_id")
    restored, dropped = [], []
    kept = set(kept_ids(city, root)) if previous else set()
    for table in TABLES:
        if previous in kept and _has_version(table, city, previous, root):
            warehouse.write_table(table, city, read_version(table, city, previous, root), root)
            restored.append(table)
        elif warehouse.has_table(table, city, root):
            warehouse.drop_partition(table, city, root)
            dropped.append(table)
    claimed.unlink(missing_ok=True)
    return {"snapshot_id": previous, "restored": restored, "dropped": dropped}


def _has_version(table: str, city: str, snapshot_id: str, root: Path | None) -> bool:
    kept = _read_history(table, city, root)
    return kept is not None and bool((kept["snapshot_id"] == snapshot_id).any())


def unchanged(city: City, digest: str, root: Path | None = None) -> dict | None:
    """The newest snapshot when it was built from the same features and settings.

    None when there is no snapshot, the content or settings differ, or one of
    the snapshot's tables is missing from the warehouse.
    """
    current = latest(city.name, root)
    if current is None or current["content_hash"] != digest:
        return None
    if current["config_hash"] != _config_hash(city):
        return None
    if any(not warehouse.has_table(t, city.name, root) for t in current["tables"]):
        return None
    return current


def changes(city: str, old_id: str, root: Path | None = None) -> dict[str, int]:
    """Counts of what changed between a kept snapshot and the current tables.

    Cells are matched by their grid point, nodes by their cell's grid point and
    OSM element, so renumbered cells are not counted as changes.
    """
    old_cells = read_version("cells", city, old_id, root)
    new_cells = warehouse.read_table("cells", city, root)
    old_nodes = read_version("scene_nodes", city, old_id, root)
    new_nodes = warehouse.read_table("scene_nodes", city, root)
    key = ["lat", "lon"]
    cells = old_cells[key].merge(new_cells[key], how="outer", indicator=True)
    node_key = ["lat", "lon", "osm_type", "osm_id"]
    old = old_nodes.merge(old_cells[["cell_id", *key]], on="cell_id")
    new = new_nodes.merge(new_cells[["cell_id", *key]], on="cell_id")
    both = old[[*node_key, "label"]].merge(new[[*node_key, "label"]], on=node_key,
                                           suffixes=("_old", "_new"))
    return {
        "cells_added": int((cells["_merge"] == "right_only").sum()),
        "cells_removed": int((cells["_merge"] == "left_only").sum()),
        "labels_changed": int((both["label_old"] != both["label_new"]).sum()),
    }
