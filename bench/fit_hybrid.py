"""Re-fit ``hybrid``'s fusion weights on the hand-written ``tune`` half (issue 19).

``hybrid`` adds the z-scored structured match, ``vector_weight`` x the z-scored cosine of
the learned vectors and ``lexical_weight`` x the z-scored BM25 over node descriptors
(:class:`gotpr.retrieval.methods.hybrid.HybridParams`), and with ``model_weight > 0``
re-ranks the fused top 10 by the joint model; ``name_free_vector_weight`` replaces
``vector_weight`` for a text that names no map object. This script computes the three
signals once per ``tune`` description of the built development cities (both sets), then
scores every weight pair of a grid (each also with the ``--name-free-vector`` values),
and a few model weights at the best, as R@1 within 40 m (named and name-free apart). The
``check`` half is never read.

    GOTPR_WAREHOUSE=/tmp/wh .venv/bin/python bench/fit_hybrid.py
"""

from __future__ import annotations

import argparse
import itertools
import os

import numpy as np
import pandas as pd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vector", type=float, nargs="*", default=[0.0, 0.15, 0.3, 0.5, 0.8, 1.2])
    ap.add_argument("--lexical", type=float, nargs="*", default=[0.0, 0.15, 0.3, 0.5])
    ap.add_argument("--model", type=float, nargs="*", default=[0.0, 0.2, 0.4, 0.7])
    ap.add_argument("--name-free-vector", type=float, nargs="*", default=[],
                    help="also score every grid pair with these name_free_vector_weight "
                         "values (a text naming no map object, NameSpotter)")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from gotpr.evaluate import human
    from gotpr.evaluate.dev_recall import parsed_in_city, tune_rows
    from gotpr.retrieval.context import QueryContext
    from gotpr.retrieval.methods.base import zscore
    from gotpr.retrieval.retriever import Retriever
    from gotpr.store import warehouse
    from gotpr.text.parse import load_nlp

    nlp = load_nlp()
    rows = tune_rows()
    queries = []  # (set, named, spotted, structured, vec, bm25, lat, lon, retriever, ctx)
    for region in sorted(rows["region"].dropna().unique()):
        city = human.DEV_CITY_PREFIX + region
        if not warehouse.has_table("cells", city):
            continue
        r = Retriever.open(city)
        mine, parsed = parsed_in_city(rows[rows["region"] == region], r.city, nlp)
        for q, p in zip(mine.itertuples(), parsed, strict=True):
            ctx = QueryContext(p.graph, text=q.text, read_text=p.text, top_n=10)
            ctx.start()
            if p.graph.n_nodes == 0:
                continue
            got, cos = r.vector_search(ctx)
            vec = np.zeros(len(r.city), np.float32)
            vec[got] = cos
            structured = r.structured_match(ctx)
            bm25 = r.bm25_terms().scores(ctx.read_tokens)
            queries.append((q.set, bool(q.has_names), r.names_an_object(p.graph),
                            zscore(structured), zscore(vec), zscore(bm25), q.lat, q.lon, r,
                            ctx))
        print(f"{city}: {len(mine)} tune rows", flush=True)

    def score(weights_v: float, weights_l: float, weights_m: float = 0.0,
              weights_nf: float | None = None) -> dict:
        hits = {}
        for s, named, spotted, zs, zv, zb, lat, lon, r, ctx in queries:
            wv = weights_v if spotted or weights_nf is None else weights_nf
            coarse = zs + wv * zv + weights_l * zb
            order = np.argsort(-coarse, kind="stable")
            if weights_m:
                cand = order[:10]
                model = r.model_scores(ctx.graph, cand)
                order = cand[np.argsort(-(coarse[cand] + weights_m * zscore(model)),
                                        kind="stable")]
            first = human.first_hit(order, lat, lon, r.city.lat, r.city.lon, 1)
            key = (s, "named" if named else "name_free")
            hits.setdefault(key, []).append(first <= 1)
        return {f"{s}_{n}": float(np.mean(v)) for (s, n), v in sorted(hits.items())}

    table = []
    for v, lex in itertools.product(args.vector, args.lexical):
        table.append({"vector": v, "lexical": lex, "model": 0.0, "name_free": np.nan,
                      **score(v, lex)})
        for nf in args.name_free_vector:
            table.append({"vector": v, "lexical": lex, "model": 0.0, "name_free": nf,
                          **score(v, lex, weights_nf=nf)})
    frame = pd.DataFrame(table)
    cols = [c for c in frame.columns if c.startswith(("clean", "hurried"))]
    frame["mean"] = frame[cols].mean(axis=1)
    best = frame.sort_values("mean", ascending=False, kind="stable").iloc[0]
    nf_best = None if np.isnan(best["name_free"]) else float(best["name_free"])
    rows_m = [{"vector": best["vector"], "lexical": best["lexical"], "model": m,
               "name_free": best["name_free"],
               **score(best["vector"], best["lexical"], m, nf_best)} for m in args.model if m]
    if rows_m:
        extra = pd.DataFrame(rows_m)
        extra["mean"] = extra[cols].mean(axis=1)
        frame = pd.concat([frame, extra], ignore_index=True)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(frame.round(3).to_string(index=False))
    print("best (mean of the four tune R@1):",
          frame.sort_values("mean", ascending=False, kind="stable").iloc[0].round(3).to_dict())


if __name__ == "__main__":
    main()
