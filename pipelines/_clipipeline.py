"""The ``gotpr`` commands that run the pipeline: ``cities``, ``build``, ``evaluate``,
``train``. Private to :mod:`pipelines.cli`, which parses their arguments."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from gotpr.errors import GotprError
from pipelines._cliprint import print_frame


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
    print_frame(pd.DataFrame(rows), args.format)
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
    print_frame(table.drop(columns=before))
    print("before (cell centres of the plain ranking):")
    print_frame(table[["names", *before]])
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
    print_frame(wide(table).reset_index().drop(columns=["split"]))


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


def cmd_train(args) -> int:
    from pipelines.build import train_model

    path = train_model(cities_file=args.cities_file, epochs=args.epochs, per_cell=args.per_cell,
                       max_cells=args.max_cells, seed=args.seed,
                       regions=[r for r in (args.regions or "").split(",") if r],
                       out=Path(args.out) if args.out else None)
    print(f"wrote {path} and its model card" + (f"; copied to {args.out}" if args.out else ""))
    return 0
