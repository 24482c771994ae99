"""Snapshots and change-aware refresh, on two versions of the KITTI extract.

Version 1 is the shared extract rewritten by pyosmium; version 2 is derived from
it in the test: every feature of three cells untagged (removed as features) and
three named elements renamed. Each refresh is a real Dagster run of the
city-warehouse assets on one Dagster instance, so data versions carry over; the
tests share that state and run in file order.
"""

import json
import os

import dagster as dg
import osmium
import pandas as pd
import pytest
from conftest import pipeline_defs

from assets.resources import WarehouseResource
from gotpr.store import generations, snapshots, sql, warehouse
from pipelines.definitions import ALL_CHECKS

pytestmark = pytest.mark.slow  # several full warehouse builds and refreshes

CITY = "kitti"  # a partition of the test cities file; its source is overridden below
BBOX = [49.0080, 8.4190, 49.0150, 8.4300]  # fixed, so both versions share one grid
RENAMES = 3
_TYPES = {"n": "node", "w": "way", "r": "relation"}


def derive(source, target, untag=frozenset(), rename=None):
    """Write ``source`` to ``target`` with pyosmium, untagging and renaming elements.

    Untagged elements stay in the file (ways still need their nodes) but are no
    longer features.
    """
    rename = rename or {}
    tmp = target.with_name(f".{target.name}.tmp.osm.pbf")
    tmp.unlink(missing_ok=True)
    with osmium.SimpleWriter(str(tmp)) as writer:
        for obj in osmium.FileProcessor(str(source)):
            key = (_TYPES[obj.type_str()], obj.id)
            if key in untag:
                obj = obj.replace(tags={})
            elif key in rename:
                tags = dict(obj.tags)
                tags["name"] = rename[key]
                obj = obj.replace(tags=tags)
            writer.add(obj)
    os.replace(tmp, target)  # the refreshed extract appears at the same path, whole


def refresh(instance, root, cities, extra_checks=()):
    defs = pipeline_defs(root, cities_file=cities)
    return dg.materialize(
        [*defs.assets, *defs.asset_checks, *extra_checks],
        selection=dg.AssetSelection.groups("city_warehouse"),
        partition_key=CITY,
        resources=defs.resources,
        instance=instance,
        raise_on_error=False,
    )


def log_lines(instance, result, step=None):
    """The run's event log messages (user log lines included), optionally of one step."""
    return [
        e.user_message for e in instance.all_logs(result.run_id)
        if e.user_message and (step is None or e.step_key == step)
    ]


@pytest.fixture(scope="module")
def setup(tmp_path_factory, shared_osm):
    base = tmp_path_factory.mktemp("snap")
    extract = base / "kitti.osm.pbf"
    derive(shared_osm("karlsruhe-kitti-0005.osm.bz2"), extract)
    cities = base / "cities.toml"
    cities.write_text(
        f'[cities.{CITY}]\nsource = "{extract}"\nbbox = {json.dumps(BBOX)}\nspacing_m = 50\n',
        encoding="utf-8",
    )
    return base, extract, cities, dg.DagsterInstance.ephemeral(), base / "wh"


@pytest.fixture(scope="module")
def first(setup):
    _, _, cities, instance, root = setup
    result = refresh(instance, root, cities)
    assert result.success
    return result


def test_first_build_records_a_snapshot_with_hash_and_data_timestamp(setup, first):
    _, _, _, _, root = setup
    mat = first.asset_materializations_for_node("osm_features")[0]
    recorded = snapshots.latest(CITY, root)
    assert recorded["content_hash"].startswith("sha256:")
    assert mat.metadata["content_hash"].value == recorded["content_hash"]
    # the extract has no header timestamp: the newest element edit stands in
    assert mat.metadata["data_timestamp"].value == "2016-03-17T22:12:44+00:00"
    assert str(recorded["data_timestamp"]) == "2016-03-17 22:12:44+00:00"
    version = setup[3].get_latest_data_version_record(dg.AssetKey("osm_features"),
                                                      partition_key=CITY)
    assert version.asset_materialization.tags["dagster/data_version"] == recorded["content_hash"]
    assert set(recorded["tables"]) >= {"osm_features", "cells", "scene_nodes", "scene_edges"}
    assert recorded["tables"]["cells"]["rows"] == len(warehouse.read_table("cells", CITY, root))
    assert snapshots.read_pending(CITY, root) is None
    assert snapshots.kept_ids(CITY, root) == []  # nothing superseded yet


