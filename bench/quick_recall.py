"""R@1/5/10 within 40 m of a few methods on the ``tune`` halves of the hand-written sets,
without the position and confidence tables of ``bench_human.py`` (for quick A/B runs
while changing the parser or the matcher; ``bench_human.py`` gives the figures to report).

    python bench/quick_recall.py [--sets clean hurried more] [--methods hybrid match]

``fresh`` (the final-measurement set) is accepted with ``--split tune`` only: its tune
half has been diagnosed, its check half stays for the final run.
"""

from __future__ import annotations

import argparse

import pandas as pd


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="*", default=["clean", "hurried", "more"])
    ap.add_argument("--methods", nargs="*", default=["hybrid", "match"])
    ap.add_argument("--split", choices=["tune", "check"], default="tune")
    ap.add_argument("--per-query", default=None, help="write per-query ranks to this CSV")
    args = ap.parse_args()
    if args.split == "check" and ({"more", "fresh"} & set(args.sets)):
        ap.error("the check halves of the held-out sets (more, fresh) are for bench_human.py's "
                 "final run only")

    from gotpr.evaluate import human
    from gotpr.retrieval.retriever import Retriever
    from gotpr.text.parse import load_nlp
    from gotpr.threads import single_thread_inference

    sets = {}
    for name in args.sets:
        q = human.load_set(human.set_path(name))
        sets[name] = q[q["split"] == args.split]
    nlp = load_nlp()
    single_thread_inference()
    per_query = []
    for region in sorted(human.DEV_REGIONS):
        r = Retriever.open(human.DEV_CITY_PREFIX + region)
        for name, q in sets.items():
            rows = human.rows_in_city(q[q["region"] == region], r.city.lat, r.city.lon)
            if rows.empty:
                continue
            _, pq = human.evaluate(r, rows, args.methods, nlp=nlp, set_name=name)
            per_query.append(pq)
    pq = pd.concat(per_query, ignore_index=True)
    if args.per_query:
        pq.to_csv(args.per_query, index=False)
    table = human.wide(human.recall_table(pq))
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(table)


if __name__ == "__main__":
    main()
