"""The ``gotpr`` command line: cities, build, sql, describe, parse, locate."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from gotpr.errors import GotprError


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

    rows = []
    for c in load_cities(args.cities_file).values():
        grid = f"{c.spacing_m:g} m" if c.spacing_m else f"{c.n_cells} cells"
        rows.append({"city": c.name, "source": c.source, "bbox": "" if c.bbox is None else
                     ", ".join(f"{v:g}" for v in c.bbox), "grid": grid, "radius_m": c.radius_m,
                     "min_nodes": c.min_nodes, "edge_m": c.edge_m})
    _print_frame(pd.DataFrame(rows), args.format)
    return 0


def cmd_build(args) -> int:
    from pipelines.build import build_city

    build_city(args.city, cities_file=args.cities_file, select=args.select)
    return 0


def cmd_sql(args) -> int:
    from gotpr.sql import EXAMPLES_DIR, query

    text = args.query
    if text.endswith(".sql") and not text.lstrip().lower().startswith(("select", "with")):
        path = Path(text)
        if not path.exists():
            path = EXAMPLES_DIR / text
        text = path.read_text(encoding="utf-8")
    _print_frame(query(text), args.format)
    return 0


def cmd_describe(args) -> int:
    from gotpr import warehouse

    frame = warehouse.read_table("descriptions", args.city)
    rows = frame[frame["cell_id"] == args.cell_id]
    if rows.empty:
        raise GotprError(f"city {args.city!r} has no descriptions for cell {args.cell_id}")
    for r in rows.itertuples():
        print(f"[{r.tier} {r.query_id}] ({r.lat:.6f}, {r.lon:.6f})\n  {r.text}\n")
    return 0


def cmd_parse(args) -> int:
    from gotpr.parse import parse_description

    result = parse_description(args.text)
    g = result.graph
    out = {
        "nodes": [{"id": i, "label": lab, "observer": i == g.observer}
                  for i, lab in enumerate(g.labels)],
        "edges": [{"src": s, "dst": d, "relation": r} for s, d, r in g.edges],
        "reason": result.reason,
    }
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


def cmd_locate(args) -> int:
    import time

    from gotpr.locate import Locator

    started = time.perf_counter()
    locator = Locator.open(args.city, cities_file=args.cities_file)
    load_s = time.perf_counter() - started
    answer = locator.locate(args.text, top_k=args.top_k, method=args.method)
    if args.map:
        from gotpr.locate import write_map

        write_map(answer, Path(args.map))
    if args.json:
        print(json.dumps(answer.to_json(), ensure_ascii=False))
        return 0
    import pandas as pd

    _print_frame(pd.DataFrame([r.__dict__ for r in answer.results]))
    print("timings (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in answer.timings_ms.items())
          + f" (loading the city and models once: {load_s:.1f} s)")
    for note in answer.notes:
        print(f"note: {note}")
    return 0


def cmd_train(args) -> int:
    from gotpr.embedder import train_default

    meta = train_default(Path(args.out), per_cell=args.per_cell, epochs=args.epochs,
                         seed=args.seed)
    print(f"wrote {args.out} ({meta['parameters']:,} parameters, "
          f"{meta['train_seconds']:.0f} s training) and its model card")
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

    p = sub.add_parser("train", help="train the embedder on the training regions")
    p.add_argument("--out", default="models/gotpr-embedder.pt")
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--per-cell", type=int, default=1,
                   help="descriptions per cell and tier")
    p.add_argument("--seed", type=int, default=0)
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
    return parser


def main(argv: list[str] | None = None) -> int:
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except GotprError as exc:
        print(f"gotpr: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