def test_unchanged_refresh_skips_everything_downstream(setup, first):
    _, _, cities, instance, root = setup
    before = snapshots.history(CITY, root)
    result = refresh(instance, root, cities)
    assert result.success
    skipped = {e.step_key for e in result.all_events if e.event_type_value == "STEP_SKIPPED"}
    assert {"scene_graphs", "snapshots"} <= skipped
    assert not result.get_asset_materialization_events()
    assert any("unchanged since snapshot" in m for m in log_lines(instance, result, "osm_features"))
    assert any("Skipping step scene_graphs due to skipped dependencies" in m
               for m in log_lines(instance, result))
    pd.testing.assert_frame_equal(snapshots.history(CITY, root), before)
    for line in log_lines(instance, result):
        if "unchanged" in line or "Skipping step" in line:
            print(line)


def test_changed_extract_makes_a_new_snapshot_and_keeps_the_previous(setup, first):
    _, extract, cities, instance, root = setup
    old_id = snapshots.latest(CITY, root)["snapshot_id"]
    cells = warehouse.read_table("cells", CITY, root)
    nodes = warehouse.read_table("scene_nodes", CITY, root)
    gone = cells.nlargest(3, "lat")["cell_id"]
    untag = set(zip(*[nodes.loc[nodes["cell_id"].isin(gone), c] for c in ("osm_type", "osm_id")],
                    strict=True))
    named = nodes[nodes["name"].notna() & ~nodes["cell_id"].isin(gone)]
    named = named.drop_duplicates(["osm_type", "osm_id"]).drop_duplicates("name")
    named = named[~named.set_index(["osm_type", "osm_id"]).index.isin(untag)].head(RENAMES)
    rename = {(t, i): f"{n} Neu" for t, i, n in zip(named["osm_type"], named["osm_id"],
                                                       named["name"], strict=True)}
    derive(extract, extract, untag=untag, rename=rename)

    result = refresh(instance, root, cities)
    assert result.success
    new = snapshots.latest(CITY, root)
    assert new["snapshot_id"] != old_id and new["previous_id"] == old_id
    assert snapshots.kept_ids(CITY, root) == [old_id]
    kept = snapshots.read_version("cells", CITY, old_id, root)
    pd.testing.assert_frame_equal(kept, cells)

    changes = sql.query((sql.EXAMPLES_DIR / "changes_since_last_week.sql").read_text(), root)
    print(changes.to_string())
    assert set(changes["since"]) == {old_id}
    counts = changes["change"].value_counts().to_dict()
    removed = changes.loc[changes["change"] == "cell removed", ["lat", "lon"]]
    assert counts.get("cell removed", 0) >= 3
    assert set(map(tuple, cells.loc[cells["cell_id"].isin(gone), ["lat", "lon"]].to_numpy())) <= \
        set(map(tuple, removed.to_numpy()))
    relabelled = changes[changes["change"] == "label changed"]
    assert set(relabelled["new_label"]) == set(rename.values())
    assert all(new == f"{old} Neu" for old, new in zip(relabelled["old_label"],
                                                        relabelled["new_label"], strict=True))
    summary = snapshots.changes(CITY, old_id, root)
    assert summary["cells_removed"] == counts["cell removed"]
    assert summary["labels_changed"] == len(relabelled)
    mat = result.asset_materializations_for_node("snapshots")[0]
    assert mat.metadata["changes_since_previous"].value == summary
    listing = sql.query((sql.EXAMPLES_DIR / "snapshots.sql").read_text(), root)
    assert list(listing["snapshot_id"]) == [new["snapshot_id"], old_id]


@dg.asset_check(asset="scene_nodes", blocking=True,
                description="Test only: fails once an element is renamed 'Verboten'.")
def no_forbidden_name(context: dg.AssetCheckExecutionContext, store: WarehouseResource):
    nodes = warehouse.read_table("scene_nodes", context.partition_key, store.path())
    bad = int((nodes["label"] == "Verboten").sum())
    return dg.AssetCheckResult(passed=bad == 0, metadata={"bad_rows": bad})


