"""Step 1: the city's OSM features; the snapshot that closes a refresh.

``osm_features`` is the gate of a refresh. Its data version is the content hash
of the features; when the hash and the city's settings equal the newest
snapshot's and Dagster reports every selected downstream asset fresh (same code
version, same upstream data versions), it materializes nothing, and Dagster
skips every step downstream. Otherwise it keeps the current tables in the
history (:func:`gotpr.store.snapshots.begin`) before overwriting them. The
``snapshots`` asset runs after the blocking scene checks and publishes the new
snapshot; a failure anywhere in between rolls the tables back
(:data:`rollback_on_failure`).
"""

import json
import time

import dagster as dg
import pandas as pd

from gotpr.osm.sources import load_features
from gotpr.report.markdown import markdown_table
from gotpr.store import snapshots
from pipelines.resources import OverpassResource, WarehouseResource

OSM_CODE_VERSION = "1"
SNAPSHOT_CODE_VERSION = "1"


@dg.failure_hook(required_resource_keys={"store"})
def rollback_on_failure(context: dg.HookContext) -> None:
    """A step of a refresh failed (a blocking check included): restore the previous tables."""
    run = context.instance.get_run_by_id(context.run_id)
    city = run.tags.get("dagster/partition") if run else None
    if not city:
        return
    restored = snapshots.rollback(city, context.resources.store.path())
    if restored is not None:
        context.log.warning(
            f"{city}: step {context.step_key} failed; the refresh is rolled back to snapshot "
            f"{restored['snapshot_id']} (restored {restored['restored']}, "
            f"dropped {restored['dropped']})"
        )


def with_rollback(definitions: list) -> list:
    """The given asset and check definitions with :data:`rollback_on_failure` attached."""
    return [d.with_hooks({rollback_on_failure}) for d in definitions]


def _code_versions(context: dg.AssetExecutionContext) -> dict[str, str]:
    graph = context.job_def.asset_layer.asset_graph
    return {
        key.to_user_string(): graph.get(key).code_version or ""
        for key in sorted(graph.get_all_asset_keys())
        if graph.has(key) and graph.get(key).group_name == "city_warehouse"
    }


def _stale_downstream(context: dg.AssetExecutionContext) -> dict[str, str]:
    """Selected assets of this run, other than osm_features, that Dagster does not report
    fresh for the partition (never materialized, code version or upstream data changed)."""
    from dagster._core.asset_graph_view.asset_graph_view import AssetGraphView
    from dagster._core.definitions.data_version import CachingStaleStatusResolver, StaleStatus
    from dagster._core.definitions.temporal_context import TemporalContext
    from dagster._time import get_current_datetime

    graph = context.job_def.asset_layer.asset_graph
    selected = context.run.asset_selection or graph.materializable_asset_keys
    view = AssetGraphView(
        temporal_context=TemporalContext(effective_dt=get_current_datetime(), last_event_id=None),
        instance=context.instance, asset_graph=graph,
    )
    resolver = CachingStaleStatusResolver(context.instance, graph, view)
    stale = {}
    for key in sorted(selected):
        if key == context.asset_key or not graph.has(key):
            continue
        partition = context.partition_key if graph.get(key).partitions_def else None
        status = resolver.get_status(key, partition)
        if status != StaleStatus.FRESH:
            stale[key.to_user_string()] = status.value
    return stale


