"""What each of a description's top places scores, part by part (issue 16).

For one dev row (``--set``, ``--id``; of ``more`` and ``fresh`` only the tune half),
the refined places best first: the distance from the spot, the place's score and its
parts (the lattice's structured match, split into the objects' label credit and the
relations' credit, and ``RefineParams.cell_weight`` times the ranking's score of the
nearest top cell), each text object's credit and the map object giving it. Shows
whether a wrong place outranks the right one by structure or by the ranking's share of
the score.

    GOTPR_WAREHOUSE=... python bench/place_parts.py --set fresh --id li-f21
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", dest="which", choices=["clean", "hurried", "more", "fresh"],
                    required=True)
    ap.add_argument("--id", dest="qid", required=True)
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from gotpr.evaluate import human
    from gotpr.locate.locator import Locator
    from gotpr.position import refine
    from gotpr.scene.geometry import haversine_m
    from gotpr.threads import single_thread_inference

    single_thread_inference()
    seen: dict = {}
    score_points, refine_fn = refine.score_points, refine.PositionModel.refine

    def spy_score(text, objects, weight, cand, view, *a, **kw):
        scored = score_points(text, objects, weight, cand, view, *a, **kw)
        seen["last"] = (text, objects, weight, cand, scored)
        return scored

    def spy_refine(self, *a, **kw):
        seen["model"] = self
        seen["refined"] = refine_fn(self, *a, **kw)
        return seen["refined"]

    refine.score_points = spy_score
    refine.PositionModel.refine = spy_refine
    queries = human.load_set(human.set_path(args.which))
    hit = queries[queries["id"] == args.qid]
    if hit.empty:
        raise SystemExit(f"no row {args.qid!r} in the {args.which} set")
    q = hit.iloc[0]
    if args.which in ("more", "fresh") and q.split != "tune":
        raise SystemExit(f"{args.qid} is a held-out check row of the {args.which} set")
    cities = Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml"
    loc = Locator.open(human.DEV_CITY_PREFIX + q.region, cities_file=str(cities))
    loc.locate(q.text, ask_questions=False)
    refined, model = seen.get("refined"), seen.get("model")
    if refined is None or refined.explain is None:
        raise SystemExit(f"{args.qid}: no refined places (no node geometry?)")
    print(q.text)
    places = refined.places
    refined.explain([p.lat for p in places], [p.lon for p in places])  # scores them again
    text, objects, weight, cand, scored = seen["last"]
    print("objects (weight):", ", ".join(f"{text.labels[o]} ({w:.2f})" for o, w in
                                         zip(objects, weight / weight.sum(), strict=True)))
    print(f"{'m':>6} {'score':>6} {'struct':>6} {'objs':>6} {'rels':>6} {'rank':>6}  per object")
    for i, p in enumerate(places):
        d = float(haversine_m(q.lat, q.lon, p.lat, p.lon))
        best = np.array([f[i].max() if f.shape[1] else 0.0 for f in scored.credit])
        objs = float((best * weight).sum() / weight.sum())
        struct = float(scored.total[i])
        parts = []
        for t, f in enumerate(scored.credit):
            label = (model.describe(int(cand.elems[cand.local[t][f[i].argmax()]]))[0]
                     if f.shape[1] else "-")
            parts.append(f"{best[t]:.2f} {label}")
        print(f"{d:6.0f} {p.score:6.3f} {struct:6.3f} {objs:6.3f} {struct - objs:6.3f} "
              f"{p.score - struct:6.3f}  " + " | ".join(parts))


if __name__ == "__main__":
    main()
