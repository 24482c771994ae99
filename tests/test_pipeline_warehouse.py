"""The city-warehouse assets through Dagster, with real resources and real extracts."""

import os
import subprocess
import sys
import time

import dagster as dg
import pytest
from conftest import TEST_CITIES, pipeline_defs

from gotpr.errors import WarehouseError
from gotpr.store import sql, warehouse
from pipelines.definitions import materialize

WAREHOUSE_ASSETS = dg.AssetSelection.groups("city_warehouse")


def run_city(city, root, raise_on_error=True):
    return materialize(pipeline_defs(root), WAREHOUSE_ASSETS, partition_key=city,
                       raise_on_error=raise_on_error)


def city_keys() -> list[str]:
    cells = pipeline_defs().resolve_asset_graph().get(dg.AssetKey("cells"))
    return cells.partitions_def.get_partition_keys()


@pytest.fixture(scope="module")
def built(kitti_built):
    """The session's KITTI warehouse (tests/conftest.py), built with every per-city asset."""
    return kitti_built


def test_partitions_are_the_configured_cities():
    keys = city_keys()
    assert {"helsinki", "karlsruhe", "sydney", "toronto", "kitti"} <= set(keys)


def test_materialize_writes_tables_metadata_and_passing_checks(built):
    root, result = built
    assert result.success
    for table in ("osm_features", "cells", "scene_nodes", "scene_edges"):
        assert warehouse.has_table(table, "kitti", root)
    mats = {m.asset_key.to_user_string(): m for m in result.get_asset_materialization_events()}
    cells_md = mats["cells"].materialization.metadata
    assert cells_md["dagster/row_count"].value > 20
    assert "data:image/png;base64," in cells_md["map"].value
    nodes_md = mats["scene_nodes"].materialization.metadata
    assert "| label | nodes |" in nodes_md["label_histogram"].value
    assert nodes_md["bytes"].value > 0
    evaluations = result.get_asset_check_evaluations()
    assert len(evaluations) == 5 and all(e.passed for e in evaluations)


def test_sql_views_and_examples(built):
    root, _ = built
    counts = sql.query("SELECT count(*) AS n FROM cells WHERE city = 'kitti'", root)
    assert counts["n"].iloc[0] == len(warehouse.read_table("cells", "kitti", root))
    hist = sql.query((sql.EXAMPLES_DIR / "relation_histogram.sql").read_text(), root)
    assert set(hist["relation"]) == {"north", "south", "east", "west"}
    assert hist["share"].sum() == pytest.approx(1.0, abs=0.01)
    top = sql.query((sql.EXAMPLES_DIR / "top_labels.sql").read_text(), root)
    assert 0 < len(top) <= 10
    pair = sql.query((sql.EXAMPLES_DIR / "label_pair_relation.sql").read_text(), root)
    assert list(pair.columns) == ["city", "cell_id", "lat", "lon"]
    assert sql.refresh_views(root).exists()


@pytest.mark.parametrize("statement", [
    "DELETE FROM cells", "DROP VIEW cells", "CREATE TABLE x AS SELECT 1",
    "COPY cells TO '/tmp/x.csv'", "INSERT INTO cells VALUES (1)", "ATTACH 'x.db'",
    "SELECT 1; DELETE FROM cells", "",
])
def test_sql_refuses_writes(built, statement):
    root, _ = built
    with pytest.raises(WarehouseError):
        sql.query(statement, root)


def test_sql_unknown_table_names_what_is_built(built):
    root, _ = built
    with pytest.raises(WarehouseError, match="tables built so far: cells"):
        sql.query("SELECT * FROM report", root)  # the cross-city report: not built


def test_empty_area_fails_clearly_and_leaves_no_partition(tmp_path):
    result = run_city("kitti_empty", tmp_path, raise_on_error=False)
    assert not result.success
    failure = [e for e in result.all_events if e.event_type_value == "STEP_FAILURE"][0]
    assert "no OSM features" in str(failure.event_specific_data.error)
    assert not warehouse.has_table("osm_features", "kitti_empty", tmp_path)
    assert not warehouse.has_table("cells", "kitti_empty", tmp_path)


def test_broken_extract_fails_clearly_and_leaves_no_partition(tmp_path):
    result = run_city("broken", tmp_path, raise_on_error=False)
    assert not result.success
    failure = [e for e in result.all_events if e.event_type_value == "STEP_FAILURE"][0]
    assert "truncated.osm.bz2" in str(failure.event_specific_data.error)
    assert warehouse.tables(tmp_path) == []


def test_weekly_schedule_requests_every_city():
    import datetime

    when = datetime.datetime(2026, 12, 14, 3, tzinfo=datetime.UTC)
    context = dg.build_schedule_context(scheduled_execution_time=when)
    schedule = pipeline_defs().resolve_schedule_def("weekly_city_refresh")
    requests = list(schedule(context))
    assert sorted(r.partition_key for r in requests) == sorted(city_keys())
    assert len({r.run_key for r in requests}) == len(requests)


def test_definitions_load():
    defs = pipeline_defs()
    assert defs.resolve_job_def("city_warehouse_job") is not None
    assert defs.resolve_schedule_def("weekly_city_refresh").cron_schedule == "0 3 * * 1"


@pytest.mark.slow
def test_two_cities_in_parallel_with_the_multiprocess_executor(tmp_path):
    """Two runs at once, each with Dagster's default multiprocess executor, one warehouse."""
    home = tmp_path / "dagster_home"
    home.mkdir()
    root = tmp_path / "wh"
    # The code location reads the cities and the warehouse from the settings when it loads.
    env = os.environ | {"DAGSTER_HOME": str(home), "GOTPR_WAREHOUSE": str(root),
                        "GOTPR_CITIES": str(TEST_CITIES)}
    dagster = os.path.join(os.path.dirname(sys.executable), "dagster")
    # Create the instance's storage once: two runs creating it at once race on its tables.
    subprocess.run([dagster, "instance", "migrate"], env=env, check=True, capture_output=True,
                   timeout=120)
    procs = [
        subprocess.Popen(
            [dagster, "job", "execute", "-m", "pipelines.definitions", "-j",
             "city_warehouse_job", "--tags", f'{{"dagster/partition": "{city}"}}'],
            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
            start_new_session=True,
        )
        for city in ("sydney_cbd", "toronto_downtown")
    ]
    deadline = time.monotonic() + 900  # a safety net: step processes start slowly under load
    outputs = []
    for p in procs:
        out, _ = p.communicate(timeout=max(1, deadline - time.monotonic()))
        outputs.append(out)
        assert p.returncode == 0, out[-3000:]
    assert all("RUN_SUCCESS" in out for out in outputs)
    for city in ("sydney_cbd", "toronto_downtown"):
        assert len(warehouse.read_table("scene_edges", city, root)) > 0
    both = sql.query("SELECT city, count(*) AS n FROM cells GROUP BY city ORDER BY city", root)
    assert list(both["city"]) == ["sydney_cbd", "toronto_downtown"]
