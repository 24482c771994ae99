"""The ``gotpr`` command line: cities, build, sql, describe, parse, locate, serve, doctor.

Every error a user can cause ends as one line, ``gotpr: error: ...``, and exit
code 2; an interrupted command (SIGINT or SIGTERM) as one line and exit code 130.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

from gotpr.errors import BuildInterrupted, GotprError

#: Exit codes: a user error; interrupted (by SIGINT or SIGTERM: inside a run Dagster
#: handles both alike, so which one it was is not known there).
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


def _print_frame(frame, fmt: str = "table") -> None:
    if fmt == "csv":
        frame.to_csv(sys.stdout, index=False)
    elif fmt == "json":
        print(frame.to_json(orient="records", force_ascii=False))
    else:
        from rich.console import Console
        from rich.table import Table

        table = Table(show_lines=False)
        for col in frame.columns:
            table.add_column(str(col))
        for row in frame.itertuples(index=False):
            table.add_row(*("" if v is None else f"{v:.6g}" if isinstance(v, float) else str(v)
                            for v in row))
        Console(width=200).print(table)


def cmd_cities(args) -> int:
    import pandas as pd

    from gotpr.cities import load_cities

    rows, missing = [], []
    for c in load_cities(args.cities_file).values():
        grid = f"{c.spacing_m:g} m" if c.spacing_m else f"{c.n_cells} cells"
        status = "live" if c.is_live else "ok" if Path(c.source).exists() else "MISSING"
        if status == "MISSING":
            missing.append(c)
        rows.append({"city": c.name, "source": c.source, "status": status,
                     "bbox": "" if c.bbox is None else ", ".join(f"{v:g}" for v in c.bbox),
                     "grid": grid, "radius_m": c.radius_m, "min_nodes": c.min_nodes,
                     "edge_m": c.edge_m})
    _print_frame(pd.DataFrame(rows), args.format)
    for c in missing:
        print(f"gotpr: warning: city {c.name!r} ({c.origin}): extract not found: {c.source}",
              file=sys.stderr)
    return 0


def cmd_build(args) -> int:
    from pipelines.groups import parse_select

    parse_select(args.select)  # before Dagster is imported: a typo is refused at once
    from pipelines.build import build_city

    build_city(args.city, cities_file=args.cities_file, select=args.select)
    return 0


def cmd_evaluate(args) -> int:
    if args.human:
        return _evaluate_human(args)
    if args.json:
        raise GotprError("--json goes with --human FILE (the evaluation of generated "
                         "queries prints its tables)")
    from pipelines.jobs import run_evaluation

    run_evaluation(args.city, mode="full" if args.full else "quick",
                   cities_file=args.cities_file, progress=not args.no_progress)
    return 0


def _evaluate_human(args) -> int:
    from gotpr.evaluate.positions import as_mapping, evaluate_set

    if args.full:
        raise GotprError("--full evaluates the generated queries; leave it out with --human")
    from gotpr.threads import single_thread_inference

    single_thread_inference()  # answers as `gotpr locate` does
    table, per_query = evaluate_set(args.city, Path(args.human), cities_file=args.cities_file)
    if args.json:
        for row in table.to_dict(orient="records"):
            print(json.dumps({"city": args.city, **as_mapping(row)}, ensure_ascii=False))
        return 0
    print(f"{args.city}: {len(per_query)} hand-written descriptions from {args.human}; top "
          f"answer of hybrid (refined position) and, as cell_*, the cell centres before")
    table = table.drop(columns=["split"]).round(3)
    before = [c for c in table.columns if c.startswith("cell_")]
    _print_frame(table.drop(columns=before))
    print("before (cell centres of the plain ranking):")
    _print_frame(table[["names", *before]])
    if per_query["confidence"].isna().any():
        print("note: no confidence calibrator (models/confidence.json): ece, acc_80 and "
              "cov_80 are empty")
    return 0


def cmd_doctor(args) -> int:
    from gotpr.store import warehouse

    stale = warehouse.leftovers(stale_only=True)
    for path in stale:
        if args.fix:
            warehouse.remove_path(path)
        print(f"{'removed' if args.fix else 'stale'}: {path}")
    if not stale:
        print(f"warehouse {warehouse.root()}: no leftovers of killed writes")
    return 1 if stale and not args.fix else 0


def cmd_sql(args) -> int:
    from gotpr.store.sql import EXAMPLES_DIR, query

    text = args.query
    if text.endswith(".sql") and not text.lstrip().lower().startswith(("select", "with")):
        path = Path(text)
        if not path.exists():
            path = EXAMPLES_DIR / text
        if not path.is_file():
            raise GotprError(f"no such SQL file: {text} (looked in the current folder and "
                             f"{EXAMPLES_DIR})")
        text = path.read_text(encoding="utf-8")
    _print_frame(query(text), args.format)
    return 0


def cmd_describe(args) -> int:
    from gotpr.store import warehouse

    frame = warehouse.read_table("descriptions", args.city)
    rows = frame[frame["cell_id"] == args.cell_id]
    if rows.empty:
        raise GotprError(f"city {args.city!r} has no descriptions for cell {args.cell_id}")
    for r in rows.itertuples():
        print(f"[{r.tier} {r.query_id}] ({r.lat:.6f}, {r.lon:.6f})\n  {r.text}\n")
    return 0


def cmd_parse(args) -> int:
    from gotpr.text.parse import parse_description

    result = parse_description(args.text)
    g = result.graph
    out = {**g.to_json(), "reason": result.reason}
    if args.json:
        print(json.dumps(out, ensure_ascii=False))
    else:
        for n in out["nodes"]:
            print(f"node {n['id']}: {n['label']}" + (" (observer)" if n["observer"] else ""))
        for s, d, r in g.edges:
            words = "near" if r == "near" else f"{r} of"
            print(f"edge: {g.labels[s]} is {words} {g.labels[d]}")
        if result.reason:
            print(f"note: {result.reason}")
    return 0


#: Answers whose "why here" lines ``gotpr locate`` prints (``--json`` carries every one).
_WHY_SHOWN = 3


def cmd_locate(args) -> int:
    import time

    from gotpr.retrieval.locate import Locator, check_request
    from gotpr.threads import single_thread_inference

    # Before the city and the models load (seconds): a typo is refused at once.
    check_request(args.method, args.top_k)
    single_thread_inference()  # one query: threads would only add hand-offs
    started = time.perf_counter()
    locator = Locator.open(args.city, cities_file=args.cities_file)
    load_s = time.perf_counter() - started
    answer = locator.locate(args.text, top_k=args.top_k, method=args.method)
    if args.map:
        from gotpr.retrieval.locate import write_map

        write_map(answer, Path(args.map))
    if args.json:
        print(json.dumps(answer.to_json(), ensure_ascii=False))
        return 0
    import pandas as pd

    from gotpr.position.explain import why_lines

    shown = ["rank", "lat", "lon", "radius_m", "prob", "confidence", "cell_id", "score"]
    rows = [{k: getattr(r, k) for k in shown} for r in answer.results]
    for row in rows:  # degrees to the decimetre, not six significant digits (10 m)
        row["lat"], row["lon"] = f"{row['lat']:.6f}", f"{row['lon']:.6f}"
    _print_frame(pd.DataFrame(rows))
    for r in answer.results[:_WHY_SHOWN]:
        lines = why_lines(r.matches)
        if lines:
            print(f"why #{r.rank}: " + "\n        ".join(lines))
    print("timings (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in answer.timings_ms.items())
          + f" (loading the city and models once: {load_s:.1f} s)")
    for note in answer.notes:
        print(f"note: {note}")
    return 0


def cmd_serve(args) -> int:
    from gotpr.serve import load_cities, serve

    locators = load_cities(args.city, cities_file=args.cities_file)
    print(f"gotpr: serving {', '.join(locators)} on http://{args.host}:{args.port}/",
          file=sys.stderr, flush=True)
    try:
        serve(locators, host=args.host, port=args.port, log_level=args.log_level)
    except KeyboardInterrupt:  # SIGINT/SIGTERM after uvicorn's graceful shutdown
        pass
    return 0


def cmd_train(args) -> int:
    from pipelines.build import train_model

    path = train_model(cities_file=args.cities_file, epochs=args.epochs, per_cell=args.per_cell,
                       max_cells=args.max_cells, seed=args.seed,
                       regions=[r for r in (args.regions or "").split(",") if r],
                       out=Path(args.out) if args.out else None)
    print(f"wrote {path} and its model card" + (f"; copied to {args.out}" if args.out else ""))
    return 0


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
                        "has_names; optional flaw, region): errors of the top answer, "
                        "confidence calibration")
    p.add_argument("--json", action="store_true", help="with --human: JSON lines")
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
    p.add_argument("--map", default=None, help="write an HTML map of the top-k cells")
    p.set_defaults(func=cmd_locate)

    p = sub.add_parser("serve", help="answer descriptions over HTTP (cities loaded once)")
    p.add_argument("--city", action="append", required=True,
                   help="a built city to load (repeat for several)")
    city_opts(p)
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=8000)
    p.add_argument("--log-level", default="warning",
                   choices=["critical", "error", "warning", "info", "debug"])
    p.set_defaults(func=cmd_serve)

    p = sub.add_parser("doctor", help="list (or --fix: remove) leftovers of killed writes")
    p.add_argument("--fix", action="store_true", help="remove the stale leftovers")
    p.set_defaults(func=cmd_doctor)
    return parser


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _os_error(exc: OSError) -> str:
    where = f": {exc.filename}" if exc.filename else ""
    return f"{exc.strerror or _one_line(exc)}{where}"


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
        print(f"gotpr: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INTERRUPTED if isinstance(exc, BuildInterrupted) else EXIT_ERROR
    except OSError as exc:  # missing file, unwritable folder, disk full
        print(f"gotpr: error: {_os_error(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print("gotpr: error: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