def _osm_features(
    context: dg.AssetExecutionContext, store: WarehouseResource, overpass: OverpassResource
):
    city = store.city(context.partition_key)
    root = store.path()
    context.log.info(f"reading {city.name} from {city.source}")
    fetch_started = time.time()
    features = load_features(
        city, root, endpoint=overpass.endpoint, max_retries=overpass.max_retries,
        backoff_s=overpass.backoff_s, timeout_s=overpass.timeout_s,
    )
    digest = snapshots.content_hash(features)
    if city.is_live:
        stamp = snapshots.overpass_timestamp(root / "cache" / "overpass", fetch_started)
    else:
        stamp = snapshots.extract_timestamp(city.source)
    stamp_text = stamp.isoformat() if stamp else "unknown"
    code_versions = _code_versions(context)

    same = snapshots.unchanged(city, digest, root)
    if same is not None and same["code_versions"] == json.dumps(code_versions,
                                                                            sort_keys=True):
        try:
            stale = _stale_downstream(context)
        except Exception as exc:  # noqa: BLE001  internal Dagster API: rebuild rather than fail
            stale = {"(staleness unknown)": f"{type(exc).__name__}: {exc}"}
        if not stale:
            context.log.info(
                f"{city.name}: unchanged since snapshot {same['snapshot_id']} ({digest[:19]}, "
                f"data timestamp {stamp_text}); every selected downstream asset is fresh, "
                "skipping them"
            )
            yield dg.AssetObservation(
                asset_key=context.asset_key, partition=context.partition_key,
                metadata={"unchanged_since": same["snapshot_id"], "content_hash": digest,
                          "data_timestamp": stamp_text},
            )
            return
        context.log.info(f"{city.name}: features unchanged, but downstream is not fresh: {stale}")

    pending = snapshots.begin(city, digest, stamp, root, code_versions)
    by_type = features["osm_type"].value_counts().to_dict()
    context.log.info(
        f"{city.name}: snapshot {pending['snapshot_id']} ({digest[:19]}, data timestamp "
        f"{stamp_text}) replaces {pending['previous_id'] or 'nothing'}"
    )
    # The IO manager writes the table (and adds its rows, bytes, path and schema).
    yield dg.Output(
        features,
        data_version=dg.DataVersion(digest),
        metadata={
            "by_type": dg.MetadataValue.json({k: int(v) for k, v in by_type.items()}),
            "source": city.source,
            "content_hash": digest,
            "data_timestamp": stamp_text,
            "snapshot_id": pending["snapshot_id"],
            "previous_snapshot": pending["previous_id"] or "",
        },
    )


def _city_snapshot(context: dg.AssetExecutionContext, store: WarehouseResource):
    city = store.city(context.partition_key)
    root = store.path()
    record = snapshots.publish(city, root)
    kept = snapshots.kept_ids(city.name, root)
    metadata = {
        "snapshot_id": record["snapshot_id"],
        "previous_snapshot": record["previous_id"] or "",
        "content_hash": record["content_hash"],
        "data_timestamp": str(record["data_timestamp"] or "unknown"),
        "kept_snapshots": dg.MetadataValue.json(kept),
        "pruned": dg.MetadataValue.json(record["pruned"]),
        "tables": dg.MetadataValue.md(markdown_table(
            pd.DataFrame(
                [{"table": t, **c} for t, c in sorted(record["tables"].items())]))),
    }
    previous = record["previous_id"]
    if previous and previous in kept:
        change = snapshots.changes(city.name, previous, root)
        metadata["changes_since_previous"] = dg.MetadataValue.json(change)
        context.log.info(f"{city.name}: since {previous}: {change}")
    return dg.MaterializeResult(metadata=metadata)


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``osm_features`` and ``snapshots`` partitioned by ``partitions`` (hooks not attached)."""
    osm_features = dg.asset(
        name="osm_features",
        partitions_def=partitions,
        group_name="city_warehouse",
        kinds={"python", "parquet"},
        code_version=OSM_CODE_VERSION,
        # Not produced when the refresh finds the city unchanged: downstream is skipped.
        output_required=False,
        description="Every OSM element with a queried tag key or a name (GeoParquet). "
        "Data version: the content hash; an unchanged refresh skips everything downstream.",
    )(_osm_features)
    city_snapshot = dg.asset(
        key="snapshots",
        partitions_def=partitions,
        group_name="city_warehouse",
        kinds={"parquet"},
        code_version=SNAPSHOT_CODE_VERSION,
        # Publishing copies the partitions themselves (gotpr.store.snapshots), it loads none.
        deps=["osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_geoms"],
        description="Publishes a refresh once the blocking scene checks passed: one row per "
        "snapshot and table (source, data timestamp, hash, rows, bytes, built at); the "
        "superseded tables stay queryable as <table>_history.",
    )(_city_snapshot)
    return [osm_features, city_snapshot]
