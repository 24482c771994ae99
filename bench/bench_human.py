"""Hand-written development set: recall within 40 m per method, tune and check, in one run.

Builds each dev region (its dense centre, 50 m spacing) through Dagster up to the cell
index, then ranks every hand-written description of that region with each method and
prints R@1/5/10 for named and name-free descriptions, ``tune`` and ``check`` halves,
with per-method latency beside parse alone (measured in the same run). ``--set`` picks
the clean set (written with care), the hurried one (typed as on a phone, issue 21) or
both side by side (the default; a ``set`` column). Tables are written to
``<warehouse>/parquet/bench_human_*``.

    .venv/bin/python bench/bench_human.py [--regions krems helsinki] [--skip-build]
        [--split tune] [--set hurried] [--methods hybrid bm25] [--show-misses]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

DEFAULT_METHODS = ["hybrid", "match", "rerank", "bm25", "bm25_dir"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", nargs="*", default=None)
    ap.add_argument("--methods", nargs="*", default=DEFAULT_METHODS)
    ap.add_argument("--split", choices=["tune", "check", "both"], default="both")
    ap.add_argument("--set", dest="which", choices=["clean", "hurried", "both"],
                    default="both", help="which hand-written set (default both)")
    ap.add_argument("--skip-build", action="store_true", help="reuse built dev cities")
    ap.add_argument("--show-misses", metavar="METHOD", default=None,
                    help="print each description METHOD missed at R@1, with its parse "
                         "(tune rows only)")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("GOTPR_WAREHOUSE", str(Path(tempfile.gettempdir()) / "gotpr_human_wh"))
    from gotpr.evaluate import human

    cities_path = Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml"
    cities_path.parent.mkdir(parents=True, exist_ok=True)
    human.write_dev_cities(cities_path)
    from gotpr.retrieval.retriever import Retriever
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.store import warehouse
    from gotpr.text.parse import load_nlp, parse_description
    from gotpr.threads import single_thread_inference
    from pipelines.build import build_city

    names = ["clean", "hurried"] if args.which == "both" else [args.which]
    sets = {name: human.load_set(human.set_path(name)) for name in names}
    if args.split != "both":
        sets = {name: q[q["split"] == args.split] for name, q in sets.items()}
    queries = pd.concat(list(sets.values()), ignore_index=True)
    regions = args.regions or sorted(queries["region"].unique())
    nlp = load_nlp()
    single_thread_inference()  # ranks as `gotpr locate` does
    per_query = []
    tables = []
    for region in regions:
        city = human.DEV_CITY_PREFIX + region
        if not args.skip_build:
            build_city(city, cities_file=str(cities_path), select="warehouse,retrieval")
        if args.methods == DEFAULT_METHODS and args.split == "both" and args.which == "both":
            _materialize_asset(city, cities_path)
            tables.append(warehouse.read_table("human_dev_recall", city))
        retriever = Retriever.open(city)
        for set_name, q in sets.items():
            rows = human.rows_in_city(q[q["region"] == region],
                                      retriever.city.lat, retriever.city.lon)
            if rows.empty:
                continue
            _, pq_ = human.evaluate(retriever, rows, args.methods, nlp=nlp, set_name=set_name)
            pq_.insert(1, "region", region)
            per_query.append(pq_)
            print(f"{region}: {len(rows)} {set_name} descriptions, {len(retriever.city)} cells")
            if args.show_misses:
                _show_misses(rows, pq_, nlp, parse_description, args.show_misses,
                             name_vocabulary(retriever.city))
    per_query = pd.concat(per_query, ignore_index=True)
    recall = human.recall_table(per_query)
    if tables:
        # The asset's table, pooled over regions: the same figures as this run's own.
        pooled = pd.concat(tables, ignore_index=True)
        pooled["hits"] = pooled["recall"] * pooled["n_queries"]
        keys = ["set", "method", "split", "names", "k"]
        pooled = pooled.groupby(keys, as_index=False)[["hits", "n_queries"]].sum()
        pooled["recall"] = pooled["hits"] / pooled["n_queries"]
        assert np.allclose(pooled.sort_values(keys)["recall"],
                           recall.sort_values(keys)["recall"],
                           equal_nan=True), "asset and bench disagree"
    parse_ms = []
    for text in queries["text"]:
        t0 = time.perf_counter()
        parse_description(text, nlp=nlp)
        parse_ms.append((time.perf_counter() - t0) * 1000)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(f"\n== recall within 40 m (hand-written descriptions: {', '.join(sets)}) ==")
        print(human.wide(recall).to_string())
        lat = per_query.groupby("method")["ms"].median().rename("p50_ms").to_frame()
        lat["p95_ms"] = per_query.groupby("method")["ms"].quantile(0.95)
        lat["x_parse"] = lat["p50_ms"] / float(np.median(parse_ms))
        print(f"\n== ranking latency (ms, parse excluded); parse alone p50 "
              f"{np.median(parse_ms):.2f} ms in this run ==")
        print(lat.round(2).to_string())
    warehouse.write_table("bench_human_recall", "all", recall)
    warehouse.write_table("bench_human_queries", "all", per_query)


def _materialize_asset(city: str, cities_path: Path) -> None:
    import dagster as dg

    from pipelines.definitions import build_definitions, materialize

    materialize(build_definitions(cities_path), ["human_dev_recall"], partition_key=city,
                instance=dg.DagsterInstance.ephemeral(), raise_on_error=True)


def _show_misses(rows, per_query, nlp, parse_description, method, names) -> None:
    hybrid = per_query[(per_query["method"] == method) & (per_query["split"] == "tune")]
    for q in rows.itertuples():
        got = hybrid[hybrid["id"] == q.id]
        if got.empty or got["hit@1"].iloc[0]:
            continue
        parsed = parse_description(q.text, nlp=nlp, names=names)
        g = parsed.graph
        print(f"  MISS {q.id} first hit {got['first_hit'].iloc[0]}: {q.text}")
        if parsed.text != q.text:
            print(f"       read as: {parsed.text}")
        print(f"       nodes {g.labels} edges {g.edges}")


if __name__ == "__main__":
    main()
