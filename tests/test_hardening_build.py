"""Issue 8: one writer per city, leftovers of killed writers, bounded grids, SIGTERM, one-line
errors. Concurrency and signals use real ``gotpr`` processes; the rest calls the CLI's
``main`` in-process (the same code path, without a second interpreter start-up).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gotpr import cancel
from gotpr.errors import CityConfigError
from gotpr.scene.cells import check_grid, grid_points
from gotpr.store import locks, sql
from gotpr.store import warehouse as wh
from pipelines import cli

KITTI = "karlsruhe-kitti-0005.osm.bz2"
KITTI_BOX = (49.008, 8.419, 49.020, 8.431)
GOTPR = [sys.executable, "-m", "pipelines.cli"]


@pytest.fixture()
def cities(tmp_path, shared_osm) -> Path:
    """A cities file with the KITTI patch and the bad grids of the issue."""
    kitti = shared_osm(KITTI)
    path = tmp_path / "cities.toml"
    path.write_text(textwrap.dedent(f"""
        [cities.kitti]
        source = "{kitti}"
        spacing_m = 50

        [cities.huge]
        source = "{kitti}"
        bbox = {list(KITTI_BOX)}
        n_cells = 100000000000

        [cities.fine]
        source = "{kitti}"
        spacing_m = 0.001

        [cities.slow]
        source = "{kitti}"
        bbox = {list(KITTI_BOX)}
        n_cells = 1900000

        [cities.gone]
        source = "{tmp_path / 'nowhere.osm.pbf'}"
        spacing_m = 50
    """), encoding="utf-8")
    return path


@pytest.fixture()
def env(cities, warehouse, tmp_path, monkeypatch) -> dict:
    """Environment of a ``gotpr`` process: the cities file, the scratch warehouse, logs."""
    monkeypatch.setenv("GOTPR_CITIES", str(cities))
    monkeypatch.setenv("GOTPR_LOGS", str(tmp_path / "logs"))
    return os.environ | {"PYTHONPATH": str(Path(cli.__file__).parent.parent)}


def gotpr(*args, env, timeout=180) -> subprocess.CompletedProcess:
    return subprocess.run([*GOTPR, *args], env=env, capture_output=True, text=True,
                          timeout=timeout)


def run_main(capsys, *args) -> tuple[int, str]:
    rc = cli.main(list(args))
    return rc, capsys.readouterr().err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("gotpr: error: "), err
    return lines[0]


def cell_count(root: Path) -> int:
    return int(sql.query("SELECT count(*) AS n FROM cells WHERE city = 'kitti'", root)["n"][0])


# --------------------------------------------------------------------------- one writer


@pytest.mark.slow
def test_two_builds_of_one_city_at_once(env, warehouse):
    procs = [subprocess.Popen([*GOTPR, "build", "kitti", "--select", "warehouse"], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=240) for p in procs]
    codes = sorted(p.returncode for p in procs)
    # Either both ran one after the other, or the second was refused at once; never a crash.
    assert codes in ([0, 0], [0, 2]), outs
    for proc, (_, err) in zip(procs, outs, strict=True):
        if proc.returncode == 2:
            assert "city 'kitti' is being built by pid" in one_line(err)
    n = cell_count(warehouse)
    assert n == len(warehouse_cells(warehouse)) > 20
    assert wh.leftovers(warehouse, stale_only=False) == []


def warehouse_cells(root):
    return wh.read_table("cells", "kitti", root)


HOLDER = """
import sys, time
from pathlib import Path
from gotpr.store import locks, warehouse
root = Path(sys.argv[1])
lock = locks.FileLock(warehouse.lock_path("build.city=kitti", root), "city 'kitti'").acquire()
final = warehouse.partition_dir("cells", "kitti", root)
final.parent.mkdir(parents=True, exist_ok=True)
for kind in ("tmp", "old"):  # what a writer killed mid-swap leaves
    left = final.with_name("." + final.name + locks.unique_suffix(kind))
    left.mkdir()
    (left / warehouse.PART_FILE).write_bytes(b"half written")
