"""Does the text fit the writer's spot better than the answer? The refinement's score at both.

For each row of the ``tune`` halves the top answer of ``hybrid`` (refined) is found as
``gotpr locate`` finds it; then the refinement's lattice score (the structured match seen
from a point on the map's geometry, :func:`gotpr.position.lattice.score_points`, with the
refinement's distance model, without the ranking's share the refinement adds) is
evaluated at the writer's spot and at the answer, the
candidates drawn from the ranking's top cells and every cell within 40 m of the spot,
every object reaching into the ring. A miss (answer more than 25 m off) whose spot
scores higher is one the search did not reach (where the ranking or the lattice looked);
one whose spot scores no higher is one the score itself prefers elsewhere, which no
wider search can fix.

    python bench/spot_fit.py [--sets clean hurried more fresh] [--per-query F.csv]

Like ``quick_recall.py`` it reads ``tune`` halves only.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pandas as pd

#: A spot "fits better" by more than this (scores are in [0, 2]).
MARGIN = 0.02


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", nargs="*", default=["clean", "hurried", "more", "fresh"])
    ap.add_argument("--per-query", default=None, help="write per-query scores to this CSV")
    args = ap.parse_args()

    from gotpr.evaluate import human
    from gotpr.evaluate.positions import open_locator
    from gotpr.position.lattice import join_lines, score_points, view
    from gotpr.position.refine import RefineParams
    from gotpr.retrieval.retriever import Retriever
    from gotpr.scene.geometry import haversine_m
    from gotpr.text.parse import load_nlp
    from gotpr.threads import single_thread_inference

    sets = {}
    for name in args.sets:
        q = human.load_set(human.set_path(name))
        sets[name] = q[q["split"] == "tune"]
    nlp = load_nlp()
    single_thread_inference()
    records = []
    for region in sorted(human.DEV_REGIONS):
        loc = open_locator(Retriever.open(human.DEV_CITY_PREFIX + region), nlp=nlp)
        pm, r = loc.position, loc.retriever
        refine = loc.refine_params
        match = replace(r.params, distance_weight=refine.distance_weight or
                        r.params.distance_weight)
        for name, q in sets.items():
            rows = human.rows_in_city(q[q["region"] == region], r.city.lat, r.city.lon)
            for row in rows.itertuples():
                answer = loc.locate(row.text, top_k=5, ask_questions=False)
                top = answer.results[0]
                err = float(haversine_m(row.lat, row.lon, top.lat, top.lon))
                rec = {"set": name, "id": row.id, "named": bool(row.has_names),
                       "err_m": err, "spot": np.nan, "answer": np.nan}
                ctx = answer.context
                if ctx is not None and ctx.objects and r.params.ring_m is not None:
                    objects, weight, best_of_combo = r.object_credits(ctx, r.params)
                    near = np.flatnonzero(
                        haversine_m(row.lat, row.lon, r.city.lat, r.city.lon) <= 40.0)
                    ranked = r.rank(answer.query_graph, "hybrid", text=row.text).rows
                    cells = np.unique(np.r_[ranked[:refine.top_cells], near])
                    reach = np.full(len(objects), r.params.ring_m, np.float32)
                    cand = pm.candidates(best_of_combo, cells, match,
                                         replace(RefineParams(), max_candidates=400), reach)
                    pts = np.vstack([pm.geo.to_plane(np.array([row.lat]), np.array([row.lon])),
                                     pm.geo.to_plane(np.array([top.lat]), np.array([top.lon]))])
                    seen = join_lines(view(pts, pm.geo, cand.elems, refine.lattice),
                                      pm.line_group[cand.elems])
                    total = score_points(answer.query_graph, objects, weight, cand, seen, match,
                                         refine.lattice, points=pts, explain=False).total
                    rec["spot"], rec["answer"] = float(total[0]), float(total[1])
                records.append(rec)
    df = pd.DataFrame(records)
    if args.per_query:
        df.to_csv(args.per_query, index=False)
    miss = df[df["err_m"] > 25.0]
    better = miss["spot"] > miss["answer"] + MARGIN
    table = pd.DataFrame({
        "rows": df.groupby(["set", "named"]).size(),
        "misses": miss.groupby(["set", "named"]).size(),
        "spot_fits_better": miss[better].groupby(["set", "named"]).size(),
        "answer_fits_as_well": miss[~better].groupby(["set", "named"]).size(),
    }).fillna(0).astype(int)
    with pd.option_context("display.width", 200):
        print(f"misses (top answer > 25 m off) whose spot scores more than {MARGIN} above the "
              "answer, and the others")
        print(table)
        print("misses:")
        print(miss.assign(spot_better=better).round(2).to_string(index=False))


if __name__ == "__main__":
    main()
