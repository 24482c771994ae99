"""Read-only SQL over the warehouse through DuckDB views.

Two fences keep ``gotpr sql`` from writing or reaching out. The statement
check admits only queries (SELECT, WITH ... SELECT, and EXPLAIN [ANALYZE] of
one), looking inside EXPLAIN because ``EXPLAIN ANALYZE`` executes its
statement. The connection then runs with external access off except for the
warehouse's Parquet folder, no extension installs or loads, and its
configuration locked, so even a query the check let through can read only
warehouse tables and can open no network connection.
"""

from __future__ import annotations

import re
import shutil
import tempfile
import threading
import time
from pathlib import Path

import duckdb
import pandas as pd

from gotpr import settings
from gotpr.errors import WarehouseError
from gotpr.store import generations, locks, warehouse
from gotpr.store.atomic import atomic_file

_VIEWS_SQL = settings.package_data("sql") / "views.sql"
EXAMPLES_DIR = settings.package_data("sql") / "examples"
VIEWS_FILE = "gotpr.duckdb"

_PIVOT = re.compile(r"\b(?:un)?pivot\b", re.IGNORECASE)

#: Words that may follow EXPLAIN before the statement it explains.
_EXPLAIN_WORDS = {"explain", "analyze", "analyse"}


def _quote_literal(text: str) -> str:
    """``text`` as a SQL string literal (quotes doubled): paths may hold a ``'``."""
    return "'" + str(text).replace("'", "''") + "'"


def _listed(files) -> str:
    # Listed, not globbed: a warehouse path may hold glob characters ([, ?, *).
    return "[" + ", ".join(_quote_literal(Path(f).as_posix()) for f in files) + "]"


def _view_statements(base: Path) -> list[str]:
    """One view per table over each city's current generation, and ``<table>_history``
    views over the superseded snapshots the generations keep (with ``snapshot_id``)."""
    template = _VIEWS_SQL.read_text(encoding="utf-8")
    body = "\n".join(line for line in template.splitlines() if not line.startswith("--"))
    stmts = []
    for table in warehouse.tables(base):
        files = warehouse.partition_files(table, base)
        if files:
            stmts.append(body.format(table=table, files=_listed(files)).strip())
    history: dict[str, list[str]] = {}
    for city in generations.cities(base):
        for snapshot_id, gen in generations.kept(base, city):
            for table in generations.HISTORY_TABLES:
                part = gen / generations.TABLES_DIR / table / generations.PART
                if part.is_file():
                    history.setdefault(table, []).append(
                        f"SELECT *, {_quote_literal(snapshot_id)} AS snapshot_id "
                        f"FROM read_parquet({_listed([part])})")
    for table, selects in sorted(history.items()):
        stmts.append(f"CREATE OR REPLACE VIEW {table}_history AS "
                     + " UNION ALL BY NAME ".join(selects))
    return stmts


def connect(warehouse_root: Path | None = None, database: str = ":memory:"):
    """A DuckDB connection with one view per warehouse table (not sandboxed)."""
    base = warehouse.root(warehouse_root)
    con = duckdb.connect(database)
    try:
        for stmt in _view_statements(base):
            con.execute(stmt)
    except BaseException:
        con.close()
        raise
    return con


def sandboxed(warehouse_root: Path | None = None, *, memory_limit: str | None = None,
              threads: int | None = None):
    """An in-memory connection that can read the warehouse's Parquet files and nothing else,
    within ``memory_limit`` and ``threads`` (defaults: :func:`gotpr.settings.sql_limits`)."""
    base = warehouse.root(warehouse_root)
    _, default_memory, default_threads = settings.sql_limits()
    con = connect(base)
    con.execute(f"SET memory_limit = {_quote_literal(memory_limit or default_memory)}")
    con.execute(f"SET threads = {int(threads or default_threads)}")
    allowed = ", ".join(_quote_literal((base / sub).as_posix().rstrip("/") + "/")
                        for sub in ("parquet", "cities"))
    for setting in (
        "SET temp_directory = ''",  # else DuckDB allows its spill folder too
        f"SET allowed_directories = [{allowed}]",
        "SET enable_external_access = false",
        "SET autoinstall_known_extensions = false",
        "SET autoload_known_extensions = false",
        "SET allow_community_extensions = false",
        "SET lock_configuration = true",
    ):
        con.execute(setting)
    return con