def test_refresh_failing_a_blocking_check_leaves_the_previous_tables(setup, first):
    _, extract, cities, instance, root = setup
    current = snapshots.latest(CITY, root)
    before = {t: warehouse.read_table(t, CITY, root) for t in current["tables"]}
    nodes = before["scene_nodes"]
    victim = nodes[nodes["name"].notna()].iloc[0]
    derive(extract, extract, rename={(victim["osm_type"], int(victim["osm_id"])): "Verboten"})

    result = refresh(instance, root, cities, definitions_with_check())
    assert not result.success
    failed = {e.step_key for e in result.all_events if e.event_type_value == "STEP_FAILURE"}
    assert failed == {"scene_nodes_no_forbidden_name"}
    assert not result.asset_materializations_for_node("snapshots")
    generation = generations.current_name(root, CITY)
    assert any(f"generation {generation} (snapshot {current['snapshot_id']}) stays current" in m
               for m in log_lines(instance, result))
    for table, frame in before.items():
        restored = warehouse.read_table(table, CITY, root)
        if table == "osm_features":
            assert restored.geometry.to_wkb().tolist() == frame.geometry.to_wkb().tolist()
            restored, frame = (pd.DataFrame(f.drop(columns="geometry")) for f in (restored, frame))
        pd.testing.assert_frame_equal(restored, frame, obj=table)
    assert snapshots.latest(CITY, root)["snapshot_id"] == current["snapshot_id"]
    assert snapshots.read_pending(CITY, root) is None


def definitions_with_check():
    from assets import osm

    return osm.with_rollback([no_forbidden_name])


def test_scene_checks_are_blocking_and_assets_versioned():
    checks = [spec for c in ALL_CHECKS for spec in c.check_specs]
    assert len(checks) >= 5 and all(spec.blocking for spec in checks)
    graph = pipeline_defs().resolve_asset_graph()
    for key in ("osm_features", "cells", "scene_nodes", "scene_edges", "snapshots"):
        assert graph.get(dg.AssetKey(key)).code_version


def test_a_failed_first_build_publishes_nothing_and_the_next_removes_it(tmp_path, shared_osm):
    from gotpr.cities import get_city
    from gotpr.osm.sources import load_features

    city = get_city(CITY)
    frame = load_features(city, tmp_path)
    staging = generations.join(tmp_path, CITY, "run-one")
    try:
        warehouse.write_table("osm_features", CITY, frame, tmp_path)
        assert (staging / "tables" / "osm_features" / "part-0.parquet").is_file()
    finally:
        generations.leave(tmp_path, CITY)
    assert generations.fail(tmp_path, CITY, "run-one") is not None
    assert generations.current(tmp_path, CITY) is None
    assert not warehouse.has_table("osm_features", CITY, tmp_path)  # nothing was published
    assert generations.stagings(tmp_path, CITY) == [staging]  # recognisable, by its name
    again = generations.join(tmp_path, CITY, "run-two")  # the next build removes it
    generations.leave(tmp_path, CITY)
    assert generations.stagings(tmp_path, CITY) == [again] and not staging.exists()


def test_a_new_embedder_checkpoint_rebuilds_an_unchanged_city(setup, first):
    """Same extract, another checkpoint in the warehouse: the refresh must not skip, since
    every cell index built with the old checkpoint is stale; its digest is recorded.
    (Last in the file: it adds a snapshot the tests above count.)"""
    import hashlib

    from gotpr.retrieval.paths import checkpoint_path

    _, _, cities, instance, root = setup
    committed = hashlib.sha256(checkpoint_path().read_bytes()).hexdigest()[:16]
    recorded = json.loads(snapshots.latest(CITY, root)["code_versions"])
    assert recorded["(embedder checkpoint)"] == committed
    own = root / "models" / "gotpr-embedder.pt"
    own.parent.mkdir(parents=True, exist_ok=True)
    own.write_bytes(b"another checkpoint")  # the warehouse group never loads it
    try:
        result = refresh(instance, root, cities)
        assert result.success
        assert not any("unchanged since snapshot" in m
                       for m in log_lines(instance, result, "osm_features"))
        assert result.get_asset_materialization_events()
        recorded = json.loads(snapshots.latest(CITY, root)["code_versions"])
        assert recorded["(embedder checkpoint)"] == hashlib.sha256(
            b"another checkpoint").hexdigest()[:16]
    finally:
        own.unlink()
