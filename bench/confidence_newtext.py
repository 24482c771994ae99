"""How sure is the confidence on text of writers, spots and cities it was not fitted on?

Reads the per-description rows of the last ``bench/bench_human.py`` run
(``<warehouse>/parquet/bench_human_position_queries``), keeps its ``tune`` rows (every set
that run had; ``check`` rows are never read) and cross-validates each fitting procedure as
a whole: per outer fold the procedure (its penalty, Platt map and shifts included) runs on
the other folds alone and predicts the rows left out. The outer folds imitate new text:
``set`` leaves out one hand-written set at a time (other writers, other spots), ``region``
one city. Prints per procedure and scheme the out-of-fold ECE (10 bins, with the floor of
a calibrated confidence of the same values: mean / 90th percentile), Brier score, log
loss, mean confidence minus hit rate, accuracy / coverage at confidence >= 0.8 and the
paired difference in log loss against the first procedure (+- one standard error, per
description); the same per set and per names (named / name-free), and with ``--bins`` a
reliability table per names (5 equal-width bins: rows, mean confidence, hit rate).

    GOTPR_WAREHOUSE=... .venv/bin/python bench/confidence_newtext.py [--outer set region]
        [--only SUBSTRING ...] [--bins]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

#: Features derived from the answer's own (ratios of counts it already has), tried here.
DERIVED = {
    "matched_frac": lambda f: f["n_matched"] / f["n_objects"] if f["n_objects"] else 0.0,
}
#: The features of the file before this script (2026-12-18).
FIVE = ("log1p(top_prob)", "held_frac", "log1p(radius_m)", "log1p(spread_m)", "left_out")


def procedures(cal) -> dict:
    from gotpr.evaluate.positions import NEW_WRITER_SETS

    base = list(FIVE)

    def by(key, features=base, shifts=(), grid=cal.RIDGE_GRID, new=False):
        def fit(rows):
            return cal.fit_grouped(rows, [_group(r, key) for r in rows], features,
                                   shift_features=shifts, l2_grid=grid,
                                   platt_rows=[r["set"] in NEW_WRITER_SETS for r in rows]
                                   if new else None)
        return fit

    nf = ("names_matched",)
    lead = ["held_lead", "log1p(places_eff)"]
    added = {"": [], " + held_lead, log1p(places_eff)": lead,
             " + matched_frac": ["matched_frac"], " + log1p(n_relations)": ["log1p(n_relations)"],
             " + prob_margin": ["prob_margin"], " + mean_credit": ["mean_credit"],
             " + names_matched": ["names_matched"],
             " + log1p(fits_expected)": ["log1p(fits_expected)"]}
    out = {"committed before: Platt by city, the five": by("region")}
    for key, label in (("region", "city"), ("set", "set"), ("pair", "set x city")):
        for name, extra in added.items():
            if key == "region" and not name:
                continue
            out[f"Platt by {label}{name}"] = by(key, [*base, *extra])
        out[f"Platt by {label} + name shift"] = by(key, shifts=nf)
        out[f"Platt by {label} + held_lead, log1p(places_eff) + name shift"] = by(
            key, [*base, *lead], nf)
    out["Platt by set, l2 up to 1000"] = by("set", grid=(*cal.RIDGE_GRID, 300.0, 1000.0))
    for name, extra in (("", []), (" + held_lead, log1p(places_eff)", lead)):
        for shifts in ((), nf):
            out[f"Platt on the new sets' rows{name}{' + name shift' if shifts else ''}"] = (
                by("region", [*base, *extra], shifts, new=True))
    # what bench/bench_human.py --fit-confidence commits (--platt-on-new-writers: the
    # last "Platt on the new sets' rows" procedure above)
    out["adopted: Platt by city + held_lead, log1p(places_eff)"] = by(
        "region", list(cal.POSTERIOR_FEATURES))
    return out


def _group(row, key):
    return f"{row['set']}/{row['region']}" if key == "pair" else str(row[key])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--outer", nargs="*", choices=["set", "region"], default=["set", "region"])
    ap.add_argument("--only", nargs="*", default=None,
                    help="procedures whose name starts with one of these (the first always runs)")
    ap.add_argument("--bins", action="store_true", help="reliability tables per names")
    ap.add_argument("--nested", action="store_true",
                    help="also the choice among the procedures run (those --only keeps) "
                         "made inside every outer fold by the inner folds' log loss")
    args = ap.parse_args()
    from gotpr.evaluate import positions
    from gotpr.position import calibration as cal
    from gotpr.store import warehouse

    rows = positions.tune_feature_rows(
        warehouse.read_table("bench_human_position_queries", "all"))
    for r in rows:
        for name, derive in DERIVED.items():
            r["features"].setdefault(name, float(derive(r["features"])))
    procs = procedures(cal)
    if args.only:
        first = next(iter(procs))
        procs = {k: v for k, v in procs.items()
                 if k == first or any(k.startswith(s) for s in args.only)}
    y = np.array([r["hit"] for r in rows], float)
    groups = _groups(rows)
    print(f"{len(rows)} tune rows ({int(y.sum())} within 25 m): "
          + ", ".join(f"{g} {int(m.sum())}" for g, m in groups.items()))
    for outer in args.outer:
        fold_of = np.unique([str(r[outer]) for r in rows], return_inverse=True)[1]
        if fold_of.max() < 1:  # leaving the only one out would fit on no row
            print(f"\n== outer folds: one {outer} left out: skipped, the tune rows hold "
                  f"one {outer} only ({rows[0][outer]}) ==")
            continue
        print(f"\n== outer folds: one {outer} left out ({fold_of.max() + 1} folds) ==")
        first = None
        for name, fit in procs.items():
            p = _outer(rows, fit, fold_of)
            loss = _row_log_loss(p, y)
            if first is None:
                first, diff = loss, ""
            else:
                d = loss - first
                diff = f"  vs first {d.mean():+.4f} +- {d.std(ddof=1) / math.sqrt(len(d)):.4f}"
            print(f"{name}\n  all    {_line(p, y)}{diff}")
            for g, m in groups.items():
                print(f"  {g:<18} {_line(p[m], y[m])}")
            if args.bins:
                for g in ("named", "name-free", "new sets name-free"):
                    print(f"  bins {g}: {_bins(p[groups[g]], y[groups[g]])}")
        if args.nested:
            p, picks = _nested(rows, procs, fold_of, outer)
            d = _row_log_loss(p, y) - first
            print(f"the choice among these {len(procs)} made inside each fold (picked: "
                  f"{'; '.join(picks)})\n  all    {_line(p, y)}  vs first {d.mean():+.4f} +- "
                  f"{d.std(ddof=1) / math.sqrt(len(d)):.4f}")
            for g, m in groups.items():
                print(f"  {g:<18} {_line(p[m], y[m])}")


def _outer(rows, fit, fold_of: np.ndarray) -> np.ndarray:
    out = np.zeros(len(rows))
    for f in np.unique(fold_of):
        train = [r for r, k in zip(rows, fold_of, strict=True) if k != f]
        test = [r for r, k in zip(rows, fold_of, strict=True) if k == f]
        out[fold_of == f] = fit(train).predict_many([r["features"] for r in test])
    return out


def _nested(rows, procs, fold_of, key):
    """Out-of-fold predictions of choosing, inside every outer fold, the procedure with
    the lowest log loss over inner folds of the same kind (``key``) on its rows alone."""
    out, picks = np.zeros(len(rows)), []
    for f in np.unique(fold_of):
        train = [r for r, k in zip(rows, fold_of, strict=True) if k != f]
        test = [r for r, k in zip(rows, fold_of, strict=True) if k == f]
        inner = np.unique([str(r[key]) for r in train], return_inverse=True)[1]
        yt = np.array([r["hit"] for r in train], float)
        losses = {name: _row_log_loss(_outer(train, fit, inner), yt).mean()
                  for name, fit in procs.items()}
        best = min(losses, key=losses.get)
        picks.append(best)
        out[fold_of == f] = procs[best](train).predict_many([r["features"] for r in test])
    return out, picks


def _row_log_loss(p: np.ndarray, y: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-6, 1 - 1e-6)
    return -(y * np.log(p) + (1 - y) * np.log(1 - p))


def _line(p: np.ndarray, y: np.ndarray) -> str:
    from gotpr.position import scores

    got = scores.scores(p, y)
    low = scores.floor(p)
    sure = p >= 0.8
    acc = f"{y[sure].mean():.3f}" if sure.any() else "  -  "
    return (f"n {len(p):3d}  ECE {got['ece']:.3f} ({low['ece'][0]:.3f} / {low['ece'][1]:.3f})"
            f"  Brier {got['brier']:.4f}  log loss {got['log_loss']:.4f}"
            f"  conf-hit {(p - y).mean():+.3f}  acc/cov>=0.8 {acc} / {sure.mean():.3f}")


def _bins(p: np.ndarray, y: np.ndarray) -> str:
    which = np.minimum((p * 5).astype(int), 4)
    return "  ".join(f"[{b / 5:.1f},{(b + 1) / 5:.1f}) {int((which == b).sum())} "
                     f"{p[which == b].mean():.2f}/{y[which == b].mean():.2f}"
                     for b in range(5) if (which == b).any())


def _groups(rows) -> dict[str, np.ndarray]:
    sets = np.array([r["set"] for r in rows])
    named = np.array([bool(r["named"]) for r in rows])
    new = np.isin(sets, ["more", "fresh"])
    out = {"named": named, "name-free": ~named, "old sets": ~new, "new sets": new,
           "new sets named": new & named, "new sets name-free": new & ~named}
    for s in dict.fromkeys(sets):
        out[s] = sets == s
        out[f"{s} name-free"] = (sets == s) & ~named
    return out


if __name__ == "__main__":
    main()
