"""The dev descriptions that asking back leaves wrong, one by one (issue 18).

For each description of a hand-written dev set (``--split tune`` by default), a truthful
caller at its spot answers up to ``--answers`` questions (:func:`gotpr.ask.simulate.dialogue`).
For those still more than 25 m off after them (``--all``: every asked one) it prints the
candidate places of each round (distance from the true spot, share, radius), the
questions asked (which candidates would say yes, the caller's answer), and what the
refinement's lattice holds near the spot (the nearest lattice point and the mass within
25 m): whether the right place was there to be asked about at all. Ends with the
success counts after 0..N answers (truthful caller only: quick, for trying a change)
and how well the top answer's share after an answer says whether it is right (ECE over
every answered round).

    GOTPR_WAREHOUSE=... python bench/ask_misses.py [--set clean|hurried] [--split tune]
"""

from __future__ import annotations

import argparse
import os
import sys

import numpy as np


def _recording():
    from gotpr.ask.simulate import Caller

    class Recording(Caller):
        """A caller that keeps the answers it gave (wrong ones too)."""

        def answer(self, key: str) -> bool:
            value = super().answer(key)
            self.__dict__.setdefault("given", []).append(value)
            return value

    return Recording


def _spy(locator_cls):
    """Keep the lattice the refinement hands to the asking (``Locator._ask``'s spread)."""
    seen = {}
    original = locator_cls._ask

    def _ask(self, results, answers, max_questions, ask_questions, *, spread=None, **kw):
        seen["spread"] = spread
        return original(self, results, answers, max_questions, ask_questions,
                        spread=spread, **kw)

    locator_cls._ask = _ask
    return seen


def _places(answer, lat, lon) -> str:
    from gotpr.scene.geometry import haversine_m

    parts = []
    for r in answer.results[:8]:
        d = float(haversine_m(lat, lon, r.lat, r.lon))
        parts.append(f"{d:.0f}m/{r.prob:.2f}" + (f"/r{r.radius_m:.0f}" if r.radius_m else ""))
    return " ".join(parts)


def _lattice(spread, lat, lon) -> str:
    from gotpr.scene.geometry import haversine_m

    if spread is None:
        return "no lattice"
    d = haversine_m(lat, lon, np.asarray(spread.lat), np.asarray(spread.lon))
    p = np.exp(spread.logit - spread.logit.max())
    p /= p.sum()
    return (f"lattice {len(d)} pts, nearest {d.min():.0f} m, mass within 25 m "
            f"{p[d <= 25].sum():.3f}, within 50 m {p[d <= 50].sum():.3f}")


def _mass_after(questioner, spread, lat, lon, keys, values) -> str:
    """The lattice's mass within 25 m of the true spot once the answers so far re-weigh
    it (:func:`gotpr.ask.relocate.log_likelihood`), and how far its likeliest point is:
    whether an answer took mass from the right place or only changed the places."""
    from gotpr.ask import relocate
    from gotpr.scene.geometry import haversine_m

    if spread is None:
        return ""
    ll = relocate.log_likelihood(questioner, keys, values, spread.lat, spread.lon,
                                 softness=spread.step_m / 2.0)
    w = spread.logit + ll
    p = np.exp(w - w.max())
    p /= p.sum()
    d = haversine_m(lat, lon, np.asarray(spread.lat), np.asarray(spread.lon))
    return (f"  [lattice mass within 25 m {p[d <= 25].sum():.3f}, "
            f"best point {d[np.argmax(p)]:.0f} m]")


