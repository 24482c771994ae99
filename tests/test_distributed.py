"""Two cities built through Dagster's Dask executor on a real two-worker cluster.

The cluster is a ``distributed.LocalCluster`` with two worker processes; every
step of both runs executes in one of them (which one is the scheduler's choice).
The tables they write into one warehouse must equal an in-process build of the
same cities. Skips when the ``[distributed]`` extra is not installed.
"""

import os
import time

import dagster as dg
import pandas as pd
import pytest

distributed = pytest.importorskip("distributed", reason="the [distributed] extra is not installed")
pytest.importorskip("dagster_dask", reason="the [distributed] extra is not installed")

from conftest import TEST_CITIES, pipeline_defs  # noqa: E402

from gotpr.store import snapshots, warehouse  # noqa: E402
from pipelines.definitions import materialize  # noqa: E402

pytestmark = pytest.mark.slow  # a Dask cluster and two full city builds

CITIES = ("kitti", "toronto_downtown")
TABLES = ("osm_features", "cells", "scene_nodes", "scene_edges")


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
        dashboard_address=None, silence_logs=40,
    ) as local, distributed.Client(local) as client:
        yield local, set(client.run(os.getpid).values())


def _frame(table, city, root):
    frame = warehouse.read_table(table, city, root)
    if table == "osm_features":  # compare geometries as their WKB bytes
        wkb = frame.geometry.to_wkb()
        frame = pd.DataFrame(frame.drop(columns="geometry")).assign(geometry=wkb)
    return frame


@pytest.mark.timeout(900)  # a safety net: step processes start slowly on a busy machine
def test_two_cities_on_dask_equal_an_in_process_build(tmp_path, cluster):
    from pipelines import distributed as dask_location

    local, worker_pids = cluster
    assert len(worker_pids) == 2 and os.getpid() not in worker_pids
    (tmp_path / "dagster_home").mkdir()
    instance = dg.DagsterInstance.local_temp(str(tmp_path / "dagster_home"))
    root = tmp_path / "dask_wh"
    step_pids = {}
    for city in CITIES:
        started = time.perf_counter()
        with dg.execute_job(
            dask_location.reconstructable_dask_job(str(TEST_CITIES)),
            instance=instance,
            run_config=dask_location.dask_run_config(local.scheduler_address, str(root)),
            tags={"dagster/partition": city},
        ) as result:
            assert result.success, city
            for event in result.all_events:
                if event.event_type_value == "STEP_START":
                    step_pids[(city, event.step_key)] = event.pid
            steps = sorted(e.step_key for e in result.get_step_success_events())
            print(city, "steps on dask:", steps, f"{time.perf_counter() - started:.1f} s")
    # every step ran in a worker process of the cluster, none in this one. Which worker
    # takes a step is the scheduler's choice (the steps of a run are sequential, and Dask
    # may keep them all on one idle worker), so both being used is not asserted: it failed
    # now and then on a loaded machine.
    assert set(step_pids.values()) <= worker_pids, step_pids
    assert os.getpid() not in set(step_pids.values())
    assert {step for _, step in step_pids} >= {"osm_features", "scene_graphs", "snapshots"}

    local_root = tmp_path / "local_wh"
    local = pipeline_defs(local_root)
    for city in CITIES:
        assert materialize(local, dg.AssetSelection.groups("city_warehouse"),
                           partition_key=city).success
    for city in CITIES:
        for table in TABLES:
            pd.testing.assert_frame_equal(_frame(table, city, root),
                                          _frame(table, city, local_root), obj=f"{city}/{table}")
        on_dask, in_process = (snapshots.latest(city, r) for r in (root, local_root))
        assert on_dask["content_hash"] == in_process["content_hash"]
        assert on_dask["tables"] == in_process["tables"]
    print("step pids:", sorted(set(step_pids.values())), "workers:", sorted(worker_pids))