def refresh_views(warehouse_root: Path | None = None) -> Path:
    """Rewrite ``gotpr.duckdb`` in the warehouse so it holds the current views.

    Written under a unique temporary name and renamed into place (under the
    views lock, so the last writer's listing is the newest), so readers see
    the old or the new file, never a part.
    """
    base = warehouse.root(warehouse_root)
    base.mkdir(parents=True, exist_ok=True)
    path = base / VIEWS_FILE
    with locks.FileLock(warehouse.lock_path("views", base), "the views file", wait_s=60), \
            tempfile.TemporaryDirectory(prefix="gotpr-views-") as scratch:
        # Built in a plain folder: DuckDB mangles the WAL name of a database whose path has
        # a '?', and a warehouse path may. Copied beside the target, then renamed over it.
        fresh = Path(scratch) / VIEWS_FILE
        connect(base, str(fresh)).close()
        with atomic_file(path) as tmp:
            shutil.copyfile(fresh, tmp)
    return path


def _kind(stmt) -> str:
    return str(stmt.type).rsplit(".", 1)[-1]


def _explained(text: str) -> str:
    """The statement an ``EXPLAIN [ANALYZE] [(options)]`` statement explains."""
    tokens = [(pos, kind) for pos, kind in duckdb.tokenize(text)
              if kind != duckdb.token_type.comment]
    i = 0
    while i < len(tokens) and text[tokens[i][0]:].split(None, 1)[0].lower() in _EXPLAIN_WORDS:
        i += 1
    if i + 1 < len(tokens) and text[tokens[i][0]] == "(" and not _starts_query(
            text[tokens[i + 1][0]:]):  # EXPLAIN (FORMAT json) ..., not EXPLAIN (SELECT 1)
        depth = 0
        while i < len(tokens):
            ch = text[tokens[i][0]]
            depth += ch == "("
            depth -= ch == ")"
            i += 1
            if depth == 0:
                break
    return text[tokens[i][0]:] if i < len(tokens) else ""


def _starts_query(text: str) -> bool:
    return text[:1] == "(" or text.split(None, 1)[0].lower().rstrip("(") in {
        "select", "with", "from", "values", "table", "summarize", "describe", "show"}


def _refuse(kind: str, explained: bool = False) -> WarehouseError:
    article = "an" if kind[:1] in "AEIOU" else "a"
    what = f"an EXPLAIN of {article} {kind}" if explained else f"{article} {kind}"
    return WarehouseError(f"only read-only SELECT queries are allowed, got {what} statement")


def _check_read_only(query: str) -> None:
    """Refuse anything but queries: SELECT, WITH ... SELECT, or EXPLAIN [ANALYZE] of one.

    Raises
    ------
    WarehouseError
        Naming the refused statement type, or the parse error.
    """
    try:
        statements = duckdb.extract_statements(query)
    except duckdb.Error as exc:
        raise WarehouseError(f"cannot parse query: {_first_line(exc)}") from exc
    if not statements:
        raise WarehouseError("empty query")
    for stmt in statements:
        kind = _kind(stmt)
        if kind == "SELECT" or (kind == "MULTI" and _PIVOT.search(query)):
            # DuckDB expands a PIVOT without an IN list into statements of its own (the
            # distinct values first): a query all the same.
            continue
        if kind != "EXPLAIN":
            raise _refuse(kind)
        try:
            inner = duckdb.extract_statements(_explained(stmt.query))
        except duckdb.Error:  # what we cut out does not parse alone: refuse, never guess
            raise _refuse("unrecognised", explained=True) from None
        if len(inner) != 1 or _kind(inner[0]) != "SELECT":
            if not inner:
                raise WarehouseError("EXPLAIN of nothing: give it a SELECT query")
            raise _refuse(_kind(inner[0]), explained=True)
    if len(statements) > 1:  # only the last result would be printed
        raise WarehouseError(f"one statement at a time: got {len(statements)} (run each "
                             "on its own)")


