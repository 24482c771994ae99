"""Query latency of ``gotpr locate`` with everything loaded once, parse included.

For each built city: ``--n`` descriptions from its ``descriptions`` table (or, with
``--human``, the hand-written descriptions whose spot lies in the city, or all of them
when none does) are answered one by one through :class:`gotpr.locate.locator.Locator`;
prints p50/p95 of the total (parse + rank) and of each stage per method (timed in
turns of 16 texts per method, so that machine noise falls on all alike), each method's
total as a multiple of ``bm25``'s total measured in the same run (absolute times differ
between machines; the ratio is what to compare), the same without the ``ask`` stage
(``no_ask``, ``x_bm25_no_ask``: ``bm25``'s unrefined answers carry no confidence, so
they always choose questions, while a confident refined answer skips them), the
refinement step alone as a multiple of parse alone (``refine_x_parse``), and writes the
table to
``<warehouse>/parquet/bench_locate/``. ``--cpu`` also times each query without its
``ask`` stage in the thread's CPU time (``cpu_no_ask_p50_ms``, ``x_bm25_cpu_no_ask``):
on a machine shared with other work the wall times grow with the load, the CPU time of
the query's own work much less. Every method's answers are refined to positions
(the ``refine`` stage, :mod:`gotpr.position.refine`) except ``bm25``'s: it is the plain
reference the targets are stated against.

    GOTPR_CITIES=cities.toml .venv/bin/python bench/bench_locate.py CITY [CITY ...] [--human]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import pandas as pd

from gotpr.store import warehouse

#: Texts per method turn in the timed pass.
_BLOCK = 16


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("cities", nargs="+")
    parser.add_argument("--n", type=int, default=300)
    parser.add_argument("--methods", nargs="*", default=["hybrid", "rerank", "candidates",
                                                          "match", "bm25"])
    parser.add_argument("--human", action="store_true",
                        help="hand-written descriptions (bench/data/human_dev) in the city")
    parser.add_argument("--cpu", action="store_true",
                        help="also each query's thread CPU time without the ask stage")
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from gotpr.locate.locator import Locator
    from gotpr.threads import single_thread_inference

    single_thread_inference()  # as ``gotpr locate`` and ``gotpr serve`` run
    ask_cpu = _ask_cpu_hook(Locator) if args.cpu else None

    rows = []
    for city in args.cities:
        loc = Locator.open(city)
        if args.human:
            from gotpr.evaluate import human

            c = loc.retriever.city
            every = human.load_set()
            texts = human.rows_in_city(every, c.lat, c.lon)["text"].tolist()
            if not texts:
                # No spot in this city (e.g. a generated-only patch): latency does not
                # depend on where the text was written, so time every hand-written text.
                texts = every["text"].tolist()
        else:
            desc = warehouse.read_table("descriptions", city)
            texts = desc.sample(n=min(args.n, len(desc)), random_state=0)["text"].tolist()
        for method in args.methods:
            # Warm pass over every text: each label's vector, lexical row and the city's
            # lazy indexes exist afterwards, so the timed pass is the steady state of a
            # loaded Locator. What a label's first use costs is timed separately below.
            for text in texts:
                loc.locate(text, method=method, refine=method != "bm25")
        stages = {method: {} for method in args.methods}
        # Timed in blocks of texts, the methods taking turns (their order rotating from
        # block to block): a slow spell of a shared machine then falls on every method
        # alike, while each block still runs in its own method's steady state.
        for b, start in enumerate(range(0, len(texts), _BLOCK)):
            turn = args.methods[b % len(args.methods):] + args.methods[:b % len(args.methods)]
            for method in turn:
                for text in texts[start:start + _BLOCK]:
                    if ask_cpu is not None:
                        ask_cpu[0] = 0.0
                        cpu_started = time.thread_time()
                    answer = loc.locate(text, top_k=10, method=method,
                                        refine=method != "bm25")
                    if ask_cpu is not None:
                        stages[method].setdefault("cpu_no_ask", []).append(
                            (time.thread_time() - cpu_started) * 1000 - ask_cpu[0])
                    for k, v in answer.timings_ms.items():
                        stages[method].setdefault(k, []).append(v)
                    # the answer without choosing questions (asked only when the
                    # confidence is low, and never confident without a refinement)
                    stages[method].setdefault("no_ask", []).append(
                        answer.timings_ms["total"] - answer.timings_ms.get("ask", 0.0))
        for method in args.methods:
            row = {"city": city, "method": method, "n_cells": len(loc.retriever.city),
                   "n_queries": len(texts)}
            for k, v in stages[method].items():
                row[f"{k}_p50_ms"] = float(np.percentile(v, 50))
            row["total_p95_ms"] = float(np.percentile(stages[method]["total"], 95))
            rows.append(row)
            print(f"{city} {method}: total p50 {row['total_p50_ms']:.2f} ms, "
                  f"p95 {row['total_p95_ms']:.2f} ms", flush=True)
        _first_use(loc, texts, city)
    table = pd.DataFrame(rows)
    if "bm25" in args.methods:
        base = table[table["method"] == "bm25"].set_index("city")["total_p50_ms"]
        table["x_bm25_total"] = table["total_p50_ms"] / table["city"].map(base)
        base = table[table["method"] == "bm25"].set_index("city")["no_ask_p50_ms"]
        table["x_bm25_no_ask"] = table["no_ask_p50_ms"] / table["city"].map(base)
        if "cpu_no_ask_p50_ms" in table:
            base = table[table["method"] == "bm25"].set_index("city")["cpu_no_ask_p50_ms"]
            table["x_bm25_cpu_no_ask"] = table["cpu_no_ask_p50_ms"] / table["city"].map(base)
    if "refine_p50_ms" in table:
        # the refinement step alone beside parse alone, of the same texts and method
        table["refine_x_parse"] = table["refine_p50_ms"] / table["parse_p50_ms"]
    if "ask_p50_ms" in table:
        # choosing the questions (issue 18) beside its same-run reference, parse alone
        table["ask_x_parse"] = table["ask_p50_ms"] / table["parse_p50_ms"]
    with pd.option_context("display.width", 220, "display.max_columns", 30):
        print(table.round(2).to_string(index=False))
    warehouse.write_table("bench_locate", "all", table)


def _ask_cpu_hook(locator_class) -> list[float]:
    """Thread CPU milliseconds of the last query's ``ask`` stage, by wrapping the
    locator's call for it (measurement only: results are untouched)."""
    last = [0.0]
    ask = locator_class._ask

    def timed(*args, **kwargs):
        t0 = time.thread_time()
        try:
            return ask(*args, **kwargs)
        finally:
            last[0] += (time.thread_time() - t0) * 1000

    locator_class._ask = timed
    return last


def _first_use(loc, texts, city) -> None:
    """Time of embedding labels never seen before (MiniLM), per query, on a fresh cache."""
    from gotpr.labels.vectors import LabelVectors
    from gotpr.text.parse import parse_description

    fresh = LabelVectors()
    per_query = []
    for text in texts:
        labels = parse_description(text, nlp=loc.nlp).graph.object_labels()
        t0 = time.perf_counter()
        fresh.vectors(labels)
        per_query.append((time.perf_counter() - t0) * 1000)
    print(f"{city}: embedding a query's labels on first use, p50 "
          f"{np.median(per_query[1:] or per_query):.2f} ms (model load excluded)", flush=True)


if __name__ == "__main__":
    main()
