"""The ``gotpr`` command line: cities, build, sql, describe, parse, locate, serve, doctor.

Every error a user can cause ends as one line, ``gotpr: error: ...``, and exit
code 2; an interrupted command (SIGINT or SIGTERM) as one line and exit code 130.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys

from gotpr.errors import BuildInterrupted, GotprError
from pipelines._clipipeline import cmd_build, cmd_cities, cmd_evaluate, cmd_train
from pipelines._cliprint import EXIT_ERROR, EXIT_INTERRUPTED, NO_VALUE, one_line
from pipelines._cliquery import cmd_locate, cmd_parse, cmd_serve
from pipelines._cliwarehouse import cmd_describe, cmd_doctor, cmd_sql

# The commands live in private modules by group, below this one (the parser and main):
# _clipipeline (cities, build, evaluate, train), _cliwarehouse (sql, describe, doctor),
# _cliquery (parse, locate, serve); what they share is _cliprint.
__all__ = ["EXIT_ERROR", "EXIT_INTERRUPTED", "NO_VALUE", "build_parser", "cmd_build",
           "cmd_cities", "cmd_describe", "cmd_doctor", "cmd_evaluate", "cmd_locate",
           "cmd_parse", "cmd_serve", "cmd_sql", "cmd_train", "main"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gotpr", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    def city_opts(p):
        p.add_argument("--cities-file", default=None, help="TOML file adding or overriding cities")

    p = sub.add_parser("cities", help="list configured cities and their sources")
    city_opts(p)
    p.add_argument("--format", choices=["table", "csv", "json"], default="table")
    p.set_defaults(func=cmd_cities)

    p = sub.add_parser("build", help="materialize a city's assets through Dagster")
    p.add_argument("city")
    city_opts(p)
    p.add_argument("--select", default="all",
                   help="asset groups: all, warehouse, text, retrieval or evaluation "
                        "(comma separated)")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("evaluate", help="recall and timings of a built city (quick or --full)")
    p.add_argument("city")
    city_opts(p)
    p.add_argument("--full", action="store_true",
                   help="every query, every method (GED on a sample); default: the quick "
                        "sample of 100 queries per tier")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--human", default=None, metavar="FILE",
                   help="score a hand-written set instead (JSON lines: id, lat, lon, text, "
                        "has_names; optional flaw, region, style): errors of the top answer, "
                        "confidence calibration")
    p.add_argument("--json", action="store_true", help="with --human: JSON lines")
    p.add_argument("--ask", type=int, default=None, metavar="N",
                   help="with --human: a simulated caller answers up to N questions; success "
                        "after 0..N answers (truthful and 10 %% wrong)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("train", help="retrain the embedder on the training cities' tables "
                                     "(role train or both; build them first)")
    p.add_argument("--out", default=None,
                   help="also copy the checkpoint and its card here (e.g. "
                        "models/gotpr-embedder.pt to replace the committed default)")
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--per-cell", type=int, default=1,
                   help="descriptions per cell and tier")
    p.add_argument("--max-cells", type=int, default=2000,
                   help="train/val cells sampled per training city")
    p.add_argument("--regions", default=None,
                   help="comma-separated training cities to use (default: every city of "
                        "role train or both)")
    p.add_argument("--seed", type=int, default=0)
    city_opts(p)
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("sql", help="read-only SQL over the warehouse tables")
    p.add_argument("query", help="a SELECT statement, or a .sql file (sql/examples/ names work)")
    p.add_argument("--format", choices=["table", "csv", "json"], default="table")
    p.set_defaults(func=cmd_sql)

    p = sub.add_parser("describe", help="print a cell's generated descriptions")
    p.add_argument("city")
    p.add_argument("cell_id", type=int)
    p.set_defaults(func=cmd_describe)

    p = sub.add_parser("parse", help="print the text scene graph of a description")
    p.add_argument("text")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_parse)

    p = sub.add_parser("locate", help="where is this description? ranked cells")
    p.add_argument("city")
    p.add_argument("text")
    city_opts(p)
    p.add_argument("--top-k", type=int, default=5)
    p.add_argument("--method", default="hybrid",
                   help="hybrid (default), candidates, rerank (candidates + re-rank), "
                        "rerank_all, match, ged, bm25")
    p.add_argument("--json", action="store_true")
    p.add_argument("--map", default=None,
                   help="write an offline HTML map of the answers (inline SVG of the city's "
                        "streets, buildings, water and green; no tiles, no script)")
    p.add_argument("--answer", action="append", default=None, metavar="ID=yes|no|dontknow",
                   help="answer a question this description was asked (repeatable, or "
                        "ID=yes,ID=no); the answers re-rank the places")
    p.set_defaults(func=cmd_locate)

    p = sub.add_parser("serve", help="answer descriptions over HTTP (cities loaded once)")
    p.add_argument("--city", action="append", required=True,
                   help="a built city to load (repeat for several)")
    city_opts(p)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--log-level", default="warning",
                   choices=["critical", "error", "warning", "info", "debug"])
    p.add_argument("--allow-heavy", action="store_true",
                   help="also serve ged and rerank_all (seconds a request)")
    p.add_argument("--request-budget", type=float, default=10.0, metavar="SECONDS",
                   help="time a request may take, queueing included (default 10)")
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("doctor", help="list (or --fix: remove) leftovers of killed writes")
    p.add_argument("--fix", action="store_true", help="remove the stale leftovers")
    p.set_defaults(func=cmd_doctor)
    return parser


def _os_error(exc: OSError) -> str:
    where = f": {exc.filename}" if exc.filename else ""
    return f"{exc.strerror or one_line(exc)}{where}"


def _sigterm(signum, frame):
    raise KeyboardInterrupt("SIGTERM")


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    args = build_parser().parse_args(argv)
    # SIGTERM as SIGINT (Dagster does the same inside a run), so either ends in one line.
    if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _sigterm)
    try:
        return args.func(args)
    except GotprError as exc:  # BuildInterrupted included: it says what was kept
        print(f"gotpr: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_INTERRUPTED if isinstance(exc, BuildInterrupted) else EXIT_ERROR
    except OSError as exc:  # missing file, unwritable folder, disk full
        print(f"gotpr: error: {_os_error(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("gotpr: error: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
