"""The IO manager that owns the warehouse tables.

An asset's output is a table named after the asset (or its ``warehouse/table``
metadata), stored as the Parquet
partition of :mod:`gotpr.store.warehouse` for the run's city
(``<root>/parquet/<table>/city=<city>/part-0.parquet``; an unpartitioned asset
is the partition ``all``). Writing goes through :func:`warehouse.write_table`
(unique temporary folder, partition lock, atomic swap) into the run's staging
generation of the city (:mod:`gotpr.store.generations`; set up by
:func:`assets.resources.join_build`),
and the output's metadata gets the row count, the bytes, the path and the
column schema, so the assets attach only what is particular to them.

An input marked ``{"allow_missing_partitions": True}`` in its ``AssetIn``
metadata loads as None where the partition was never written, and an input
spanning several cities (an unpartitioned asset reading a partitioned one)
loads as ``{city: frame}`` of the cities that have the table.
"""

from __future__ import annotations

from pathlib import Path

import dagster as dg
import pyarrow.parquet as pq
from pydantic import PrivateAttr

from assets.resources import join_build
from gotpr import settings
from gotpr.store import generations, warehouse

#: The partition of an asset that is not partitioned by city (the cross-city report).
UNPARTITIONED = "all"

#: Asset definition metadata key: the table's name where it is not the asset's (``report``).
TABLE = "warehouse/table"

#: ``AssetIn`` metadata key: a partition never written loads as None (or is left out).
ALLOW_MISSING = "allow_missing_partitions"


def warehouse_root(root: str) -> Path:
    """The configured root, or the settings default (``$GOTPR_WAREHOUSE``) when empty."""
    return Path(root).resolve() if root else settings.warehouse_dir()


def column_schema(path: Path) -> dg.TableSchema:
    """The columns of a written Parquet file, as Dagster shows them."""
    return dg.TableSchema(columns=[dg.TableColumn(name=field.name, type=str(field.type))
                                   for field in pq.read_schema(path)])


def _table(key: dg.AssetKey, definition_metadata) -> str:
    return str((definition_metadata or {}).get(TABLE, key.path[-1]))


class WarehouseIOManager(dg.ConfigurableIOManager):
    """Asset key + city partition -> one Parquet partition of the warehouse.

    ``root`` must be the warehouse root that the ``store`` resource names
    (:func:`pipelines.definitions.default_resources` builds both from one value).
    """

    root: str = ""
    _joined: str | None = PrivateAttr(default=None)

    def path(self) -> Path:
        return warehouse_root(self.root)

    def setup_for_execution(self, context: dg.InitResourceContext) -> None:
        # Every step with an input or output sets this up: the step joins its run's build.
        self._joined = join_build(context, self.path())

    def teardown_after_execution(self, context: dg.InitResourceContext) -> None:
        if self._joined:
            generations.leave(self.path(), self._joined)

    def handle_output(self, context: dg.OutputContext, obj) -> None:
        if obj is None:  # an output that carries no table
            return
        city = context.asset_partition_key if context.has_asset_partitions else UNPARTITIONED
        table = _table(context.asset_key, context.definition_metadata)
        path = warehouse.write_table(table, city, obj, self.path())
        if city == UNPARTITIONED:  # a city's views are refreshed when it is published
            from gotpr.store.sql import refresh_views

            refresh_views(self.path())
        context.add_output_metadata({
            "dagster/row_count": len(obj),
            "bytes": path.stat().st_size,
            # where readers find it once the run's generation is published
            "path": dg.MetadataValue.path(str(generations.published_path(path))),
            "dagster/column_schema": column_schema(path),
        })

    def load_input(self, context: dg.InputContext):
        upstream = context.upstream_output
        table = _table(context.asset_key, upstream.definition_metadata if upstream else None)
        allow_missing = bool((context.definition_metadata or {}).get(ALLOW_MISSING, False))
        if not context.has_asset_partitions:
            return self._load(table, UNPARTITIONED, allow_missing)
        cities = context.asset_partition_keys
        if context.has_partition_key:  # a city's asset reads the same city's partition
            return self._load(table, cities[0], allow_missing)
        frames = {city: self._load(table, city, allow_missing) for city in cities}
        return {city: frame for city, frame in frames.items() if frame is not None}

    def _load(self, table: str, city: str, allow_missing: bool):
        if allow_missing and not warehouse.has_table(table, city, self.path()):
            return None
        return warehouse.read_table(table, city, self.path())
