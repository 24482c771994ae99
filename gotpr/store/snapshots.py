"""Snapshots of a city's warehouse tables: what was built from which data, and when.

A snapshot names the data a city's tables were built from (source, content hash,
the data's own timestamp, the city's settings). It lives in the city's build
generation (:mod:`gotpr.store.generations`), in the ``snapshots`` table that each
generation carries forward with one more snapshot per refresh:

1. :func:`begin` (in ``osm_features``, when the data or the code changed) notes the
   new snapshot in the build's claim; nothing is written yet.
2. The new tables are written into the build's staging generation and checked.
3. :func:`publish` (the ``snapshots`` asset, after the blocking checks passed)
   appends the snapshot to the ``snapshots`` table of the staging generation and
   publishes the generation; a run that fails before leaves the previous generation
   current (there is nothing to roll back).

Superseded snapshots are the generations kept before the current one
(``$GOTPR_KEEP_SNAPSHOTS`` of them); their tables are DuckDB views
``cells_history``, ``scene_nodes_history``, ... with a ``snapshot_id`` column.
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
from gotpr.store import generations, warehouse

#: The tables a snapshot covers: what one refresh of a city rewrites.
TABLES: tuple[str, ...] = generations.HISTORY_TABLES
_SNAPSHOTS = "snapshots"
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


def _kept_generation(city: str, snapshot_id: str, root: Path | None) -> Path | None:
    for sid, gen in generations.kept(warehouse.root(root), city):
        if sid == snapshot_id:
            return gen
    return None


def read_version(table: str, city: str, snapshot_id: str, root: Path | None = None):
    """One kept version of a table, as it was (a GeoDataFrame for ``osm_features``).

    Raises
    ------
    WarehouseError
        When that snapshot of the table is not kept.
    """
    gen = _kept_generation(city, snapshot_id, root)
    part = gen / generations.TABLES_DIR / table / generations.PART if gen else None
    if part is None or not part.is_file():
        raise WarehouseError(
            f"snapshot {snapshot_id!r} of table {table!r} for city {city!r} is not kept "
            f"(kept: {kept_ids(city, root) or 'none'})"
        )
    if table == "osm_features":
        import geopandas as gpd

        return gpd.read_parquet(part)
    return pq.read_table(part).to_pandas()


def kept_ids(city: str, root: Path | None = None) -> list[str]:
    """Ids of the superseded snapshots whose generation is kept, oldest first."""
    return [sid for sid, _ in generations.kept(warehouse.root(root), city)]


# --------------------------------------------------------------------------- refresh


def begin(
    city: City,
    digest: str,
    data_timestamp: dt.datetime | None,
    root: Path | None = None,
    code_versions: dict | None = None,
    *,
    run_id: str | None = None,
) -> dict:
    """Start a refresh: the snapshot the build will publish, noted in its claim.

    Returns
    -------
    dict
        The pending snapshot: ``snapshot_id``, ``previous_id`` and what :func:`publish`
        records.
    """
    current = latest(city.name, root)
    now = dt.datetime.now(dt.UTC)
    pending = {
        "city": city.name, "snapshot_id": _new_id(now, digest),
        "previous_id": current["snapshot_id"] if current else None,
        "source": city.source, "content_hash": digest, "config_hash": _config_hash(city),
        "data_timestamp": data_timestamp.isoformat() if data_timestamp else None,
        "code_versions": json.dumps(code_versions or {}, sort_keys=True),
        "started_at": now.isoformat(),
    }
    if run_id is not None:
        generations.update_claim(warehouse.root(root), city.name, run_id, snapshot=pending)
    return pending


def read_pending(city: str, root: Path | None = None) -> dict | None:
    """The snapshot a running build of ``city`` will publish, or None."""
    claim = generations.read_claim(warehouse.root(root), city)
    return claim.get("snapshot") if generations.claim_live(claim) else None


def publish(city: City, root: Path | None = None, *, run_id: str) -> dict:
    """Record the refresh's snapshot (if it started one) and publish the generation.

    Returns
    -------
    dict
        The snapshot record (``snapshot_id``, ``previous_id``, ``tables``, ...) with the
        generation's ``generation``, ``dropped`` and ``pruned``.
    """
    base = warehouse.root(root)
    claim = generations.read_claim(base, city.name) or {}
    pending = claim.get("snapshot") if claim.get("run_id") == run_id else None
    if pending is not None:
        record = {
            **{k: pending.get(k) for k in _COLUMNS if k in pending},
            "built_at": dt.datetime.now(dt.UTC),
            "tables": _table_counts(city.name, root),
        }
        _append(record, root)
    else:  # no new data: the generation carries the current snapshot forward
        record = latest(city.name, root) or {"snapshot_id": None, "previous_id": None,
                                              "tables": {}}
        record = {**record, "unchanged": True}
    published = generations.publish(base, city.name, run_id,
                                    snapshot_id=record["snapshot_id"], keep=keep())
    return {**record, "generation": published["generation"],
            "dropped": published["dropped"], "pruned": published["pruned"]}


def unchanged(city: City, digest: str, root: Path | None = None) -> dict | None:
    """The newest snapshot when it was built from the same features and settings.

    None when there is no snapshot, the content or settings differ, one of the
    snapshot's tables is missing, or the current generation is not whole
    (:func:`gotpr.store.generations.problems`).
    """
    current = latest(city.name, root)
    if current is None or current["content_hash"] != digest:
        return None
    if current["config_hash"] != _config_hash(city):
        return None
    if any(not warehouse.has_table(t, city.name, root) for t in current["tables"]):
        return None
    published = generations.current(warehouse.root(root), city.name)
    if published is not None and generations.problems(published):
        return None  # a deleted table or index, or an index of other cells: rebuild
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
