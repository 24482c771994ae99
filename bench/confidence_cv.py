"""Which way of fitting the confidence predicts best? Nested cross-validation on ``tune``.

Reads the per-description rows the last ``bench/bench_human.py`` run wrote
(``<warehouse>/parquet/bench_human_position_queries``: features, error, set, split) and,
on the ``tune`` rows of the clean and the hurried set pooled (never the held-out set),
cross-validates each fitting *procedure* as a whole: in every outer fold the procedure
runs on the other folds alone (its feature selection and penalty choice included) and
predicts the rows left out. Prints per
procedure the out-of-fold log loss, Brier score, ECE (10 bins) and equal-mass ECE,
averaged over ``--repeats`` outer fold assignments, the paired difference in log loss
against the first procedure with its standard error (per description), and each
group's mean confidence minus its hit rate (over- or under-confidence: clean /
hurried, named / name-free). ``check`` rows are not read.

    GOTPR_WAREHOUSE=... .venv/bin/python bench/confidence_cv.py [--repeats 3]
        [--inner-repeats 3] [--skip-selection]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd

FOLDS = 5
#: The sets the calibrator is fitted on (``more`` is held out).
TUNED_SETS = ("clean", "hurried")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="outer fold assignments")
    ap.add_argument("--inner-repeats", type=int, default=3,
                    help="fold assignments inside each procedure's own choice")
    ap.add_argument("--skip-selection", action="store_true",
                    help="leave out the forward selection (minutes per repeat)")
    args = ap.parse_args()
    from gotpr.evaluate import positions
    from gotpr.position import calibration as cal
    from gotpr.store import warehouse

    per = warehouse.read_table("bench_human_position_queries", "all")
    # the held-out set is never fitted on, and neither are check rows
    tune = per[(per["split"] == "tune") & per["set"].isin(TUNED_SETS)].reset_index(drop=True)
    if tune.empty:
        raise SystemExit("no tune rows of the clean or hurried set in the last "
                         "bench_human.py run: run bench/bench_human.py --skip-build first")
    rows = positions.feature_rows(tune)
    keep = tune[tune[[c for c in tune if c.startswith(positions.FEATURE_PREFIX)]]
                .notna().all(axis=1)].reset_index(drop=True)
    raw = sorted(rows[0]["features"])
    inner = args.inner_repeats
    procedures = {
        "ridge on the posterior's summaries (fit_ridge)":
            lambda r: cal.fit_ridge(r, repeats=inner),
        "ridge on log1p(top_prob) alone":
            lambda r: cal.fit_ridge(r, ["log1p(top_prob)"], repeats=inner),
    }
    if not args.skip_selection:
        procedures["forward selection of <= 3 of 25 (fit_selected)"] = (
            lambda r: cal.fit_selected(r, raw + cal.log_candidates(r, raw), repeats=inner))
    y = np.array([r["hit"] for r in rows], float)
    print(f"{len(rows)} tune rows ({int(y.sum())} within 25 m), {args.repeats} x "
          f"{FOLDS}-fold outer cross-validation")
    first = None
    for name, fit in procedures.items():
        oof = np.stack([_outer(rows, fit, seed) for seed in range(args.repeats)])
        loss = _row_log_loss(oof, y).mean(axis=0)
        line = _line(oof, y)
        if first is None:
            first, diff = loss, ""
        else:
            d = loss - first
            diff = f"  log loss vs first {d.mean():+.4f} +- {d.std(ddof=1) / math.sqrt(len(d)):.4f}"
        print(f"\n{name}\n  {line}{diff}")
        print("  confidence - hit rate: " + "  ".join(
            f"{g} {(oof.mean(axis=0)[m] - y[m]).mean():+.3f} (n {int(m.sum())})"
            for g, m in _groups(keep).items()))


def _outer(rows, fit, seed: int) -> np.ndarray:
    from gotpr.position.calibration import _folds

    fold_of = _folds(len(rows), FOLDS, seed)
    out = np.zeros(len(rows))
    for f in range(FOLDS):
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
    return "  ".join(f"{k} {got[k]:.4f} (floor {low[k][0]:.3f})" for k in scores.SCORES)


def _groups(tune: pd.DataFrame) -> dict[str, np.ndarray]:
    named = tune["named"].to_numpy(bool)
    out = {"named": named, "name-free": ~named}
    if "set" in tune:
        for s in dict.fromkeys(tune["set"]):
            out[s] = (tune["set"] == s).to_numpy()
    return out


if __name__ == "__main__":
    main()
