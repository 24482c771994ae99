"""Issue 20, rows 1, 2, 3 and 6: a city's tables and index are one generation.

Real ``gotpr`` processes build the KITTI patch into one warehouse; the cities file
changes the grid between builds (50 m, 40 m), so each rebuild changes the cells.
The tests share that warehouse and run in file order. Wall-clock waits are safety
nets with wide margins, never assertions about speed.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from gotpr.store import generations
from gotpr.store import warehouse as wh
from pipelines import cli

pytestmark = pytest.mark.slow

CITY = "kitti"
GOTPR = [sys.executable, "-m", "pipelines.cli"]
SELECT = "warehouse,text,retrieval"
BUILD_TIMEOUT = 900


def write_cities(path: Path, kitti: Path, spacing: int) -> None:
    path.write_text(f'[cities.{CITY}]\nsource = "{kitti}"\nspacing_m = {spacing}\n',
                    encoding="utf-8")


@pytest.fixture(scope="module")
def site(tmp_path_factory, shared_osm):
    base = tmp_path_factory.mktemp("generations")
    kitti = shared_osm("karlsruhe-kitti-0005.osm.bz2")
    cities = base / "cities.toml"
    write_cities(cities, kitti, 50)
    root = base / "wh"
    env = os.environ | {
        "GOTPR_CITIES": str(cities), "GOTPR_WAREHOUSE": str(root),
        "GOTPR_LOGS": str(base / "logs"), "GOTPR_DAGSTER_EPHEMERAL": "1",
        "PYTHONPATH": str(Path(cli.__file__).parent.parent),
    }
    env.pop("DAGSTER_HOME", None)
    build = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                           capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert build.returncode == 0, build.stderr
    return {"root": root, "env": env, "cities": cities, "kitti": kitti}


def index_ids(gen: Path) -> list:
    return np.load(gen / "cell_index" / "ids.npy").tolist()


def cell_ids(gen: Path) -> list:
    return pq.read_table(gen / "tables" / "cells" / "part-0.parquet").column(
        "cell_id").to_pylist()


def assert_whole(gen: Path) -> None:
    assert generations.problems(gen) == []
    assert sorted(index_ids(gen)) == sorted(cell_ids(gen))


def test_a_build_publishes_one_whole_generation(site):
    root = site["root"]
    gen = generations.current(root, CITY)
    assert gen is not None and gen.name == "gen-000001"
    manifest = generations.read_manifest(gen)
    assert {"cells", "scene_nodes", "text_nodes", "label_vectors", "snapshots"} <= set(
        manifest["tables"])
    assert manifest["cell_index"]["cells"] == len(cell_ids(gen))
    assert_whole(gen)
    assert generations.stagings(root, CITY) == []
    assert generations.read_claim(root, CITY) is None


def _wait_for(predicate, proc, what: str, timeout: float = BUILD_TIMEOUT):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = predicate()
        if found:
            return found
        assert proc.poll() is None, f"build ended before {what}: {proc.communicate()}"
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def _new_scene_tables(root: Path):
    """The staging folder once the build has rewritten its scene tables."""
    current = generations.current(root, CITY)
    for staging in generations.stagings(root, CITY):
        new = staging / "tables" / "scene_edges" / "part-0.parquet"
        old = current / "tables" / "scene_edges" / "part-0.parquet"
        if new.exists() and new.stat().st_ino != old.stat().st_ino:
            return staging
    return None


def test_sigterm_after_the_scene_tables_keeps_the_old_generation_and_the_next_build_repairs(
        site, capsys, monkeypatch):
    root, env = site["root"], site["env"]
    before = generations.current(root, CITY)
    old_cells = cell_ids(before)
    write_cities(site["cities"], site["kitti"], 40)  # a finer grid: other cells
    proc = subprocess.Popen([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    staging = _wait_for(lambda: _new_scene_tables(root), proc, "the new scene tables")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == cli.EXIT_INTERRUPTED, err
    line = err.strip().splitlines()[-1]
    assert "interrupted" in line and f"generation {before.name} stays current" in line
    # Readers still get the old generation, whole: its cells and the index built on them.
    assert generations.current(root, CITY) == before
    assert cell_ids(before) == old_cells
    assert_whole(before)
    from gotpr.retrieval.retriever import Retriever

    retriever = Retriever.open(CITY, root)
    assert sorted(retriever.city.cell_ids) == sorted(old_cells)
    # The partial generation is recognisable; doctor names it and leaves the current one.
    assert staging.exists() and generations.stagings(root, CITY) == [staging]
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    assert cli.main(["doctor"]) == 1
    out = capsys.readouterr().out
    assert f"stale: {staging}" in out and before.name not in out

    build = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                           capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert build.returncode == 0, build.stderr
    after = generations.current(root, CITY)
    assert after != before and not staging.exists()
    assert len(cell_ids(after)) > len(old_cells)
    assert_whole(after)
    assert before.exists()  # kept as history


def test_readers_during_a_rebuild_see_one_generation(site):
    from gotpr.retrieval.retriever import Retriever

    root, env = site["root"], site["env"]
    before = generations.current(root, CITY)
    write_cities(site["cities"], site["kitti"], 50)
    proc = subprocess.Popen([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = set()
    opened = 0
    try:
        while proc.poll() is None:
            retriever = Retriever.open(CITY, root)
            ids = sorted(retriever.city.cell_ids)
            assert ids == sorted(retriever.index._ids.tolist()), "cells and index disagree"
            seen.add(len(ids))
            opened += 1
    finally:
        _, err = proc.communicate(timeout=BUILD_TIMEOUT)
    assert proc.returncode == 0, err
    after = generations.current(root, CITY)
    assert after != before
    retriever = Retriever.open(CITY, root)
    seen.add(len(retriever.city))
    print(f"opened {opened} times during the rebuild; cell counts seen: {sorted(seen)}")
    assert seen == {len(cell_ids(before)), len(cell_ids(after))} or seen == {
        len(cell_ids(after))}
    assert_whole(after)


def test_a_deleted_index_or_table_is_rebuilt_by_the_next_build(site, capsys, monkeypatch):
    root, env = site["root"], site["env"]
    # A persistent Dagster instance in the warehouse (the default): Dagster's records say
    # every asset is fresh, the files say otherwise, and the files win.
    env = {k: v for k, v in env.items() if k != "GOTPR_DAGSTER_EPHEMERAL"}
    first = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                           capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert first.returncode == 0, first.stderr
    assert (root / "dagster_home").is_dir()  # the instance belongs to the warehouse
    gen = generations.current(root, CITY)
    same = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert same.returncode == 0, same.stderr
    assert generations.current(root, CITY) == gen  # unchanged: nothing rebuilt

    wh.remove_path(gen / "cell_index")
    wh.remove_path(gen / "tables" / "scene_edges")
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    assert cli.main(["doctor"]) == 1
    out = capsys.readouterr().out
    assert "city kitti: the cell index is missing" in out and "table scene_edges" in out
    assert gen.exists()  # doctor --fix never removes a generation
    assert cli.main(["doctor", "--fix"]) == 1 and gen.exists()
    capsys.readouterr()

    repair = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                            capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert repair.returncode == 0, repair.stderr
    fixed = generations.current(root, CITY)
    assert fixed != gen
    assert_whole(fixed)
    assert cli.main(["doctor"]) == 0, capsys.readouterr().out


def test_a_dagster_run_and_a_cli_build_of_one_city_exclude_each_other(site):
    """Row 3: the lock is taken inside the pipeline, so a run started by Dagster itself
    (``dagster job execute``, the multiprocess executor) holds the city against the CLI,
    and the CLI's run holds it against Dagster."""
    root, env = site["root"], site["env"]
    home = root.parent / "dagster_home_cli"
    home.mkdir(exist_ok=True)
    denv = env | {"DAGSTER_HOME": str(home)}
    dagster = os.path.join(os.path.dirname(sys.executable), "dagster")
    subprocess.run([dagster, "instance", "migrate"], env=denv, check=True,
                   capture_output=True, timeout=300)
    write_cities(site["cities"], site["kitti"], 40)
    before = generations.current(root, CITY)
    job = subprocess.Popen(
        [dagster, "job", "execute", "-m", "pipelines.definitions", "-j", "city_warehouse_job",
         "--tags", f'{{"dagster/partition": "{CITY}"}}'],
        env=denv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(lambda: generations.read_claim(root, CITY), job, "the run's claim")
        cli_build = subprocess.run([*GOTPR, "build", CITY, "--select", "warehouse"], env=env,
                                   capture_output=True, text=True, timeout=BUILD_TIMEOUT)
        assert cli_build.returncode == 2, cli_build.stderr
        line = cli_build.stderr.strip().splitlines()[-1]
        assert f"city '{CITY}' is being built by pid" in line and "(run " in line
    finally:
        out, _ = job.communicate(timeout=BUILD_TIMEOUT)
    assert job.returncode == 0, out[-3000:]
    after = generations.current(root, CITY)
    assert after != before
    # A warehouse-only run over a changed grid: the old index does not fit, so it is left
    # out of the generation rather than published beside other cells.
    assert generations.problems(after) == []
    assert not (after / "cell_index").exists()

    proc = subprocess.Popen([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        _wait_for(lambda: generations.read_claim(root, CITY), proc, "the CLI run's claim")
        second = subprocess.run(
            [dagster, "job", "execute", "-m", "pipelines.definitions", "-j",
             "city_warehouse_job", "--tags", f'{{"dagster/partition": "{CITY}"}}'],
            env=denv, capture_output=True, text=True, timeout=BUILD_TIMEOUT)
        assert second.returncode != 0
        assert f"city '{CITY}' is being built by pid {proc.pid}" in second.stdout + \
            second.stderr
    finally:
        _, err = proc.communicate(timeout=BUILD_TIMEOUT)
    assert proc.returncode == 0, err
    assert_whole(generations.current(root, CITY))


@pytest.fixture()
def small_disk(tmp_path):
    """A real 24 MB file system (tmpfs), unmounted after the test; skipped where this
    process may not mount one."""
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=24m", "tmpfs", str(mount)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", "-l", str(mount)], check=False)


def _fill(path: Path, leave: int) -> Path:
    """Fill the file system of ``path`` up to ``leave`` free bytes with one file."""
    filler = path / "filler.bin"
    free = os.statvfs(path).f_bavail * os.statvfs(path).f_frsize
    with open(filler, "wb") as out:
        out.write(b"\0" * max(0, free - leave))
    return filler


def test_a_full_disk_midway_keeps_the_old_generation_and_the_next_build_repairs(
        site, small_disk):
    root = small_disk / "wh"
    env = site["env"] | {"GOTPR_WAREHOUSE": str(root)}
    write_cities(site["cities"], site["kitti"], 50)
    first = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                           capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert first.returncode == 0, first.stderr
    before = generations.current(root, CITY)
    assert_whole(before)

    filler = _fill(small_disk, leave=200_000)  # room for a few tables, not a whole build
    write_cities(site["cities"], site["kitti"], 40)
    full = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                          capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert full.returncode == 2, full.stderr
    line = full.stderr.strip().splitlines()[-1]
    print(line)
    assert line.startswith("gotpr: error: ") and f"generation {before.name} stays current" in line
    assert generations.current(root, CITY) == before
    assert_whole(before)

    filler.unlink()
    repair = subprocess.run([*GOTPR, "build", CITY, "--select", SELECT], env=env,
                            capture_output=True, text=True, timeout=BUILD_TIMEOUT)
    assert repair.returncode == 0, repair.stderr
    after = generations.current(root, CITY)
    assert after != before and len(cell_ids(after)) > len(cell_ids(before))
    assert_whole(after)
    assert generations.stagings(root, CITY) == []