def _first_line(exc: BaseException) -> str:
    """DuckDB's message without the echoed query and caret lines that follow it."""
    text = str(exc).split("\n\nLINE ", 1)[0]
    return " ".join(line.strip() for line in text.splitlines() if line.strip())


def _interrupt(con, done: threading.Event, wait_s: float = 5.0) -> None:
    """Interrupt ``con`` until its query ends: an interrupt that arrives before DuckDB
    starts executing is forgotten when it does, so it is sent again until it holds."""
    deadline = time.monotonic() + wait_s
    while not done.is_set() and time.monotonic() < deadline:
        con.interrupt()
        done.wait(0.05)


def query(sql: str, warehouse_root: Path | None = None, *,
          timeout_s: float | None = None) -> pd.DataFrame:
    """Run a read-only query against the warehouse views, within the SQL limits.

    The query runs in a worker thread while this one waits, so a signal (SIGINT,
    SIGTERM) or the time limit interrupts DuckDB at once instead of waiting for the
    query to end.

    Raises
    ------
    WarehouseError
        When the statement is refused, reads outside the warehouse, names an
        unknown table, runs past ``timeout_s`` (default ``$GOTPR_SQL_TIMEOUT_S``) or
        the memory limit, or fails in DuckDB.
    KeyboardInterrupt
        A stop signal arrived; the query was interrupted.
    """
    _check_read_only(sql)
    timeout = settings.sql_limits()[0] if timeout_s is None else timeout_s
    con = sandboxed(warehouse_root)
    outcome: dict = {}
    done = threading.Event()

    def run() -> None:
        try:
            outcome["frame"] = con.sql(sql).df()
        except BaseException as exc:  # noqa: BLE001  handed to the waiting thread
            outcome["error"] = exc
        finally:
            done.set()

    # An Event, not Thread.join: a signal arriving inside join can leave the thread
    # looking finished while DuckDB still runs.
    deadline = time.monotonic() + timeout
    try:
        threading.Thread(target=run, name="gotpr-sql", daemon=True).start()
        while not done.wait(min(0.05, max(0.001, deadline - time.monotonic()))):
            if time.monotonic() >= deadline:
                _interrupt(con, done)
                raise WarehouseError(
                    f"query stopped at its time limit of {timeout:g} s (GOTPR_SQL_TIMEOUT_S)")
    except KeyboardInterrupt:
        _interrupt(con, done)
        raise
    finally:
        if done.is_set():
            con.close()
    exc = outcome.get("error")
    if exc is None:
        return outcome["frame"]
    if isinstance(exc, duckdb.CatalogException):
        built = ", ".join(warehouse.tables(warehouse_root)) or "none"
        raise WarehouseError(f"{_first_line(exc)} (tables built so far: {built})") from exc
    if isinstance(exc, duckdb.PermissionException):
        raise WarehouseError(
            f"refused: queries may read only the warehouse tables ({_first_line(exc)})") from exc
    if isinstance(exc, duckdb.OutOfMemoryException):
        what = _first_line(exc).split(" Database is launched", 1)[0]
        raise WarehouseError(f"query stopped at its memory limit ({what}; raise "
                             f"GOTPR_SQL_MEMORY to allow more)") from exc
    if isinstance(exc, duckdb.Error):
        raise WarehouseError(_first_line(exc)) from exc
    raise exc
