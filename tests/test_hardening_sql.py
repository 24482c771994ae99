"""Issue 8: ``gotpr sql`` can neither write the warehouse nor reach outside it.

Every refused statement is run against a real warehouse (the KITTI patch built
through Dagster) and the warehouse's files are hashed before and after: a
refusal counts only when nothing changed on disk.
"""

from __future__ import annotations

import hashlib
import socket
import threading
from pathlib import Path

import duckdb
import pandas as pd
import pytest

from gotpr.errors import WarehouseError
from gotpr.store import sql, warehouse
from pipelines import cli


def tree_hash(root: Path) -> dict[str, str]:
    """Every file under ``root`` (hidden ones too) by relative path -> sha256."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def built(kitti_built):
    """The session's KITTI warehouse (tests/conftest.py): every refusal must leave it as is."""
    return kitti_built.root


@pytest.fixture()
def listener():
    """A real loopback TCP server that records whether anyone connected."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.settimeout(0.5)
    seen = []

    def accept():
        try:
            conn, _ = server.accept()
            seen.append(conn)
            conn.close()
        except OSError:
            pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    yield server.getsockname()[1], seen
    thread.join(2)
    server.close()


def refused(root: Path, statement: str, match: str) -> None:
    before = tree_hash(root)
    with pytest.raises(WarehouseError, match=match):
        sql.query(statement, root)
    assert tree_hash(root) == before


WRITES = "only read-only SELECT queries are allowed"
OUTSIDE = "may read only the warehouse tables"


def test_explain_analyze_copy_over_a_partition_is_refused(built):
    target = warehouse.partition_file("cells", "kitti", built)
    cells_before = warehouse.read_table("cells", "kitti", built)
    refused(built, f"EXPLAIN ANALYZE COPY (SELECT 'x' AS city) TO '{target}' (FORMAT parquet)",
            "EXPLAIN of a COPY")
    pd.testing.assert_frame_equal(warehouse.read_table("cells", "kitti", built), cells_before)


@pytest.mark.parametrize("statement, kind", [
    ("EXPLAIN ANALYZE CREATE TABLE t AS SELECT 1", "EXPLAIN of a CREATE"),
    ("EXPLAIN ANALYZE INSTALL httpfs", "EXPLAIN of a LOAD"),
    ("EXPLAIN (FORMAT json) COPY cells TO 'x.csv'", "EXPLAIN of a COPY"),
    ("explain /* hidden */ analyze delete from cells", "EXPLAIN of a DELETE"),
    ("EXPLAIN ANALYZE UPDATE cells SET lat = 0", "EXPLAIN of an UPDATE"),
    ("EXPLAIN ANALYZE INSERT INTO cells SELECT * FROM cells", "EXPLAIN of an INSERT"),
    ("SELECT 1; EXPLAIN ANALYZE COPY cells TO 'y.csv'", "EXPLAIN of a COPY"),
    ("/* first */ EXPLAIN (ANALYZE, FORMAT json) DELETE FROM cells", "EXPLAIN of a DELETE"),
])
def test_explain_of_a_write_is_refused(built, statement, kind):
    refused(built, statement, kind)


@pytest.mark.parametrize("statement", [
    "DELETE FROM cells", "DROP VIEW cells", "CREATE TABLE x AS SELECT 1",
    "COPY cells TO '/tmp/x.csv'", "INSERT INTO cells VALUES (1)", "ATTACH 'x.db'",
    "SELECT 1; DELETE FROM cells", "INSTALL httpfs", "LOAD httpfs",
    "SET enable_external_access = true", "PRAGMA version", "CALL pragma_version()",
    "UPDATE cells SET lat = 0", "CHECKPOINT",
])
def test_statements_that_are_not_queries_are_refused(built, statement):
    refused(built, statement, WRITES)


@pytest.mark.parametrize("statement", [
    "SELECT * FROM read_text('/etc/passwd')",
    "SELECT * FROM read_csv('/etc/passwd')",
    "SELECT * FROM read_blob('/etc/passwd')",
    "SELECT * FROM glob('/root/*')",
    "SELECT * FROM read_parquet('{outside}')",
    "SELECT * FROM read_text('{wh}/gotpr.duckdb')",
    "SELECT * FROM read_text('{wh}/parquet/../gotpr.duckdb')",
])
def test_files_outside_the_warehouse_tables_cannot_be_read(built, tmp_path, statement):
    outside = tmp_path / "secret.parquet"
    duckdb.sql(f"COPY (SELECT 42 AS secret) TO '{outside}' (FORMAT parquet)")
    refused(built, statement.format(outside=outside, wh=built), OUTSIDE)


def test_no_network_connection_is_opened(built, listener):
    port, seen = listener
    refused(built, f"SELECT * FROM 'http://127.0.0.1:{port}/x.csv'", OUTSIDE)
    refused(built, f"SELECT * FROM read_parquet('http://127.0.0.1:{port}/x.parquet')", OUTSIDE)
    assert seen == []


def test_query_table_function_cannot_smuggle_a_write(built):
    refused(built, "SELECT * FROM query('COPY cells TO ''/tmp/z.csv''')", "SELECT statement")


def test_the_connection_itself_is_fenced(built, tmp_path):
    """Even past the statement check, the sandboxed connection cannot write or unlock."""
    con = sql.sandboxed(built)
    try:
        with pytest.raises(duckdb.PermissionException):
            con.execute(f"COPY (SELECT 1) TO '{tmp_path / 'x.csv'}'")
        with pytest.raises(duckdb.Error, match="locked"):
            con.execute("SET enable_external_access = true")
        with pytest.raises(duckdb.Error, match="locked"):
            con.execute("SET allowed_directories = ['/']")
        with pytest.raises(duckdb.Error):
            con.execute("LOAD httpfs")
    finally:
        con.close()
    assert not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("statement", [
    "SELECT count(*) AS n FROM cells",
    "WITH c AS (SELECT * FROM cells) SELECT count(*) AS n FROM c",
    "EXPLAIN SELECT * FROM cells",
    "EXPLAIN ANALYZE SELECT count(*) FROM scene_edges",
    "FROM cells LIMIT 3",
    "explain analyze (SELECT 1)",
    "EXPLAIN (FORMAT json) SELECT count(*) FROM cells",
])
def test_queries_still_run_and_change_nothing(built, statement):
    before = tree_hash(built)
    assert len(sql.query(statement, built)) > 0
    assert tree_hash(built) == before


def test_cli_refusal_is_one_line_exit_2(built, monkeypatch, capsys):
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(built))
    before = tree_hash(built)
    assert cli.main(["sql", "EXPLAIN ANALYZE COPY cells TO 'c.csv'"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("gotpr: error: only read-only SELECT")
    assert cli.main(["sql", "SELECT * FROM read_text('/etc/passwd')"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "may read only the warehouse tables" in err
    assert tree_hash(built) == before


def test_views_file_is_written_with_the_partitions(built):
    """docs/operations.md: the warehouse holds gotpr.duckdb, with a view per built table."""
    con = duckdb.connect(str(built / sql.VIEWS_FILE), read_only=True)
    try:
        n = con.sql("SELECT count(*) FROM cells").fetchall()[0][0]
    finally:
        con.close()
    assert n == len(warehouse.read_table("cells", "kitti", built))


def test_a_quote_and_glob_characters_in_the_warehouse_path(tmp_path):
    root = tmp_path / "it's [odd] wh?"
    frame = pd.DataFrame({"city": ["q"], "cell_id": [0], "lat": [1.0], "lon": [2.0],
                          "n_nodes": [6], "split": ["train"]})
    warehouse.write_table("cells", "q", frame, root)
    sql.refresh_views(root)  # a build refreshes them once; write_table only writes
    got = sql.query("SELECT city, cell_id FROM cells", root)
    assert got.to_dict("records") == [{"city": "q", "cell_id": 0}]
    con = duckdb.connect(str(root / sql.VIEWS_FILE), read_only=True)
    try:
        assert con.sql("SELECT count(*) FROM cells").fetchall()[0][0] == 1
    finally:
        con.close()


# --------------------------------------------------------------------------- issue 20: limits

SQL_ENV_KEYS = ("GOTPR_SQL_TIMEOUT_S", "GOTPR_SQL_MEMORY", "GOTPR_SQL_THREADS")
ENDLESS = "SELECT count(*) FROM range(1000000000000)"


def _gotpr_sql(built: Path, query: str, **env_extra):
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k not in SQL_ENV_KEYS}
    env |= {"GOTPR_WAREHOUSE": str(built),
            "PYTHONPATH": str(Path(cli.__file__).parent.parent), **env_extra}
    return subprocess.Popen([sys.executable, "-m", "pipelines.cli", "sql", query], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_default_stop_signals)


def _default_stop_signals() -> None:
    """The child starts as a shell would start it: SIGINT and SIGTERM at their defaults
    and unblocked, whatever an earlier test of this process left in its own signal state
    (a child inherits ignored dispositions and the signal mask)."""
    import signal

    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_DFL)


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_an_endless_query_stops_at_a_signal_in_one_line_exit_130(built, signum):
    import signal
    import time

    proc = _gotpr_sql(built, ENDLESS, GOTPR_SQL_TIMEOUT_S="600")
    time.sleep(8)  # past start-up (the signal may also come before DuckDB starts)
    assert proc.poll() is None, proc.communicate()
    sent = time.monotonic()
    proc.send_signal(getattr(signal, signum))
    _, err = proc.communicate(timeout=60)
    print(f"{signum}: exited {time.monotonic() - sent:.2f} s after the signal")
    assert proc.returncode == cli.EXIT_INTERRUPTED
    assert err.strip() == "gotpr: error: interrupted"


def test_the_time_and_memory_limits_end_a_query_in_one_line(built):
    timed = _gotpr_sql(built, ENDLESS, GOTPR_SQL_TIMEOUT_S="2")
    _, err = timed.communicate(timeout=120)
    assert timed.returncode == 2
    assert err.strip() == "gotpr: error: query stopped at its time limit of 2 s " \
                          "(GOTPR_SQL_TIMEOUT_S)"
    big = _gotpr_sql(built, "SELECT list(range) FROM range(100000000)", GOTPR_SQL_MEMORY="50MB")
    _, err = big.communicate(timeout=120)
    assert big.returncode == 2 and err.count("\n") == 1
    assert "query stopped at its memory limit" in err and "GOTPR_SQL_MEMORY" in err
    bad = _gotpr_sql(built, "SELECT 1", GOTPR_SQL_MEMORY="lots")
    _, err = bad.communicate(timeout=120)
    assert bad.returncode == 2 and "GOTPR_SQL_MEMORY must be a size" in err


def test_the_defaults_suit_a_shared_machine(built):
    con = sql.sandboxed(built)
    try:
        limit = con.execute("SELECT current_setting('memory_limit')").fetchone()[0]
        threads = con.execute("SELECT current_setting('threads')").fetchone()[0]
    finally:
        con.close()
    assert limit.replace(" ", "") in ("953.6MiB", "1.0GiB", "1GB", "1000.0MB") and threads == 2


def test_data_is_printed_as_text_not_markup(built, capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(built))
    assert cli.main(["sql", "SELECT '[/x]' AS a, '[b]x[/b]' AS b, '[red]r' AS c"]) == 0
    out = capsys.readouterr().out
    assert "[/x]" in out and "[b]x[/b]" in out and "[red]r" in out
    cities = tmp_path / "cities.toml"
    cities.write_text('[cities.markup]\nsource = "[b]x[/b]/k.osm.bz2"\nspacing_m = 50\n',
                      encoding="utf-8")
    assert cli.main(["cities", "--cities-file", str(cities)]) == 0
    assert "[b]x[/b]/k.osm.bz2" in capsys.readouterr().out


def test_a_city_name_cannot_reach_outside_the_warehouse(built, capsys, monkeypatch):
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(built))
    assert cli.main(["describe", "kitti/../../evil", "3"]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("gotpr: error: not a city name: 'kitti/../../evil' (letters, "
                           "digits, '_', '-', '.')")


def test_pivot_in_a_subquery_runs_and_two_statements_are_refused(built):
    frame = sql.query("SELECT * FROM (PIVOT (SELECT split, 1 AS n FROM cells) ON split "
                      "USING sum(n))", built)
    assert len(frame) == 1 and {"train", "test"} & set(frame.columns)
    with pytest.raises(WarehouseError, match=r"one statement at a time: got 2"):
        sql.query("SELECT 1; SELECT 2", built)


def test_a_truncated_table_is_one_line_naming_the_rebuild(tmp_path):
    import pandas as pd

    warehouse.write_table("cells", "k", pd.DataFrame({"city": ["k"], "cell_id": [0],
                                                      "lat": [1.0], "lon": [2.0],
                                                      "n_nodes": [6], "split": ["train"]}),
                          tmp_path)
    part = warehouse.partition_dir("cells", "k", tmp_path) / "part-0.parquet"
    part.write_bytes(part.read_bytes()[:40])
    with pytest.raises(WarehouseError, match=r"table 'cells' of city 'k' is unreadable at .*"
                                             r"rebuild it \(gotpr build k\)"):
        warehouse.read_table("cells", "k", tmp_path)
