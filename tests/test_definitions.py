"""The Dagster definitions themselves: they load, every declared input is an asset of the
pipeline, and a small city materialized through the IO manager lands where it says."""

import datetime

import dagster as dg
import pyarrow.parquet as pq
import pytest
from conftest import TEST_CITIES, pipeline_defs

from assets.io_manager import WarehouseIOManager
from gotpr.store import warehouse
from pipelines import definitions

#: The session's built KITTI warehouse (tests/conftest.py's kitti_built).
CITY = "kitti"
TABLES = ("osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_terms",
          "descriptions", "text_nodes", "text_edges", "parse_quality")


def test_built_and_default_definitions_are_loadable(tmp_path):
    dg.Definitions.validate_loadable(pipeline_defs(tmp_path))
    dg.Definitions.validate_loadable(definitions.defs)


def test_partitions_come_from_the_cities_file_given(tmp_path):
    own = tmp_path / "cities.toml"
    own.write_text(f'[cities.only_here]\nsource = "{TEST_CITIES.parent / "x.osm.pbf"}"\n'
                   "spacing_m = 50\n", encoding="utf-8")
    graph = definitions.build_definitions(own, tmp_path).resolve_asset_graph()
    keys = graph.get(dg.AssetKey("cells")).partitions_def.get_partition_keys()
    assert "only_here" in keys and "kitti" not in keys
    schedule = definitions.build_definitions(own).resolve_schedule_def("weekly_city_refresh")
    context = dg.build_schedule_context(
        scheduled_execution_time=datetime.datetime(2026, 12, 14, 3, tzinfo=datetime.UTC))
    assert "only_here" in {r.partition_key for r in schedule(context)}


def test_every_declared_input_and_dependency_is_an_asset_of_the_pipeline():
    defs = pipeline_defs()
    graph = defs.resolve_asset_graph()
    ours = set(graph.materializable_asset_keys)
    for asset in defs.assets:
        for name, key in asset.keys_by_input_name.items():
            assert key in ours, f"{asset.node_def.name}: input {name} -> {key} is no asset"
    for key in ours:
        missing = set(graph.get(key).parent_keys) - ours
        assert not missing, f"{key.to_user_string()} depends on unknown {missing}"
    parents = {k.to_user_string(): {p.to_user_string() for p in graph.get(k).parent_keys}
               for k in ours}
    # The dependency the string deps= had missed (issue 9).
    assert {"cells", "scene_nodes", "osm_features"} <= parents["descriptions"]
    assert parents["text_nodes"] == {"descriptions"}
    assert {"recall", "timings", "sizes"} <= parents["evaluation_report"]


def test_resources_share_one_warehouse_root(tmp_path):
    resources = pipeline_defs(tmp_path).resources
    assert isinstance(resources["io_manager"], WarehouseIOManager)
    assert resources["io_manager"].path() == resources["store"].path() == tmp_path.resolve()


@pytest.fixture(scope="module")
def small_city(kitti_built):
    """The session's KITTI warehouse and the run that built it: read, never written, here."""
    return kitti_built


def test_a_small_city_lands_where_the_io_manager_says(small_city):
    root, result = small_city
    assert result.success
    mats = {m.asset_key.to_user_string(): m.materialization
            for m in result.get_asset_materialization_events()}
    for table in TABLES:
        path = warehouse.partition_file(table, CITY, root)
        assert path.is_file(), table
        metadata = mats[table].metadata
        assert metadata["path"].value == str(path)
        assert metadata["dagster/row_count"].value == pq.ParquetFile(path).metadata.num_rows > 0
        assert metadata["bytes"].value == path.stat().st_size
        columns = [c.name for c in metadata["dagster/column_schema"].schema.columns]
        assert columns == pq.read_schema(path).names
        assert mats[table].partition == CITY
    # Asset-specific metadata stays beside what the IO manager adds.
    assert "label_histogram" in mats["scene_nodes"].metadata
    assert "per_tier" in mats["descriptions"].metadata


def test_steps_ran_in_the_order_of_the_asset_graph(small_city):
    _, result = small_city
    order = [e.asset_key.to_user_string() for e in result.get_asset_materialization_events()]
    graph = pipeline_defs().resolve_asset_graph()
    for position, name in enumerate(order):
        for parent in graph.get(dg.AssetKey(name)).parent_keys:
            if parent.to_user_string() in order:
                assert order.index(parent.to_user_string()) < position, (parent, name)