print("locked", flush=True)
time.sleep(120)
"""


@pytest.mark.slow
def test_a_live_lock_fails_fast_and_a_killed_holders_lock_and_leftovers_go(
        env, warehouse, capsys):
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(warehouse)], env=env,
                              stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        started = time.monotonic()
        rc, err = run_main(capsys, "build", "kitti", "--select", "warehouse")
        # the holder keeps the lock for 120 s: returning well before shows no waiting
        assert rc == 2 and time.monotonic() - started < 60
        line = one_line(err)
        assert f"is being built by pid {holder.pid}" in line and "build.city=kitti.lock" in line
        assert not wh.has_table("cells", "kitti", warehouse)
    finally:
        holder.kill()
        holder.wait()
    # The killed holder's pid is still in the lock file, and its leftovers are on disk.
    lock = wh.lock_path("build.city=kitti", warehouse)
    assert locks.FileLock(lock, "x").holder()["pid"] == holder.pid
    stale = wh.leftovers(warehouse)
    # The .old folder is all that is left of the partition (killed between its two
    # renames): it is the only copy, so it is kept and named, never removed.
    assert [p.name.split(".")[2][:3] for p in stale] == ["tmp"]
    only = list(wh.partition_dir("cells", "kitti", warehouse).parent.glob(".city=kitti.old-*"))
    assert len(only) == 1 and wh.only_copy(only[0])
    # One of a live writer (this process) must survive the clean-up.
    live = wh.partition_dir("cells", "kitti", warehouse).with_name(
        ".city=kitti" + locks.unique_suffix("tmp"))
    live.mkdir()
    rc, out = cli.main(["doctor"]), capsys.readouterr().out
    assert rc == 1 and all(f"stale: {p}" in out for p in stale) and str(live) not in out
    assert f"kept: {only[0]} is the only copy of city=kitti" in out
    assert cli.main(["doctor", "--fix"]) == 1 and only[0].exists()  # never removed
    capsys.readouterr()

    rc, err = run_main(capsys, "build", "kitti", "--select", "warehouse")
    assert rc == 0, err
    assert cell_count(warehouse) > 20
    assert wh.leftovers(warehouse, stale_only=False) == [live]
    live.rmdir()
    wh.remove_path(only[0])
    assert cli.main(["doctor"]) == 0
    assert "no leftovers" in capsys.readouterr().out


def test_stale_siblings_are_removed_at_the_next_write(warehouse):
    import pandas as pd

    final = warehouse_partition = wh.partition_dir("cells", "k", warehouse)
    final.parent.mkdir(parents=True)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True)
    dead_pid = int(dead.stdout)
    stale = [final.with_name(f".city=k.tmp-{dead_pid}-abcdef012345"),
             final.with_name(f".city=k.old-{dead_pid}-abcdef012346"),
             final.with_name(".city=k.tmp-1a2b3c4d")]  # pid-less name of an older version
    for path in stale:
        path.mkdir()
    old = time.time() - 2 * locks.LEGACY_STALE_S
    os.utime(stale[2], (old, old))
    frame = pd.DataFrame({"city": ["k"], "cell_id": [0], "lat": [1.0], "lon": [2.0],
                          "n_nodes": [6], "split": ["train"]})
    wh.write_table("cells", "k", frame, warehouse)
    assert not any(p.exists() for p in stale)
    assert sorted(p.name for p in warehouse_partition.parent.iterdir()) == ["city=k"]


@pytest.mark.slow
def test_concurrent_plots_to_one_path(tmp_path, env):
    """The map PNG of one city written by two processes at once (once: ``cells.tmp.png``)."""
    script = textwrap.dedent("""
        import sys
        from pathlib import Path
        import pandas as pd
        from gotpr.report import plots
        cells = pd.DataFrame({"lat": [49.0, 49.001], "lon": [8.4, 8.401],
                              "split": ["train", "test"], "n_nodes": [6, 9]})
        for _ in range(6):
            plots.cell_map(cells, None, Path(sys.argv[1]))
    """)
    target = tmp_path / "art" / "cells.png"
    procs = [subprocess.Popen([sys.executable, "-c", script, str(target)], env=env,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    errs = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in target.parent.iterdir()] == ["cells.png"]


# --------------------------------------------------------------------------- bounds, signals


def test_grids_are_bounded_before_allocating(monkeypatch):
    started = time.monotonic()
    with pytest.raises(CityConfigError) as exc:
        grid_points(KITTI_BOX, n_cells=100_000_000_000, city="huge")
    message = str(exc.value)
    assert "city 'huge'" in message and "99,999,879,200 grid points" in message
    assert "TiB" in message and "2,000,000" in message and "GOTPR_MAX_CELLS" in message
    with pytest.raises(CityConfigError, match="spacing_m = 0.001 gives 1,167,"):
        grid_points(KITTI_BOX, spacing_m=0.001)
    assert time.monotonic() - started < 30  # allocating the grids would take far longer
    monkeypatch.setenv("GOTPR_MAX_CELLS", "30000000")
    assert check_grid(KITTI_BOX, n_cells=20_000_000).points > 2_000_000
    monkeypatch.setenv("GOTPR_MAX_CELLS", "lots")
    with pytest.raises(CityConfigError, match="GOTPR_MAX_CELLS must be a whole number"):
        check_grid(KITTI_BOX, spacing_m=50)


@pytest.mark.slow
def test_an_oversized_grid_is_one_line_before_and_inside_a_build(env, warehouse, capsys,
                                                                 tmp_path):
    rc, err = run_main(capsys, "build", "huge")  # a bbox: refused before Dagster starts
    assert rc == 2 and "n_cells = 100,000,000,000 gives" in one_line(err)
    assert wh.tables(warehouse) == []
    # No bbox: the extract's bounds are known only inside the scene step.
    done = gotpr("build", "fine", "--select", "warehouse", env=env)
    assert done.returncode == 2
    line = one_line(done.stderr)
    assert "failed in step scene_graphs" in line and "GOTPR_MAX_CELLS" in line
    log = Path(line.rsplit("(Dagster log ", 1)[1].rstrip(")"))
    assert log.parent == tmp_path / "logs" and "CityConfigError" in log.read_text()
    assert not wh.has_table("cells", "fine", warehouse)


def test_a_stop_signal_is_seen_even_when_its_handler_swallows_it():
    """What happens inside Dagster when its handler's exception lands in a GC callback."""
    previous = signal.signal(signal.SIGTERM, lambda signum, frame: None)
    try:
        with cancel.watching():
            cancel.check()  # nothing yet
            os.kill(os.getpid(), signal.SIGTERM)
            with pytest.raises(KeyboardInterrupt, match="SIGTERM"):
                cancel.check()
        cancel.check()  # outside the block nothing is watched
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.mark.slow
def test_sigterm_ends_a_build_within_seconds_in_one_line(env, warehouse, tmp_path):
    # A persistent instance (DAGSTER_HOME): its SQLAlchemy GC callbacks once swallowed the
    # interrupt, so this is the harder case of the two.
    env = env | {"DAGSTER_HOME": str(tmp_path / "dagster_home")}
    (tmp_path / "dagster_home").mkdir()
    proc = subprocess.Popen([*GOTPR, "build", "slow", "--select", "warehouse"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    logs = tmp_path / "logs"
    while time.monotonic() < deadline:  # wait until the 1.9-million-point grid is under way
        text = "".join(p.read_text() for p in logs.glob("build-slow-*.log"))
        if 'Started execution of step "scene_graphs"' in text:
            break
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.2)
    time.sleep(1.0)
    sent = time.monotonic()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    # A safety net, not a speed test: seconds on a quiet machine, more on a loaded one.
    print(f"the build ended {time.monotonic() - sent:.1f} s after SIGTERM")
    assert time.monotonic() - sent < 90
    assert proc.returncode == cli.EXIT_INTERRUPTED
    line = one_line(err)
    # Nothing of an interrupted build is published: the city's first generation never was.
    assert ("build of 'slow' interrupted in step scene_graphs; nothing was published (the city "
            "has no generation yet)") in line
    assert not wh.has_table("osm_features", "slow", warehouse)
    assert not wh.has_table("cells", "slow", warehouse)
    assert wh.leftovers(warehouse, stale_only=False) == []


# --------------------------------------------------------------------------- one-line errors


def test_user_errors_are_one_line_exit_2(env, warehouse, capsys, tmp_path, monkeypatch):
    rc, err = run_main(capsys, "sql", "nope.sql")
    assert rc == 2 and "no such SQL file: nope.sql" in one_line(err)
    rc, err = run_main(capsys, "build", "kitti", "--select", "bogus")
    assert rc == 2 and "--select: unknown group(s) 'bogus'" in one_line(err)
    # Refused before the (unbuilt) city is looked at.
    rc, err = run_main(capsys, "locate", "kitti", "a cafe", "--method", "nope")
    assert rc == 2 and "unknown method 'nope'; choose from" in one_line(err)
    rc, err = run_main(capsys, "locate", "kitti", "a cafe", "--top-k", "0")
    assert rc == 2 and "top-k must be at least 1" in one_line(err)
    rc, err = run_main(capsys, "build", "gone")
    assert rc == 2 and "extract not found" in one_line(err)
    rc, err = run_main(capsys, "describe", "kitti", "3")
    assert rc == 2 and "gotpr build kitti" in one_line(err)

    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(blocker / "wh"))
    rc, err = run_main(capsys, "build", "kitti", "--select", "warehouse")
    assert rc == 2 and "is not writable: Not a directory" in one_line(err)


