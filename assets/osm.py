"""Step 1: the city's OSM features; the snapshot that closes a refresh.

``osm_features`` is the gate of a refresh. Its data version is the content hash
of the features; when the hash and the city's settings equal the newest
snapshot's and Dagster reports every selected downstream asset fresh (same code
version, same upstream data versions), it materializes nothing, and Dagster
skips every step downstream. Otherwise it starts a new snapshot
(:func:`gotpr.store.snapshots.begin`; the previous generation is kept). The
``snapshots`` asset runs after the blocking scene checks and publishes the new
snapshot with the run's whole generation; a failure anywhere in between marks the
build failed (:data:`rollback_on_failure`) and the current generation stays.
"""

import hashlib
import json
import time

import dagster as dg
import pandas as pd

from assets.checkpoint_io import resolved_checkpoint
from assets.groups import WAREHOUSE_GROUP
from assets.resources import OverpassResource, WarehouseResource
from gotpr.osm.sources import load_features
from gotpr.report.markdown import markdown_table
from gotpr.store import generations, snapshots

#: Every per-city asset: ``snapshots`` runs after those of them a run selects.
PUBLISHED_AFTER = [
    "osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_terms",
    "scene_node_geoms", "descriptions", "text_nodes", "text_edges", "parse_quality",
    "label_vectors",
    "cell_index", "recall", "timings", "sizes", "human_dev_recall",
]
# 2: the fetch reads `power` too (unnamed power lines and pylons)
OSM_CODE_VERSION = "2"
SNAPSHOT_CODE_VERSION = "1"


@dg.failure_hook(required_resource_keys={"store"})
def rollback_on_failure(context: dg.HookContext) -> None:
    """A step of a city's build failed (a blocking check included): mark the build failed,
    so nothing of it is published and the next build may start; the current generation
    stays as it is."""
    run = context.instance.get_run_by_id(context.run_id)
    city = run.tags.get("dagster/partition") if run else None
    if not city:
        return
    root = context.resources.store.path()
    if generations.fail(root, city, context.run_id) is not None:
        current = generations.current_name(root, city) or "none"
        latest = snapshots.latest(city, root) if current != "none" else None
        context.log.warning(
            f"{city}: step {context.step_key} failed; the build is abandoned and generation "
            f"{current} (snapshot {latest['snapshot_id'] if latest else 'none'}) stays current"
        )


def with_rollback(definitions: list) -> list:
    """The given asset and check definitions with :data:`rollback_on_failure` attached."""
    return [d.with_hooks({rollback_on_failure}) for d in definitions]


def _code_versions(context: dg.AssetExecutionContext) -> dict[str, str]:
    graph = context.job_def.asset_layer.asset_graph
    return {
        key.to_user_string(): graph.get(key).code_version or ""
        for key in sorted(graph.get_all_asset_keys())
        if graph.has(key) and graph.get(key).group_name == WAREHOUSE_GROUP
    }


def _checkpoint_digest(root) -> str:
    """The sha256 (first 16 hex digits) of the checkpoint this warehouse's indexes use:
    its own ``models/gotpr-embedder.pt``, else the committed one."""
    path = resolved_checkpoint(root)
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16] if path.is_file() else ""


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
    stale = _missing_files(context, selected)
    for key in sorted(selected):
        if key == context.asset_key or not graph.has(key):
            continue
        partition = context.partition_key if graph.get(key).partitions_def else None
        status = resolver.get_status(key, partition)
        if status != StaleStatus.FRESH:
            stale[key.to_user_string()] = status.value
    return stale


def _missing_files(context: dg.AssetExecutionContext, selected) -> dict[str, str]:
    """Selected per-city assets whose table or index the current generation lacks (a
    deleted file is rebuilt, whatever Dagster's records say)."""
    root = context.resources.store.path()
    gen = generations.current(root, context.partition_key)
    if gen is None:
        return {"(generation)": "none published"}
    missing = {}
    for key in selected:
        name = key.to_user_string()
        if name not in PUBLISHED_AFTER or name == "osm_features":
            continue
        path = (gen / generations.INDEX_DIR / "index.json" if name == "cell_index"
                else gen / generations.TABLES_DIR / name / generations.PART)
        if not path.is_file():
            missing[name] = "missing from the current generation"
    return missing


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
    # a new checkpoint changes every cell index built with it, as a code version would
    code_versions["(embedder checkpoint)"] = _checkpoint_digest(root)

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

    pending = snapshots.begin(city, digest, stamp, root, code_versions, run_id=context.run.run_id)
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
    record = snapshots.publish(city, root, run_id=context.run.run_id)
    kept = snapshots.kept_ids(city.name, root)
    if record["dropped"]:
        context.log.warning(f"{city.name}: left out of generation {record['generation']}, "
                            f"no longer fitting its cells: {record['dropped']} (build the "
                            f"retrieval group to rebuild it)")
    from gotpr.store.sql import refresh_views

    refresh_views(root)  # once per build: the views now read the new generation
    metadata = {
        "generation": record["generation"],
        "dropped": dg.MetadataValue.json(record["dropped"]),
        "snapshot_id": record["snapshot_id"] or "",
        "previous_snapshot": record.get("previous_id") or "",
        "content_hash": record.get("content_hash") or "",
        "data_timestamp": str(record.get("data_timestamp") or "unknown"),
        "kept_snapshots": dg.MetadataValue.json(kept),
        "pruned": dg.MetadataValue.json(record["pruned"]),
        "tables": dg.MetadataValue.md(markdown_table(
            pd.DataFrame(
                [{"table": t, **c} for t, c in sorted(record["tables"].items())]))),
    }
    previous = record.get("previous_id")
    if previous and previous in kept and not record.get("unchanged"):
        change = snapshots.changes(city.name, previous, root)
        metadata["changes_since_previous"] = dg.MetadataValue.json(change)
        context.log.info(f"{city.name}: since {previous}: {change}")
    return dg.MaterializeResult(metadata=metadata)


def build_assets(partitions: dg.PartitionsDefinition) -> list[dg.AssetsDefinition]:
    """``osm_features`` and ``snapshots`` partitioned by ``partitions`` (hooks not attached)."""
    osm_features = dg.asset(
        name="osm_features",
        partitions_def=partitions,
        group_name=WAREHOUSE_GROUP,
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
        group_name=WAREHOUSE_GROUP,
        kinds={"parquet"},
        code_version=SNAPSHOT_CODE_VERSION,
        # Last step of every city run: after every selected asset of the city (and the
        # blocking checks of the scene tables) it publishes the run's generation.
        deps=PUBLISHED_AFTER,
        description="Publishes the city's build generation (tables and index together, one "
        "atomic swap) once every selected asset and blocking check passed, and records the "
        "refresh's snapshot: one row per snapshot and table (source, data timestamp, hash, "
        "rows, bytes, built at); superseded snapshots stay queryable as <table>_history.",
    )(_city_snapshot)
    return [osm_features, city_snapshot]