def _oracle(loc, q, answer, caller) -> str:
    """Which single truthful answer of the first round's pool would have put the top
    answer within 25 m, and where the chosen question's expected gain ranks them."""
    from gotpr.ask import choose, questions
    from gotpr.ask.session import Candidate
    from gotpr.scene.geometry import haversine_m

    city = loc.retriever.city.city
    res = answer.results
    cands = [Candidate(cell_id=r.cell_id, lat=r.lat, lon=r.lon, prob=max(r.prob, 1e-9),
                       radius_m=r.radius_m if r.prob > 0 else None) for r in res]
    pool = loc.questioner().pool([c.lat for c in cands], [c.lon for c in cands],
                                 [c.softness for c in cands])
    prior = np.array([c.prob for c in cands])
    prior /= prior.sum()
    ly = choose.likelihood_yes(pool.p_yes)
    p_ans = ly @ prior

    def h(p):
        p = np.clip(p, 1e-12, 1 - 1e-12)
        return -(p * np.log2(p) + (1 - p) * np.log2(1 - p))

    gain = h(p_ans) - h(ly) @ prior
    rank = np.argsort(-gain)
    good = []
    for i, key in enumerate(pool.keys):
        truth = caller.questioner.truth(q.lat, q.lon, [key])[0]
        after = loc.locate(q.text, answers=[(questions.question_id(city, key), truth)])
        d = float(haversine_m(q.lat, q.lon, after.results[0].lat, after.results[0].lon))
        if d <= 25.0:
            good.append((int(np.flatnonzero(rank == i)[0]) + 1, pool.texts[i], truth,
                         float(gain[i])))
    good.sort()
    return (f"pool {len(pool.keys)} questions, {len(good)} would fix it after one answer"
            + "".join(f"\n      EIG rank {r} ({g:.2f} bits): {t!r} -> {'yes' if a else 'no'}"
                      for r, t, a, g in good[:6]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", dest="which", choices=["clean", "hurried", "more", "fresh"],
                    default="clean")
    ap.add_argument("--split", choices=["tune", "check", "both"], default="tune")
    ap.add_argument("--answers", type=int, default=2)
    ap.add_argument("--names", choices=["named", "name_free"], default=None,
                    help="only the descriptions with (or without) names")
    ap.add_argument("--error-rate", type=float, default=0.0,
                    help="the caller's share of wrong answers (the bench's seeds 0, 1, ...)")
    ap.add_argument("--seeds", type=int, default=1,
                    help="with --error-rate: run each description with this many seeds")
    ap.add_argument("--regions", nargs="*", default=None)
    ap.add_argument("--all", action="store_true", help="print every asked description")
    ap.add_argument("--quiet", action="store_true", help="the counts only")
    ap.add_argument("--errors", action="store_true",
                    help="with --quiet: one line per description, the top answer's distance "
                         "from the spot after 0..N answers (to compare two variants row by row)")
    ap.add_argument("--worse", action="store_true",
                    help="print only descriptions a truthful answer took from within 25 m "
                         "to farther")
    ap.add_argument("--top-cells", type=int, default=None,
                    help="refine over this many ranked cells (a try; default the locator's)")
    ap.add_argument("--oracle", action="store_true",
                    help="for each miss, the single answers that would have fixed it")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from pathlib import Path

    from gotpr.ask.simulate import dialogue
    from gotpr.evaluate import human
    from gotpr.locate.locator import Locator
    from gotpr.scene.geometry import haversine_m
    from gotpr.threads import single_thread_inference

    single_thread_inference()
    _Recording = _recording()
    seen = _spy(Locator)
    cities = Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml"
    queries = human.load_set(human.set_path(args.which))
    if args.split != "both":
        queries = queries[queries["split"] == args.split]
    counts = {"named": np.zeros(args.answers + 1), "name_free": np.zeros(args.answers + 1)}
    n = {"named": 0, "name_free": 0}
    after = []  # (top share, within 25 m) of every answered round
    for region in args.regions or sorted(queries["region"].unique()):
        loc = Locator.open(human.DEV_CITY_PREFIX + region, cities_file=str(cities))
        if args.top_cells is not None:
            from dataclasses import replace

            loc.refine_params = replace(loc.refine_params, top_cells=args.top_cells)
        rows = human.rows_in_city(queries[queries["region"] == region],
                                  loc.retriever.city.lat, loc.retriever.city.lon)
        questioner = loc.questioner()
        for q, seed in ((q, s) for q in rows.itertuples() for s in range(args.seeds)):
            if args.names and (args.names == "named") != bool(q.has_names):
                continue
            caller = _Recording(questioner, float(q.lat), float(q.lon), query_id=str(q.id),
                            error_rate=args.error_rate, seed=seed)
            seen.clear()
            rounds, asked = dialogue(loc, q.text, caller, max_answers=args.answers)
            spread = seen.get("spread")
            errs = [float(haversine_m(q.lat, q.lon, a.results[0].lat, a.results[0].lon))
                    for a in rounds]
            names = "named" if q.has_names else "name_free"
            n[names] += 1
            counts[names] += np.array(errs) <= 25.0
            after += [(a.results[0].prob, e <= 25.0)
                      for a, e in zip(rounds[1:asked + 1], errs[1:asked + 1], strict=True)]
            miss = errs[-1] > 25.0
            worse = any(a <= 25.0 < b for a, b in zip(errs, errs[1:], strict=False))
            if args.worse:
                miss = worse
            if args.errors:
                print(f"{q.id} {names} " + " ".join(f"{e:.0f}" for e in errs)
                      + f"  conf {rounds[0].results[0].confidence or 0:.2f} asked {asked}")
            if args.quiet or not asked or not (miss or args.all):
                continue
            conf = rounds[0].results[0].confidence
            label = ("HURT" if args.worse else "MISS") if miss else "ok"
            print(f"\n{q.id}{f' seed {seed}' if args.error_rate else ''} ({names}, {label} "
                  f"{' -> '.join(f'{e:.0f}' for e in errs)} m) conf {conf:.2f}: {q.text}")
            # the lattice of the last locate (every round's is the same: one text)
            print("   " + _lattice(spread, q.lat, q.lon))
            if args.oracle and miss:
                print("   " + _oracle(loc, q, rounds[0], caller))
            keys = [a.questions[0].key for a in rounds[:asked]]
            values = caller.given[:asked]
            for k, a in enumerate(rounds[:asked + 1]):
                print(f"  round {k}: {_places(a, q.lat, q.lon)}"
                      + _mass_after(questioner, spread, q.lat, q.lon, keys[:k], values[:k]))
                if k < asked and a.questions:
                    qq = a.questions[0]
                    truth = caller.questioner.truth(q.lat, q.lon, [qq.key])[0]
                    given = values[k]
                    ranks = [s["rank"] for s in qq.splits]
                    dists = [float(haversine_m(q.lat, q.lon, s["lat"], s["lon"]))
                             for s in qq.splits]
                    others = "; ".join(o.text for o in a.questions[1:])
                    print(f"    Q {qq.text!r} yes at ranks {ranks} "
                          f"({', '.join(f'{d:.0f}m' for d in dists)}), gain "
                          f"{qq.gain_bits:.2f} bits -> {'yes' if given else 'no'}"
                          + ("" if given == truth else " (WRONG)")
                          + (f"   [next: {others}]" if others else ""))
    print()
    for names in ("named", "name_free"):
        if n[names]:
            print(f"{args.which} {args.split} {names} n={n[names]}: within 25 m after 0..."
                  f"{args.answers}: " + " ".join(f"{c / n[names]:.3f}" for c in counts[names])
                  + "  (" + " ".join(str(int(c)) for c in counts[names]) + ")")
    if after:
        p, hit = np.array(after, float).T
        print(f"{args.which} {args.split} after answers (every answered round, n={len(p)}): "
              f"mean top share {p.mean():.3f}, within 25 m {hit.mean():.3f}, "
              f"ECE {_ece(p, hit):.3f}")
    sys.stdout.flush()


def _ece(p: np.ndarray, hit: np.ndarray, bins: int = 10) -> float:
    """Expected calibration error over ``bins`` equal-width bins of ``p``."""
    at = np.minimum((p * bins).astype(int), bins - 1)
    return float(sum(abs(p[at == b].mean() - hit[at == b].mean()) * (at == b).mean()
                     for b in range(bins) if (at == b).any()))


if __name__ == "__main__":
    main()
