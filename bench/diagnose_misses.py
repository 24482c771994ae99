"""Why a method misses a hand-written description: parse, map around the spot, scene of
the true cell against the winning one, and where the true cell ranks per method.

For each R@1 miss (``tune`` rows only; the ``check`` halves are never printed) it shows

* the text as read and the parsed graph: objects, relations, stated distances;
* the OSM features within ``--radius`` of the spot (``bench/osm_around.py``'s reader);
* for the true cell (the best-ranked cell within 40 m of the spot) and the winner: each
  text object's matched node, its credit and IDF weight, and the cell's nearest nodes
  with their terms;
* the true cell's rank and score components (z-scored match, vector cosine, BM25) under
  ``match``, ``bm25_dir`` and ``hybrid``.

    python bench/diagnose_misses.py --set more [--names free] [--regions krems]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

METHODS = ["hybrid", "match", "bm25_dir"]


def _cell_nodes(city, row: int, limit: int) -> list[str]:
    out = []
    for col in range(city.label_idx.shape[1]):
        lab = city.label_idx[row, col]
        if lab < 0:
            break
        e, n = city.pos[row, col]
        terms = sorted({city.terms[t] for t in city.term_idx[row, col] if t >= 0})
        out.append(f"{col:>3} {np.hypot(e, n):5.1f}m ({e:+6.1f},{n:+6.1f}) "
                   f"{city.labels[lab]!r} terms={terms}")
        if len(out) >= limit:
            break
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    # fresh: its tune half only, like every set here (the check half stays held out)
    ap.add_argument("--set", dest="which", default="more",
                    choices=["clean", "hurried", "more", "fresh"])
    ap.add_argument("--names", choices=["free", "named", "all"], default="free")
    ap.add_argument("--regions", nargs="*", default=None)
    ap.add_argument("--ids", nargs="*", default=None)
    ap.add_argument("--radius", type=float, default=50.0)
    ap.add_argument("--nodes", type=int, default=25, help="nearest nodes shown per cell")
    ap.add_argument("--no-osm", action="store_true")
    args = ap.parse_args()

    from gotpr.evaluate import human
    from gotpr.retrieval.match import cell_nodes
    from gotpr.retrieval.retriever import Retriever
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.scene.geometry import haversine_m
    from gotpr.text.parse import load_nlp, parse_description
    from gotpr.threads import single_thread_inference

    q = human.load_set(human.set_path(args.which))
    q = q[q["split"] == "tune"]  # never the check half
    if args.names != "all":
        q = q[q["has_names"] == (args.names == "named")]
    if args.ids:
        q = q[q["id"].isin(args.ids)]
    nlp = load_nlp()
    single_thread_inference()
    import osm_around

    for region in args.regions or sorted(q["region"].unique()):
        rows = q[q["region"] == region]
        if rows.empty:
            continue
        r = Retriever.open(human.DEV_CITY_PREFIX + region)
        city = r.city
        rows = human.rows_in_city(rows, city.lat, city.lon)
        vocab = name_vocabulary(city)
        for row in rows.itertuples():
            p = parse_description(row.text, nlp=nlp, names=vocab)
            g = p.graph
            d_all = np.asarray(haversine_m(row.lat, row.lon, city.lat, city.lon))
            ranks = {}
            for m in METHODS:
                rk = r.rank(g, m, text=row.text, read_text=p.text)
                ranks[m] = rk
            order = ranks["hybrid"].rows
            first = human.first_hit(order, row.lat, row.lon, city.lat, city.lon, len(order))
            if first == 1 and not args.ids:
                continue
            print("=" * 100)
            flaw = getattr(row, 'flaw', None)
            print(f"{row.id} ({region}) hybrid first hit {first}  flaw={flaw}")
            print(f"  text: {row.text}")
            if p.text != row.text:
                print(f"  read: {p.text}")
            objects = [i for i in range(g.n_nodes) if i != g.observer]
            for i in objects:
                print(f"  obj {i}: {g.labels[i]!r} dist={g.distances.get(i)}")
            print(f"  edges: {g.edges}")
            near = np.flatnonzero(d_all <= human._SUCCESS_M)
            pos_in = {m: np.empty(len(city), np.int64) for m in METHODS}
            for m in METHODS:
                pos_in[m][ranks[m].rows] = np.arange(len(city))
            true_row = int(near[np.argmin(pos_in["hybrid"][near])])
            win = int(order[0])
            ctx = ranks["hybrid"].context
            from gotpr.retrieval.methods.base import zscore
            struct = ctx.match
            vec = np.zeros(len(city), np.float32)
            vrows, cos = ctx.search
            vec[vrows] = cos
            bm = r.bm25_terms().scores(ctx.read_tokens)
            zs, zv, zb = zscore(struct), zscore(vec), zscore(bm)
            for name, cr in (("TRUE", true_row), ("WIN", win)):
                dd = d_all[cr]
                print(f"  {name} cell row {cr} ({dd:.0f} m from spot): "
                      + " ".join(f"{m}#{pos_in[m][cr] + 1}" for m in METHODS)
                      + f" | match {struct[cr]:.3f} (z {zs[cr]:+.2f}) vec z {zv[cr]:+.2f} "
                        f"bm25 z {zb[cr]:+.2f} fused {zs[cr] + 0.3 * zv[cr] + 0.3 * zb[cr]:+.2f}")
            nodes, credit = r.matched_nodes(ctx, [true_row, win])
            # the layout the objects were matched on: with a stated distance that
            # reaches past the scene it holds the ring, whose columns follow the own
            layout = cell_nodes(g, objects, city, r.params)[0]
            weight = r.object_credits(ctx, r.params)[1]
            for k, i in enumerate(objects):
                parts = []
                for j, cr in enumerate((true_row, win)):
                    col = nodes[k, j]
                    if col < 0:
                        parts.append("-")
                    else:
                        # the column of the layout the cell is matched on (a ring node
                        # is another cell's, at its position from this cell's point)
                        e, n = layout.pos[cr, col]
                        src = int(layout.source[cr, col])
                        ring = "ring " if col >= layout.own[cr] else ""
                        label = city.labels[city.label_idx.ravel()[src]]
                        parts.append(f"{ring}{label!r}@({e:+.0f},{n:+.0f}) "
                                     f"c={credit[k, j]:.2f}")
                print(f"    {g.labels[i]!r:32} w={weight[k]:.2f}  TRUE {parts[0]:45} "
                      f"WIN {parts[1]}")
            for name, cr in (("TRUE", true_row), ("WIN", win)):
                print(f"  {name} cell nodes:")
                for line in _cell_nodes(city, cr, args.nodes):
                    print("     " + line)
            if not args.no_osm:
                print(f"  OSM within {args.radius:.0f} m of the spot:")
                for f in osm_around.around(region, row.lat, row.lon, args.radius):
                    print(f"     {f['dist_m']:5.1f}m {f['dir']:>2} {f['osm']:<22} {f['tags']}")


if __name__ == "__main__":
    main()
