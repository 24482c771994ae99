"""Read-only SQL over the warehouse through DuckDB views."""

from __future__ import annotations

from pathlib import Path

import duckdb
import pandas as pd

from gotpr import settings, warehouse
from gotpr.errors import WarehouseError

VIEWS_SQL = settings.REPO_ROOT / "sql" / "views.sql"
EXAMPLES_DIR = settings.REPO_ROOT / "sql" / "examples"


def _view_statements(parquet: Path) -> list[str]:
    template = VIEWS_SQL.read_text(encoding="utf-8")
    body = "\n".join(line for line in template.splitlines() if not line.startswith("--"))
    stmts = []
    for table in warehouse.tables(parquet.parent):
        if any((parquet / table).glob("city=*/*.parquet")):
            stmts.append(body.format(table=table, parquet=parquet.as_posix()).strip())
    return stmts


def connect(warehouse_root: Path | None = None, database: str = ":memory:"):
    """A DuckDB connection with one view per warehouse table."""
    base = warehouse.root(warehouse_root)
    con = duckdb.connect(database)
    for stmt in _view_statements(base / "parquet"):
        con.execute(stmt)
    return con


def refresh_views(warehouse_root: Path | None = None) -> Path:
    """Rewrite ``gotpr.duckdb`` in the warehouse so it holds the current views."""
    base = warehouse.root(warehouse_root)
    base.mkdir(parents=True, exist_ok=True)
    path = base / "gotpr.duckdb"
    tmp = base / "gotpr.duckdb.tmp"
    tmp.unlink(missing_ok=True)
    con = connect(base, str(tmp))
    con.close()
    tmp.replace(path)
    return path


def check_read_only(query: str) -> None:
    """Refuse anything but SELECT-like statements (and empty input)."""
    try:
        statements = duckdb.extract_statements(query)
    except duckdb.Error as exc:
        raise WarehouseError(f"cannot parse query: {exc}") from exc
    if not statements:
        raise WarehouseError("empty query")
    allowed = {duckdb.StatementType.SELECT, duckdb.StatementType.EXPLAIN}
    for stmt in statements:
        if stmt.type not in allowed:
            name = str(stmt.type).rsplit(".", 1)[-1]
            raise WarehouseError(
                f"only read-only SELECT queries are allowed, got a {name} statement"
            )


def query(sql: str, warehouse_root: Path | None = None) -> pd.DataFrame:
    """Run a read-only query against the warehouse views."""
    check_read_only(sql)
    con = connect(warehouse_root)
    # Once the views exist nothing else may change the session (no ATTACH, no COPY).
    con.execute("SET lock_configuration = true")
    try:
        return con.sql(sql).df()
    except duckdb.CatalogException as exc:
        built = ", ".join(warehouse.tables(warehouse_root)) or "none"
        raise WarehouseError(f"{exc} (tables built so far: {built})") from exc
    except duckdb.Error as exc:
        raise WarehouseError(str(exc)) from exc
    finally:
        con.close()
