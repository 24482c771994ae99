"""The ``gotpr`` command line: cities, build, sql, describe, parse, locate, serve, doctor.

Every error a user can cause ends as one line, ``gotpr: error: ...``, and exit
code 2; an interrupted command (SIGINT or SIGTERM) as one line and exit code 130.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

from gotpr.errors import BuildInterrupted, GotprError

#: Exit codes: a user error; interrupted (by SIGINT or SIGTERM: inside a run Dagster
#: handles both alike, so which one it was is not known there).
EXIT_ERROR = 2
EXIT_INTERRUPTED = 130


#: How a printed table shows a figure that has no value (NaN: a group without rows, such as
#: the name-free rows of a set that has none, or no answer to measure); JSON has null.
NO_VALUE = "n/a"


def _cell(value) -> str:
    """One cell of a printed table: floats to 6 significant digits, NaN as
    :data:`NO_VALUE`, None empty."""
    if value is None:
        return ""
    if isinstance(value, float):  # numpy's float64 too
        return NO_VALUE if math.isnan(value) else f"{value:.6g}"
    return str(value)


def _print_frame(frame, fmt: str = "table") -> None:
    if fmt == "csv":
        frame.to_csv(sys.stdout, index=False)
    elif fmt == "json":
        print(frame.to_json(orient="records", force_ascii=False))
    else:
        from rich.console import Console
        from rich.table import Table
        from rich.text import Text

        # Cells are Text, never markup: data such as '[/x]' or '[b]' prints as it is.
        table = Table(show_lines=False)
        for col in frame.columns:
            table.add_column(Text(str(col)))
        for row in frame.itertuples(index=False):
            table.add_row(*(Text(_cell(v)) for v in row))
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
    from assets.groups import parse_select

    parse_select(args.select)  # before Dagster is imported: a typo is refused at once
    from pipelines.build import build_city

    build_city(args.city, cities_file=args.cities_file, select=args.select)
    return 0


def cmd_evaluate(args) -> int:
    if args.human:
        return _evaluate_human(args)
    if args.ask is not None:
        raise GotprError("--ask needs a hand-written set: add --human FILE")
    if args.json:
        raise GotprError("--json goes with --human FILE (the evaluation of generated "
                         "queries prints its tables)")
    from pipelines.build import run_evaluation

    mode = "full" if args.full else "quick"
    started = time.perf_counter()
    run_evaluation(args.city, mode=mode, cities_file=args.cities_file,
                   progress=not args.no_progress)
    _print_evaluation(args.city, mode, time.perf_counter() - started)
    return 0


def _evaluate_human(args) -> int:
    from gotpr.evaluate.positions import as_mapping, evaluate_set

    if args.full:
        raise GotprError("--full evaluates the generated queries; leave it out with --human")
    if args.ask is not None:  # before the set is evaluated (minutes), not after
        from gotpr.evaluate.ask import check_max_answers

        check_max_answers(args.ask)
    from gotpr.threads import single_thread_inference

    single_thread_inference()  # answers as `gotpr locate` does
    table, per_query = evaluate_set(args.city, Path(args.human), cities_file=args.cities_file)
    if args.json:
        for row in table.to_dict(orient="records"):
            print(json.dumps({"city": args.city, **as_mapping(row)}, ensure_ascii=False))
        if args.ask is not None:
            _evaluate_asking(args)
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
    if args.ask is not None:
        _evaluate_asking(args)
    return 0


def _evaluate_asking(args) -> None:
    from gotpr.evaluate.ask import ask_set, wide

    table, _ = ask_set(args.city, Path(args.human), max_answers=args.ask,
                       cities_file=args.cities_file)
    if args.json:
        for row in table.to_dict(orient="records"):
            print(json.dumps({"city": args.city, "table": "asking",
                              **{k: (None if isinstance(v, float) and v != v else v)
                                 for k, v in row.items()}}, ensure_ascii=False))
        return
    print(f"\nasking back: a simulated caller at each spot answers up to {args.ask} "
          f"question(s), truthfully and with 10 % wrong answers; top answer within 25 m and "
          f"within 40 m after 0..{args.ask} answers")
    _print_frame(wide(table).reset_index().drop(columns=["split"]))


def _print_evaluation(city: str, mode: str, elapsed: float) -> None:
    """The recall and speed table ``gotpr evaluate`` prints (stderr), from the warehouse."""
    from rich.console import Console
    from rich.table import Table

    from gotpr.store import warehouse

    recall = warehouse.read_table("recall", city)
    timings = warehouse.read_table("timings", city).set_index("method")
    wide = recall[recall["k"].isin([1, 5])].pivot_table(
        index="method", columns=["tier", "k"], values="recall_cell", sort=False)
    table = Table(title=f"{city}: {mode} evaluation in {elapsed:.1f} s (recall of the exact "
                        f"cell, R@1 / R@5)")
    table.add_column("method")
    tiers = sorted({t for t, _ in wide.columns})
    for tier in tiers:
        table.add_column(tier, justify="right")
    for col in ("queries", "queries/s", "p50 ms"):
        table.add_column(col, justify="right")
    for method, row in wide.iterrows():
        t = timings.loc[method]
        table.add_row(method, *(f"{row[(tier, 1)]:.3f} / {row[(tier, 5)]:.3f}" for tier in tiers),
                      f"{int(t['n_queries']):,}", f"{t['queries_per_s']:.1f}",
                      f"{t['p50_ms']:.1f}")
    Console(stderr=True).print(table)


def cmd_doctor(args) -> int:
    """Leftovers of killed writes and builds (removed with --fix), and each city's
    generation checked whole: tables its manifest lists, an index of its own cells.
    Never removes a published generation or the only copy of a table."""
    from gotpr.store import generations, warehouse

    base = warehouse.root()
    stale = warehouse.leftovers(stale_only=True)
    kept = [p for p in warehouse.leftovers(only_copies=True) if warehouse.only_copy(p)]
    abandoned, broken = [], []
    top = base / "cities"
    for city in sorted(p.name for p in top.iterdir() if p.is_dir()) if top.is_dir() else []:
        claim = generations.read_claim(base, city)
        live = claim.get("staging") if generations.claim_live(claim) else None
        abandoned += [p for p in generations.stagings(base, city) if p.name != live]
        name = generations.current_name(base, city)
        gen = generations.current(base, city)
        if name and gen is None:
            broken.append((city, f"CURRENT names {name}, which is missing"))
        elif gen is not None:
            broken += [(city, problem) for problem in generations.problems(gen)]
    for path in [*stale, *abandoned]:
        if args.fix:
            warehouse.remove_path(path)
        print(f"{'removed' if args.fix else 'stale'}: {path}")
    for path in kept:
        print(f"kept: {path} is the only copy of {path.name.split('.old-')[0].lstrip('.')}; "
              f"rename it back or rebuild")
    for city, problem in broken:
        print(f"city {city}: {problem}; run `gotpr build {city}` to repair it")
    if not (stale or abandoned or kept or broken):
        print(f"warehouse {base}: no leftovers of killed writes, every city whole")
    return 1 if broken or kept or ((stale or abandoned) and not args.fix) else 0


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
    try:
        frame = query(text)
    except (KeyboardInterrupt, GotprError) as exc:
        if any(t.name == "gotpr-sql" and t.is_alive() for t in threading.enumerate()):
            # DuckDB did not stop in time and would hold the interpreter's exit: leave now.
            stopped = isinstance(exc, KeyboardInterrupt)
            print(f"gotpr: error: {'interrupted' if stopped else _one_line(exc)}",
                  file=sys.stderr, flush=True)
            sys.stdout.flush()
            os._exit(EXIT_INTERRUPTED if stopped else EXIT_ERROR)
        raise
    _print_frame(frame, args.format)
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
    from gotpr.ask.session import check_answers, parse_answers

    # each --answer one answer or a comma-separated list of them, as /locate takes them
    answers = [a for arg in args.answer or [] for a in parse_answers(arg)]
    check_answers(args.city, answers)
    single_thread_inference()  # one query: threads would only add hand-offs
    started = time.perf_counter()
    locator = Locator.open(args.city, cities_file=args.cities_file)
    load_s = time.perf_counter() - started
    answer = locator.locate(args.text, top_k=args.top_k, method=args.method,
                            answers=answers)
    if args.map:
        from gotpr.report.mappage import write_map
        from gotpr.report.svgmap import city_drawing

        # the locator's features: the generation its answers come from
        write_map(answer, Path(args.map), text=args.text, city_map=city_drawing(locator))
    if args.json:
        print(json.dumps(answer.to_json(), ensure_ascii=False))
        return 0
    import pandas as pd

    from gotpr.position.explain import why_lines

    shown = ["rank", "lat", "lon", "radius_m", "prob", "confidence", "cell_id", "score"]
    rows = [{k: getattr(r, k) for k in shown} for r in answer.results]
    for row in rows:  # degrees to the decimetre, not six significant digits (10 m)
        row["lat"], row["lon"] = f"{row['lat']:.6f}", f"{row['lon']:.6f}"
        # only the top answer carries a confidence: the others show none, not nan
        row["confidence"] = "" if row["confidence"] is None else f"{row['confidence']:.2f}"
    _print_frame(pd.DataFrame(rows))
    for r in answer.results[:_WHY_SHOWN]:
        lines = why_lines(r.matches)
        if lines:
            print(f"why #{r.rank}: " + "\n        ".join(lines))
    print("timings (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in answer.timings_ms.items())
          + f" (loading the city and models once: {load_s:.1f} s)")
    for note in answer.notes:
        print(f"note: {note}")
    for q in answer.questions:
        print(f"question {q.id}: {q.text} (yes at {len(q.splits)} of the candidates; answer "
              f"with --answer {q.id}=yes|no|dontknow)")
    return 0


def cmd_serve(args) -> int:
    from gotpr.serve import check_port, load_cities, serve

    if not args.request_budget > 0:
        raise GotprError(f"--request-budget must be > 0 seconds, got {args.request_budget:g}")
    check_port(args.host, args.port)  # before the cities load: a busy port fails at once
    locators = load_cities(args.city, cities_file=args.cities_file)
    check_port(args.host, args.port)
    heavy = " (ged and rerank_all offered)" if args.allow_heavy else ""
    print(f"gotpr: serving {', '.join(locators)} on http://{args.host}:{args.port}/{heavy}",
          file=sys.stderr, flush=True)
    try:
        serve(locators, host=args.host, port=args.port, log_level=args.log_level,
              allow_heavy=args.allow_heavy, budget_s=args.request_budget)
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