def test_a_symlink_loop_source_is_one_line(env, warehouse, capsys, tmp_path):
    (tmp_path / "a.osm").symlink_to(tmp_path / "b.osm")
    (tmp_path / "b.osm").symlink_to(tmp_path / "a.osm")
    cities = tmp_path / "loop.toml"
    cities.write_text(f'[cities.loopy]\nsource = "{tmp_path / "a.osm"}"\n'
                      f"bbox = [49.008, 8.419, 49.020, 8.431]\nspacing_m = 50\n")
    rc, err = run_main(capsys, "build", "loopy", "--cities-file", str(cities))
    assert rc == 2
    assert "a symbolic link that leads to no file (a loop or a missing target)" in one_line(err)


def test_cities_flags_a_missing_extract(env, capsys, tmp_path):
    assert cli.main(["cities", "--format", "csv"]) == 0
    captured = capsys.readouterr()
    rows = {line.split(",")[0]: line for line in captured.out.splitlines()[1:]}
    assert ",MISSING," in rows["gone"] and ",ok," in rows["kitti"]
    assert captured.err.strip() == (f"gotpr: warning: city 'gone' ({tmp_path / 'cities.toml'}):"
                                    f" extract not found: {tmp_path / 'nowhere.osm.pbf'}")


def test_a_failed_build_is_one_line_naming_its_log(warehouse, capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("GOTPR_LOGS", str(tmp_path / "logs"))
    rc, err = run_main(capsys, "build", "kitti_empty", "--select", "warehouse")  # conftest city
    line = one_line(err)
    assert rc == 2 and "failed in step osm_features: city 'kitti_empty': no OSM features" in line
    log = Path(line.rsplit("(Dagster log ", 1)[1].rstrip(")"))
    text = log.read_text()
    assert "STEP_FAILURE" in text and "in load_features" in text  # the stack is kept
    assert not wh.has_table("osm_features", "kitti_empty", warehouse)


def test_a_write_into_a_missing_folder_names_the_target_not_the_temp_file(tmp_path):
    from gotpr.store.atomic import atomic_file

    target = tmp_path / "no" / "such" / "map.html"
    with pytest.raises(FileNotFoundError) as caught, atomic_file(target, parents=False) as tmp:
        tmp.write_text("<html>", encoding="utf-8")
    assert caught.value.filename == str(target) and ".tmp-" not in str(caught.value)


def test_a_stop_between_two_steps_is_reported_as_an_interrupt(tmp_path, monkeypatch):
    """A SIGTERM that lands after one step ended and before the next began fails the
    Dagster run but no step: the build still says "interrupted" (exit 130), not
    "failed". The stop is raised where the signal's KeyboardInterrupt would surface
    then: in the first step's success hook, outside both steps."""
    import dagster as dg

    from gotpr.errors import BuildInterrupted
    from pipelines.build import _failure

    monkeypatch.setenv("GOTPR_WAREHOUSE", str(tmp_path / "wh"))

    @dg.success_hook
    def stop(context):
        raise KeyboardInterrupt("SIGTERM")

    @dg.asset
    def first():
        return 1

    @dg.asset
    def second(first):
        return first + 1

    result = dg.materialize([first.with_hooks({stop}), second], raise_on_error=False,
                            instance=dg.DagsterInstance.ephemeral())
    assert not result.success
    assert not [e for e in result.all_events if e.event_type_value == "STEP_FAILURE"]
    error = _failure(result, "kitti", tmp_path / "build.log")
    assert isinstance(error, BuildInterrupted)
    assert str(error) == ("build of 'kitti' interrupted between steps; nothing was published "
                          f"(the city has no generation yet) (Dagster log {tmp_path}/build.log)")


def test_a_refusal_in_the_moment_before_the_holder_writes_its_name_still_names_it(tmp_path):
    import fcntl
    import json
    import threading

    from gotpr.errors import LockedError

    path = tmp_path / "locks" / "build.city=kitti.lock"
    path.parent.mkdir()
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # held, and nothing written yet

    def write_name() -> None:
        time.sleep(0.2)
        os.pwrite(fd, json.dumps({"pid": 4242, "host": "h", "since": time.time()}).encode(), 0)

    writer = threading.Thread(target=write_name)
    writer.start()
    try:
        with pytest.raises(LockedError, match="being built by pid 4242 on h"):
            locks.FileLock(path, "city 'kitti'", doing="built").acquire()
    finally:
        writer.join()
        os.close(fd)
