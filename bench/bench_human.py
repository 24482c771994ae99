"""Hand-written development set: recall within 40 m per method, positions and confidence.

Builds each dev region (its dense centre, 50 m spacing) through Dagster up to the cell
index, then ranks every hand-written description of that region with each method and
prints R@1/5/10 for named and name-free descriptions, ``tune`` and ``check`` halves,
with per-method latency beside parse alone (measured in the same run). ``--set`` picks
the clean set (written with care), the hurried one (typed as on a phone, issue 21), the
held-out one (``more``: careful, at new spots, ``bench/data/human_more``), the one kept
for the final measurement (``fresh``: careful and hurried, ``bench/data/human_fresh``),
``both`` (clean and hurried side by side, the default; a ``set`` column), ``all`` (clean,
hurried and more, as before ``fresh`` existed) or ``every`` (all four). Then
answers each description as ``gotpr locate`` does and prints the top answer's error
(within 10/25/40 m, median), any of the top 5 within 25 m and the confidence's
calibration (ECE, accuracy and coverage at >= 0.8) beside the cell-centre figures (the
before), per set.
``--ask N`` then lets a simulated caller at each spot answer up to N questions
(truthfully and with 10 % wrong answers; :mod:`gotpr.evaluate.ask`) and prints success
within 25 m and R@1 within 40 m after 0..N answers and the mean number asked.
``--fit-confidence`` fits the calibrator on the ``tune`` rows of the sets run (clean and
hurried by default, ``--set all`` for three, ``--set every`` for all four:
:func:`gotpr.position.calibration.fit_grouped`, a ridge logistic regression on the
refinement's fixed summaries whose penalty and Platt recalibration are chosen by
leave-one-city-out predictions on those rows alone, the Platt map on every row;
``--platt-on-new-writers`` fits the map (with a shift for named text) on the rows of the
new writers' sets, ``more`` and ``fresh``, where the run has them;
``--random-folds`` for
:func:`~gotpr.position.calibration.fit_ridge`, the penalty by random folds;
``--select-features`` for the older forward selection,
:func:`~gotpr.position.calibration.fit_selected`) and writes ``models/confidence.json``
with its figures per set and split and its provenance (the rows' ids, the code's commit,
the warehouse); otherwise the committed one scores the confidence.
The calibration block prints, per set and split, ECE (10 equal-width bins), equal-mass
ECE, Brier score and log loss beside what a perfectly calibrated confidence with the
same values scores on as many rows (mean and 90th percentile of 2000 draws).
Tables are written to ``<warehouse>/parquet/bench_human_*``, the reliability diagram
to ``<warehouse>/artifacts/all/bench_human_reliability.png`` (with several sets also
``bench_human_reliability_pooled.png``, all of them).

    .venv/bin/python bench/bench_human.py [--regions krems helsinki] [--skip-build]
        [--split tune] [--set hurried] [--methods hybrid bm25] [--show-misses]
        [--fit-confidence] [--ask N]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

DEFAULT_METHODS = ["hybrid", "match", "rerank", "bm25", "bm25_dir"]
#: ``--set`` names that stand for several sets. ``both`` and ``all`` keep their meanings
#: from before the held-out sets existed, so figures quoted with them stay comparable;
#: ``every`` adds the final-measurement set ``fresh``.
SET_CHOICES = {"both": ["clean", "hurried"], "all": ["clean", "hurried", "more"],
               "every": ["clean", "hurried", "more", "fresh"]}
#: The set whose check half is kept for the final measurement (its tune half is fitted on).
FINAL_SET = "fresh"


def _set_names(which: str) -> list[str]:
    return SET_CHOICES.get(which, [which])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", nargs="*", default=None)
    ap.add_argument("--methods", nargs="*", default=DEFAULT_METHODS)
    ap.add_argument("--split", choices=["tune", "check", "both"], default="both")
    ap.add_argument("--set", dest="which",
                    choices=[*SET_CHOICES, "clean", "hurried", "more", FINAL_SET],
                    default=None, help="which hand-written set: both = clean + hurried "
                                       "(the default; with --ask-only, clean), all = "
                                       "clean + hurried + more, every = all + fresh")
    ap.add_argument("--skip-build", action="store_true", help="reuse built dev cities")
    ap.add_argument("--show-misses", metavar="METHOD", default=None,
                    help="print each description METHOD missed at R@1, with its parse "
                         "(tune rows only)")
    ap.add_argument("--fit-confidence", action="store_true",
                    help="fit the confidence calibrator on the tune rows and write "
                         "models/confidence.json (needs --split both)")
    ap.add_argument("--select-features", action="store_true",
                    help="with --fit-confidence: choose the features by forward selection "
                         "(the older procedure) instead of the fixed ones")
    ap.add_argument("--platt-on-new-writers", action="store_true",
                    help="with --fit-confidence: fit the Platt map on the tune rows of the "
                         "new writers' sets (more, fresh) with a named-text shift, instead "
                         "of on every tune row")
    ap.add_argument("--random-folds", action="store_true",
                    help="with --fit-confidence: choose the ridge penalty by random folds "
                         "(fit_ridge, the procedure before) instead of by city")
    ap.add_argument("--ask", type=int, default=None, metavar="N",
                    help="simulated caller answering up to N questions per description")
    ap.add_argument("--ask-only", action="store_true",
                    help="with --ask: skip the recall and position tables")
    args = ap.parse_args()
    if args.ask_only:
        if args.ask is None:
            ap.error("--ask-only needs --ask N")
        return _ask_only(args)
    args.which = args.which or "both"
    if args.fit_confidence and args.split != "both":
        ap.error("--fit-confidence needs both halves (fit on tune, report check)")
    if args.fit_confidence and args.which in ("more", FINAL_SET):
        ap.error("--fit-confidence fits on the tune rows of clean and hurried (--set both), "
                 "of three sets (--set all) or of all four (--set every), not of one "
                 "held-out set alone")
    # The final set's check half stays held out: the confidence is fitted on its tune
    # half like every other set's (its check half reported in aggregate only), and no
    # row of it is listed one by one.
    if FINAL_SET in _set_names(args.which) and args.show_misses:
        ap.error(f"--show-misses is not run on the {FINAL_SET} set (its check half is "
                 "kept for the final measurement); use --set all")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("GOTPR_WAREHOUSE", str(Path(tempfile.gettempdir()) / "gotpr_human_wh"))
    from gotpr.evaluate import human, positions

    cities_path = Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml"
    cities_path.parent.mkdir(parents=True, exist_ok=True)
    human.write_dev_cities(cities_path)
    from gotpr.retrieval.retriever import Retriever
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.store import warehouse
    from gotpr.text.parse import load_nlp, parse_description
    from gotpr.threads import single_thread_inference
    from pipelines.build import build_city

    names = _set_names(args.which)
    sets = {name: human.load_set(human.set_path(name)) for name in names}
    if args.split != "both":
        sets = {name: q[q["split"] == args.split] for name, q in sets.items()}
    queries = pd.concat(list(sets.values()), ignore_index=True)
    regions = args.regions or sorted(queries["region"].unique())
    nlp = load_nlp()
    single_thread_inference()  # ranks as `gotpr locate` does
    per_query = []
    per_position = []
    tables = []
    for region in regions:
        locator = None
        city = human.DEV_CITY_PREFIX + region
        if not args.skip_build:
            build_city(city, cities_file=str(cities_path), select="warehouse,retrieval")
        if args.methods == DEFAULT_METHODS and args.split == "both" and args.which == "both":
            _materialize_asset(city, cities_path)
            tables.append(warehouse.read_table("human_dev_recall", city))
        retriever = Retriever.open(city)
        for set_name, q in sets.items():
            rows = human.rows_in_city(q[q["region"] == region],
                                      retriever.city.lat, retriever.city.lon)
            if rows.empty:
                continue
            _, pq_ = human.evaluate(retriever, rows, args.methods, nlp=nlp, set_name=set_name)
            pq_.insert(1, "region", region)
            per_query.append(pq_)
            locator = locator or positions.open_locator(retriever, nlp=nlp)
            pos = positions.locate_rows(locator, rows)
            pos.insert(0, "region", region)
            pos.insert(0, "set", set_name)
            per_position.append(pos)
            print(f"{region}: {len(rows)} {set_name} descriptions, {len(retriever.city)} cells")
            if args.show_misses:
                _show_misses(rows, pq_, nlp, parse_description, args.show_misses,
                             name_vocabulary(retriever.city))
    per_query = pd.concat(per_query, ignore_index=True)
    recall = human.recall_table(per_query)
    if tables:
        # The asset's table, pooled over regions: the same figures as this run's own.
        pooled = pd.concat(tables, ignore_index=True)
        mine = human.wide(recall).reset_index()
        keys = ["set", "split", "names", "method"]
        for k in human.KS:
            pooled[f"hits@{k}"] = pooled[f"R@{k}"].fillna(0) * pooled["n"]
        pooled = pooled.groupby(keys, as_index=False)[
            [*(f"hits@{k}" for k in human.KS), "n"]].sum()
        pooled = pooled.merge(mine, on=keys, suffixes=("", "_bench"))
        for k in human.KS:
            assert np.allclose(pooled[f"hits@{k}"] / pooled["n"], pooled[f"R@{k}"],
                               atol=1e-3), "asset and bench disagree"
    per_position = pd.concat(per_position, ignore_index=True)
    calibrator = _calibrator(per_position, positions, fit=args.fit_confidence,
                             select=args.select_features, random_folds=args.random_folds,
                             new_writers=args.platt_on_new_writers)
    if calibrator is not None:
        per_position = positions.with_confidence(per_position, calibrator)
    position_table = pd.concat(
        [positions.position_table(g.drop(columns="set")).assign(set=name)
         for name, g in per_position.groupby("set", sort=False)], ignore_index=True)
    parse_ms = []
    for text in queries["text"]:
        t0 = time.perf_counter()
        parse_description(text, nlp=nlp)
        parse_ms.append((time.perf_counter() - t0) * 1000)
    with pd.option_context("display.width", 200, "display.max_rows", 200):
        print(f"\n== recall within 40 m (hand-written descriptions: {', '.join(sets)}) ==")
        print(human.wide(recall).to_string())
        lat = per_query.groupby("method")["ms"].median().rename("p50_ms").to_frame()
        lat["p95_ms"] = per_query.groupby("method")["ms"].quantile(0.95)
        lat["x_parse"] = lat["p50_ms"] / float(np.median(parse_ms))
        print(f"\n== ranking latency (ms, parse excluded); parse alone p50 "
              f"{np.median(parse_ms):.2f} ms in this run ==")
        print(lat.round(2).to_string())
        print("\n== top answer of hybrid (refined position) vs the cell centres before "
              "(cell_*); confidence P(within 25 m) ==")
        print(_position_text(position_table))
        if calibrator is not None:
            print("\n== calibration of the confidence (observed, then a perfectly calibrated "
                  "confidence's mean / 90th percentile on the same rows) ==")
            print(_calibration_text(per_position))
        print(f"\nlocate p50 {per_position['ms'].median():.1f} ms (parse included)")
    if args.ask is not None:
        _asking(args, queries, regions, cities_path)
    warehouse.write_table("bench_human_recall", "all", recall)
    warehouse.write_table("bench_human_queries", "all", per_query)
    warehouse.write_table("bench_human_positions", "all", position_table)
    warehouse.write_table("bench_human_position_queries", "all", per_position)
    if calibrator is not None:
        from assets.human import reliability_png

        # The clean set's diagram when it was run, else the first set's (its own file).
        first = names[0]
        stem = "bench_human_reliability" + ("" if first == "clean" else f"_{first}")
        png = reliability_png(per_position[per_position["set"] == first],
                              warehouse.artifact_dir("all") / f"{stem}.png",
                              title="dev set" if first == "clean" else f"{first} set")
        print(f"reliability diagram: {png}")
        if len(names) > 1:
            png = reliability_png(per_position, warehouse.artifact_dir("all")
                                  / "bench_human_reliability_pooled.png",
                                  title="sets pooled")
            print(f"reliability diagram, the sets pooled: {png}")


def _ask_only(args) -> None:
    from gotpr.evaluate import human

    cities_path = Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml"
    which = args.which or "clean"
    for name in _set_names(which):
        queries = human.load_set(human.set_path(name))
        if args.split != "both":
            queries = queries[queries["split"] == args.split]
        regions = args.regions or sorted(queries["region"].unique())
        print(f"\n-- the {name} set --")
        _asking(args, queries, regions, cities_path,
                suffix="" if name == "clean" else f"_{name}")


def _asking(args, queries: pd.DataFrame, regions, cities_path: Path, suffix: str = "") -> None:
    """The simulated caller on every region's descriptions (refined positions when the
    city has node geometry); prints and stores the figures."""
    from gotpr.evaluate import ask, human
    from gotpr.locate.locator import Locator
    from gotpr.store import warehouse

    parts = []
    for region in regions:
        loc = Locator.open(human.DEV_CITY_PREFIX + region, cities_file=str(cities_path))
        rows = human.rows_in_city(queries[queries["region"] == region],
                                  loc.retriever.city.lat, loc.retriever.city.lon)
        part = ask.evaluate_asking(loc, rows, max_answers=args.ask)
        part.insert(0, "region", region)
        parts.append(part)
    per_query = pd.concat(parts, ignore_index=True)
    table = ask.asking_table(per_query)
    with pd.option_context("display.width", 220, "display.max_rows", 200,
                           "display.max_columns", 30):
        print(f"\n== asking back: a simulated caller answers up to {args.ask} question(s); "
              f"top answer within 25 m and R@1 within 40 m after 0..{args.ask} answers ==")
        print(ask.wide(table).to_string())
        print("\nno question asked when the first answer was right with confidence >= 0.8:")
        print(ask.quiet_when_sure(per_query).round(3).to_string(index=False))
    warehouse.write_table(f"bench_human_asking{suffix}", "all", table)
    warehouse.write_table(f"bench_human_asking_queries{suffix}", "all", per_query)


def _position_text(table: pd.DataFrame) -> str:
    """The position table, two blocks (after / before) so it fits a terminal."""
    t = table.set_index(["set", "split", "names"])
    after = ["n", "within_10m", "within_25m", "within_40m", "median_m", "r5_25m", "ece",
             "acc_80", "cov_80", "median_radius_m"]
    before = [c for c in t.columns if c.startswith("cell_")]
    return (t[after].round(3).to_string() + "\n\nbefore (cell centres of the plain "
            "ranking):\n" + t[before].round(3).to_string())


def _calibration_text(per_position: pd.DataFrame) -> str:
    """Per set and split (and both sets pooled): each score beside its floor."""
    from gotpr.position import scores

    rows = []
    groups = list(per_position.groupby(["set", "split"], sort=False))
    if per_position["set"].nunique() > 1:
        groups += [(("pooled", s), g) for s, g in per_position.groupby("split")]
    for (set_name, split), g in groups:
        conf = g["confidence"].to_numpy(float)
        hit = g["err_m"].to_numpy(float) <= 25.0
        seen, low = scores.scores(conf, hit), scores.floor(conf)
        rows.append({"set": set_name, "split": split, "n": len(g),
                     **{k: f"{seen[k]:.3f} ({low[k][0]:.3f} / {low[k][1]:.3f})"
                        for k in scores.SCORES}})
    return pd.DataFrame(rows).to_string(index=False)


def _calibrator(per_position: pd.DataFrame, positions, *, fit: bool, select: bool = False,
                random_folds: bool = False, new_writers: bool = False):
    """Fit on the tune rows of every set run and write models/confidence.json, or load
    the committed one."""
    from gotpr.evaluate.human import SETS
    from gotpr.position.calibration import (
        SHIFT_FEATURES,
        Calibrator,
        default_path,
        fit_grouped,
        fit_ridge,
        fit_selected,
        log_candidates,
    )

    if not fit:
        return Calibrator.load() if default_path().is_file() else None
    tune = per_position[per_position["split"] == "tune"]
    rows = positions.feature_rows(tune, keys=("set", "region", "id"))
    sets = list(dict.fromkeys(per_position["set"]))
    info = {
        "set": ", ".join(f"bench/data/{SETS[name]}" for name in sets), "split": "tune",
        "method": "hybrid",
        "rows_per_set": {name: sum(r["set"] == name for r in rows) for name in sets},
        "command": " ".join(["bench/bench_human.py", *sys.argv[1:]]),
        **_provenance(rows)}
    if select:
        raw = sorted(rows[0]["features"])
        cal = fit_selected(rows, raw + log_candidates(rows, raw), info=info)
    elif random_folds:
        cal = fit_ridge(rows, info=info)
    else:
        new = [r["set"] in positions.NEW_WRITER_SETS for r in rows]
        if not new_writers or not any(new):
            cal = fit_grouped(rows, [r["region"] for r in rows], info=info)
        else:
            cal = fit_grouped(rows, [r["region"] for r in rows], shift_features=SHIFT_FEATURES,
                              platt_rows=new, info={
                                  **info, "platt_rows": "the rows of the sets "
                                  + ", ".join(positions.NEW_WRITER_SETS)})
    scored = positions.with_confidence(per_position, cal)
    figures = {}
    for name, group in [*scored.groupby("set", sort=False), ("both", scored)]:
        table = positions.position_table(group.drop(columns="set"))
        table = table[table["names"] == "all"].set_index("split")
        figures[name] = {split: {k: round(float(table.loc[split, k]), 4) for k in
                                 ("n", "within_25m", "ece", "ece_floor", "ece_mass",
                                  "brier", "log_loss", "acc_80", "cov_80")}
                         for split in table.index}
    cal.info["figures"] = figures
    path = cal.save()
    print(f"fitted the confidence on {len(rows)} tune rows ({', '.join(sets)}) with "
          f"{', '.join(cal.features)}, l2 {cal.info['l2']}: {path}")
    return cal


def _provenance(rows) -> dict:
    """Which rows, which code and which warehouse a fit came from (for the file)."""
    import subprocess
    from datetime import UTC, datetime

    def git(*cmd):
        try:
            return subprocess.run(["git", *cmd], capture_output=True, text=True, check=True,
                                  cwd=Path(__file__).resolve().parent).stdout.strip()
        except (OSError, subprocess.CalledProcessError):
            return ""

    ids: dict[str, list[str]] = {}
    for r in rows:
        ids.setdefault(r["set"], []).append(str(r["id"]))
    commit = git("rev-parse", "HEAD")
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    return {"rows": {k: sorted(v) for k, v in ids.items()},
            "code": commit + (" (with uncommitted changes)" if dirty else ""),
            "warehouse": os.environ.get("GOTPR_WAREHOUSE", ""),
            "fitted_at": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")}


def _materialize_asset(city: str, cities_path: Path) -> None:
    import dagster as dg

    from pipelines.definitions import build_definitions, materialize

    materialize(build_definitions(cities_path), ["human_dev_recall"], partition_key=city,
                instance=dg.DagsterInstance.ephemeral(), raise_on_error=True)


def _show_misses(rows, per_query, nlp, parse_description, method, names) -> None:
    hybrid = per_query[(per_query["method"] == method) & (per_query["split"] == "tune")]
    for q in rows.itertuples():
        got = hybrid[hybrid["id"] == q.id]
        if got.empty or got["hit@1"].iloc[0]:
            continue
        parsed = parse_description(q.text, nlp=nlp, names=names)
        g = parsed.graph
        print(f"  MISS {q.id} first hit {got['first_hit'].iloc[0]}: {q.text}")
        if parsed.text != q.text:
            print(f"       read as: {parsed.text}")
        print(f"       nodes {g.labels} edges {g.edges}")


if __name__ == "__main__":
    main()
