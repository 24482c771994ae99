"""gotpr.store.generations without Dagster: publish, pins, claims, legacy reads, pruning."""

from __future__ import annotations

import json
import subprocess
import sys

import pandas as pd
import pytest

from gotpr.errors import LockedError, NotBuiltError, WarehouseError
from gotpr.store import generations, warehouse

CITY = "g"


def cells(n: int) -> pd.DataFrame:
    return pd.DataFrame({"city": [CITY] * n, "cell_id": list(range(n)), "lat": [1.0] * n,
                         "lon": [2.0] * n, "n_nodes": [6] * n, "split": ["train"] * n})


def build(root, run_id: str, n: int, snapshot_id: str | None = None) -> dict:
    generations.join(root, CITY, run_id)
    try:
        warehouse.write_table("cells", CITY, cells(n), root)
        return generations.publish(root, CITY, run_id, snapshot_id=snapshot_id)
    finally:
        generations.leave(root, CITY)


def test_reading_a_partition_never_built_names_the_table_city_and_the_build(tmp_path):
    build(tmp_path, "r1", 3)
    for read in (lambda: warehouse.read_table("scene_nodes", CITY, tmp_path),
                 lambda: warehouse.read_columns("scene_nodes", CITY, ["node_id"], tmp_path)):
        with pytest.raises(NotBuiltError, match=r"table 'scene_nodes' has no partition for "
                                                r"city 'g' .*\(gotpr build g\)$"):
            read()
    assert warehouse.read_columns("cells", CITY, ["cell_id"], tmp_path).num_rows == 3


def test_a_city_without_generations_is_read_in_the_legacy_layout_and_seeds_the_first(tmp_path):
    warehouse.write_table("cells", CITY, cells(3), tmp_path)
    legacy = tmp_path / "parquet" / "cells" / f"city={CITY}" / "part-0.parquet"
    assert legacy.is_file() and len(warehouse.read_table("cells", CITY, tmp_path)) == 3
    staging = generations.join(tmp_path, CITY, "run-a")
    try:  # the staging generation starts as the legacy tables (hard links)
        part = staging / "tables" / "cells" / "part-0.parquet"
        assert part.stat().st_ino == legacy.stat().st_ino
        assert len(warehouse.read_table("cells", CITY, tmp_path)) == 3
        generations.publish(tmp_path, CITY, "run-a")
    finally:
        generations.leave(tmp_path, CITY)
    assert generations.current(tmp_path, CITY).name == "gen-000001"
    assert warehouse.partition_dir("cells", CITY, tmp_path).parent.parent.name == "gen-000001"


def test_a_pinned_reader_keeps_its_generation_across_a_publish(tmp_path):
    build(tmp_path, "run-a", 3, "s1")
    with warehouse.pinned(CITY, tmp_path) as gen:
        build(tmp_path, "run-b", 5, "s2")
        assert len(warehouse.read_table("cells", CITY, tmp_path)) == 3
        assert gen.name == "gen-000001"
    assert len(warehouse.read_table("cells", CITY, tmp_path)) == 5


def test_a_live_claim_refuses_another_run_and_a_dead_one_is_taken_over(tmp_path):
    generations.join(tmp_path, CITY, "run-a")
    generations.leave(tmp_path, CITY)
    with pytest.raises(LockedError, match=r"city 'g' is being built by pid \d+ .*\(run run-a\)"):
        generations.join(tmp_path, CITY, "run-b")
    # The claim of a run whose processes are all gone is stale.
    dead = int(subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                              capture_output=True, text=True, check=True).stdout)
    claim_file = generations.city_root(tmp_path, CITY) / generations.CLAIM
    claim = json.loads(claim_file.read_text())
    claim_file.write_text(json.dumps({**claim, "pids": [dead]}))
    old_staging = generations.stagings(tmp_path, CITY)
    staging = generations.join(tmp_path, CITY, "run-b")
    generations.leave(tmp_path, CITY)
    assert generations.stagings(tmp_path, CITY) == [staging] and staging not in old_staging
    with pytest.raises(WarehouseError, match="not being built by run run-a"):
        generations.publish(tmp_path, CITY, "run-a")


def test_an_index_of_other_cells_is_left_out_of_the_generation(tmp_path):
    import numpy as np

    staging = generations.join(tmp_path, CITY, "run-a")
    try:
        warehouse.write_table("cells", CITY, cells(4), tmp_path)
        index = staging / "cell_index"
        index.mkdir()
        np.save(index / "ids.npy", np.arange(3))
        (index / "index.json").write_text("{}")
        assert "the cell index holds 3 cells, the cells table 4" in " ".join(
            generations.problems(staging))
        published = generations.publish(tmp_path, CITY, "run-a")
    finally:
        generations.leave(tmp_path, CITY)
    assert published["dropped"] == ["cell_index"] and published["cell_index"] is None
    assert generations.problems(generations.current(tmp_path, CITY)) == []


def test_history_keeps_one_generation_per_snapshot(tmp_path):
    for i, sid in enumerate(["s1", "s2", "s2", "s3", "s4", "s5", "s6"]):
        build(tmp_path, f"run-{i}", 2 + i, sid)
    kept = generations.kept(tmp_path, CITY)
    # current is s6; four superseded snapshots by default, the newest generation of each
    assert [sid for sid, _ in generations.kept(tmp_path, CITY)] == ["s2", "s3", "s4", "s5"]
    assert dict(kept)["s2"].name == "gen-000003"


def test_a_staging_path_maps_to_its_published_path(tmp_path):
    path = tmp_path / "cities" / CITY / ".gen-000008.staging-abc123" / "tables" / "x"
    assert generations.published_path(path) == tmp_path / "cities" / CITY / "gen-000008" / \
        "tables" / "x"
    assert generations.published_path(tmp_path / "a") == tmp_path / "a"


@pytest.mark.parametrize("name", ["../evil", "kitti/../../evil", "", ".hidden", "a/b"])
def test_a_city_name_is_a_plain_folder_name(tmp_path, name):
    with pytest.raises(WarehouseError, match="not a city name"):
        warehouse.partition_dir("cells", name, tmp_path)


def test_a_held_generation_outlives_pruning_and_goes_once_released(tmp_path):
    build(tmp_path, "run-0", 2, "s0")
    first = generations.current(tmp_path, CITY)
    held = generations.hold(first)
    pruned = []
    for i in range(1, 7):  # six publishes of new snapshots: four kept, gen 1 beyond them
        pruned += build(tmp_path, f"run-{i}", 2 + i, f"s{i}")["pruned"]
    assert pruned == ["gen-000002"]  # the others still go
    assert first.is_dir() and len(warehouse.read_table("cells", CITY, tmp_path)) == 8
    with warehouse.pinned(CITY, tmp_path, folder=first):
        assert len(warehouse.read_table("cells", CITY, tmp_path)) == 2
    # another process's prune honours the hold (a lock the kernel drops with its holder)
    prune = ("from gotpr.store import generations; import sys; "
             "print([p.name for p in generations.prune(sys.argv[1], 'g', keep=4)])")
    other = subprocess.run([sys.executable, "-c", prune, str(tmp_path)], capture_output=True,
                           text=True, check=True)
    assert other.stdout.strip() == "[]" and first.is_dir()
    held.release()
    assert build(tmp_path, "run-7", 9, "s7")["pruned"] == ["gen-000001", "gen-000003"]
    assert not first.exists()
    with pytest.raises(WarehouseError, match="gen-000001 .* was removed"):
        generations.hold(first)
