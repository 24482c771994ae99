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
    got = sql.query("SELECT city, cell_id FROM cells", root)
    assert got.to_dict("records") == [{"city": "q", "cell_id": 0}]
    con = duckdb.connect(str(root / sql.VIEWS_FILE), read_only=True)
    try:
        assert con.sql("SELECT count(*) FROM cells").fetchall()[0][0] == 1
    finally:
        con.close()
