"""Which way of fitting the confidence predicts best on text unlike its training rows?

Reads the per-description rows the last ``bench/bench_human.py`` run wrote
(``<warehouse>/parquet/bench_human_position_queries``: features, error, set, region,
split) and, on its ``tune`` rows (every set that run had), cross-validates each fitting
*procedure* as a whole: in every outer fold the procedure runs on the other folds alone
(its penalty choice, recalibration or feature selection included) and predicts the rows
left out. The outer folds imitate new text: ``--outer region`` leaves out one city at a
time (the hidden sets are in other cities), ``set`` one hand-written set (other writers,
other spots), ``random`` 5 random folds (``--repeats`` assignments, the older figure).
Prints per procedure the out-of-fold log loss, Brier score, ECE (10 bins) and equal-mass
ECE beside the floor of chance, the paired difference in log loss against the first
procedure with its standard error (per description), accuracy / coverage at confidence
>= 0.8, and each group's mean confidence minus its hit rate (over- or
under-confidence per set and named / name-free). ``check`` rows are not read.

    GOTPR_WAREHOUSE=... .venv/bin/python bench/confidence_cv.py [--outer region set random]
        [--repeats 3] [--selection]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd

FOLDS = 5
#: Features beyond the fixed four that say how much evidence backed the answer.
EVIDENCE = ("prob_margin", "log1p(n_matched)", "names_matched", "mean_credit")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--outer", nargs="*", choices=["region", "set", "random"],
                    default=["region", "set", "random"])
    ap.add_argument("--repeats", type=int, default=3, help="random outer fold assignments")
    ap.add_argument("--selection", action="store_true",
                    help="also the forward selection (fit_selected; minutes per fold)")
    args = ap.parse_args()
    from gotpr.evaluate import positions
    from gotpr.position import calibration as cal
    from gotpr.position._callogistic import random_folds
    from gotpr.store import warehouse

    rows = positions.tune_feature_rows(
        warehouse.read_table("bench_human_position_queries", "all"))
    # the five fixed features of the procedure as it was adopted here (before `calib2`
    # added held_lead, log1p(places_eff) and the Platt map on new writers' rows:
    # bench/confidence_newtext.py)
    base = ["log1p(top_prob)", "held_frac", "log1p(radius_m)", "log1p(spread_m)", "left_out"]

    def grouped(features):
        return lambda r: cal.fit_grouped(r, [x["region"] for x in r], features)

    procedures = {
        "fit_grouped: l2 and Platt by leave-one-city-out (adopted before calib2)": grouped(base),
        "fit_ridge: l2 by random folds (before)": lambda r: cal.fit_ridge(r, base, repeats=3),
        "fit_grouped + prob_margin": grouped([*base, "prob_margin"]),
        "fit_grouped + names_matched": grouped([*base, "names_matched"]),
        "fit_grouped + log1p(fits_expected)": grouped([*base, "log1p(fits_expected)"]),
        "fit_grouped + log1p(fits_expected) + names_matched":
            grouped([*base, "log1p(fits_expected)", "names_matched"]),
        "fit_grouped without left_out (before)":
            grouped([f for f in base if f != "left_out"]),
        "fit_grouped + evidence": grouped([*base, *EVIDENCE]),
        "fit_ridge + evidence": lambda r: cal.fit_ridge(r, [*base, *EVIDENCE], repeats=3),
        "fit_ridge on log1p(top_prob) alone":
            lambda r: cal.fit_ridge(r, ["log1p(top_prob)"], repeats=3),
    }
    if args.selection:
        raw = sorted(rows[0]["features"])
        procedures["forward selection of <= 3 of 25 (fit_selected)"] = (
            lambda r: cal.fit_selected(r, raw + cal.log_candidates(r, raw), repeats=3))
    y = np.array([r["hit"] for r in rows], float)
    groups = _groups(rows)
    print(f"{len(rows)} tune rows ({int(y.sum())} within 25 m): "
          + ", ".join(f"{g} {int(m.sum())}" for g, m in groups.items()))
    for outer in args.outer:
        assignments = ([_labels([r[outer] for r in rows])] if outer != "random" else
                       [random_folds(len(rows), FOLDS, seed) for seed in range(args.repeats)])
        print(f"\n== outer folds: {outer} ({len(np.unique(assignments[0]))} folds"
              f"{f' x {args.repeats}' if outer == 'random' else ''}) ==")
        first = None
        for name, fit in procedures.items():
            oof = np.stack([_outer(rows, fit, fold_of) for fold_of in assignments])
            loss = _row_log_loss(oof, y).mean(axis=0)
            if first is None:
                first, diff = loss, ""
            else:
                d = loss - first
                diff = f"  vs first {d.mean():+.4f} +- {d.std(ddof=1) / math.sqrt(len(d)):.4f}"
            print(f"{name}\n  {_line(oof, y)}{diff}")
            mean = oof.mean(axis=0)
            print("  confidence - hit rate: " + "  ".join(
                f"{g} {(mean[m] - y[m]).mean():+.3f}" for g, m in groups.items()))


def _labels(values) -> np.ndarray:
    return np.unique([str(v) for v in values], return_inverse=True)[1]


def _outer(rows, fit, fold_of: np.ndarray) -> np.ndarray:
    out = np.zeros(len(rows))
    for f in np.unique(fold_of):
        train = [r for r, k in zip(rows, fold_of, strict=True) if k != f]
        test = [r for r, k in zip(rows, fold_of, strict=True) if k == f]
        out[fold_of == f] = fit(train).predict_many([r["features"] for r in test])
    return out


def _row_log_loss(p: np.ndarray, y: np.ndarray) -> np.ndarray:
    p = np.clip(p, 1e-6, 1 - 1e-6)
    return -(y * np.log(p) + (1 - y) * np.log(1 - p))


def _line(oof: np.ndarray, y: np.ndarray) -> str:
    from gotpr.position import scores

    got = {k: float(np.mean([getattr(scores, k)(p, y) for p in oof])) for k in scores.SCORES}
    low = scores.floor(oof.mean(axis=0))
    sure = oof >= 0.8
    acc = np.mean([y[s].mean() for s in sure if s.any()])
    return ("  ".join(f"{k} {got[k]:.4f} (floor {low[k][0]:.3f})" for k in scores.SCORES)
            + f"  acc / cov >= 0.8 {acc:.3f} / {sure.mean():.3f}")


def _groups(rows) -> dict[str, np.ndarray]:
    frame = pd.DataFrame([{"set": r["set"], "named": bool(r["named"])} for r in rows])
    out = {"named": frame["named"].to_numpy(), "name-free": ~frame["named"].to_numpy()}
    for s in dict.fromkeys(frame["set"]):
        is_set = (frame["set"] == s).to_numpy()
        out[s] = is_set
        out[f"{s} name-free"] = is_set & ~frame["named"].to_numpy()
    return out


if __name__ == "__main__":
    main()
