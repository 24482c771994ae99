"""How far off is the answer, and how sure is it? Positions and confidence on a hand-written set.

Beside :mod:`gotpr.evaluate.human` (recall of cells within 40 m), this scores the
answers ``gotpr locate`` gives: the top answer's position (refined where the city
has refinement, else the cell centre) against the spot, per split and named /
name-free:

- ``within_10m``, ``within_25m``, ``within_40m`` (the last is R@1 within 40 m)
  and ``median_m`` of the top answer;
- ``r5_25m``: any of the top 5 answers within 25 m;
- ``ece``: expected calibration error of the top answer's confidence
  (P(within 25 m)) over 10 equal-width bins, and ``ece_floor`` what a perfectly
  calibrated confidence with the same values averages on as many rows (outcomes drawn
  from the confidences; :mod:`gotpr.position.scores`): an ECE near it is not beyond noise;
- ``ece_mass`` (5 bins of equal numbers of rows), ``brier`` and ``log_loss`` (proper
  scores: lower is better, sharp and calibrated);
- ``acc_80`` and ``cov_80``: accuracy (within 25 m) and coverage of the answers
  whose confidence is at least 0.8.

The *before* figures (``cell_*``) are the same measures on the cell centres of
the plain ranking of the same method, run beside it: what the answer was before
positions were refined.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from gotpr.errors import GotprError
from gotpr.position import scores
from gotpr.scene.geometry import haversine_m

#: Distances (m) the top answer is scored at; 25 m is what the confidence is about.
WITHIN_M = (10.0, 25.0, 40.0)
HIT_M = 25.0
#: Answers at or above this confidence count as "sure".
SURE = 0.8
#: The hand-written sets of writers the system was not tuned on (added after clean and
#: hurried had been read row by row for many sessions): ``bench/bench_human.py
#: --fit-confidence --platt-on-new-writers`` fits the confidence's Platt map on their rows
#: alone (the committed fit maps on every row).
NEW_WRITER_SETS = ("more", "fresh")
ECE_BINS = scores.ECE_BINS
TOP_K = 5
#: Until the answer carries its own radius: half the 50 m cell spacing.
_FALLBACK_RADIUS_M = 25.0
#: Prefix of the feature columns in the per-query frame.
FEATURE_PREFIX = "f_"


def answer_features(answer) -> dict[str, float]:
    """The answer's uncalibrated evidence: ``answer.features`` where the locator gives it
    (empty where nothing was refined), else :func:`ranking_features` from its results."""
    feats = getattr(answer, "features", None)
    return dict(feats) if feats is not None else ranking_features(answer)


def open_locator(retriever, *, root=None, nlp=None):
    """A :class:`~gotpr.locate.locator.Locator` on an open retriever, with the city's
    position model (node geometry) and the committed calibrator where they exist."""
    from gotpr.locate.locator import Locator, load_calibrator
    from gotpr.position.refine import PositionModel

    return Locator(retriever.prepare(), nlp, position=PositionModel.load(retriever.city, root),
                   calibrator=load_calibrator(), root=root)


def ranking_features(answer) -> dict[str, float]:
    """Features from the ranked results alone (scores and where the top answers lie).

    ``score_1`` the top score; ``margin_12`` and ``margin_15`` its lead over the
    2nd and 5th; ``spread_m`` the mean distance of the other answers from the top
    one; ``agree_60m`` the share of the other answers within 60 m of it (one place
    or several); ``n_objects`` the objects the description names.
    """
    res = answer.results
    scores = np.asarray([r.score for r in res], float)
    lat = np.asarray([r.lat for r in res], float)
    lon = np.asarray([r.lon for r in res], float)
    d = haversine_m(lat[0], lon[0], lat[1:], lon[1:]) if len(res) > 1 else np.zeros(0)
    graph = answer.query_graph
    return {
        "score_1": float(scores[0]) if len(scores) else 0.0,
        "margin_12": float(scores[0] - scores[1]) if len(scores) > 1 else 0.0,
        "margin_15": float(scores[0] - scores[min(4, len(scores) - 1)]) if len(scores) else 0.0,
        "spread_m": float(d.mean()) if len(d) else 0.0,
        "agree_60m": float((d <= 60).mean()) if len(d) else 1.0,
        "n_objects": float(len(graph.object_labels())),
    }


def locate_rows(locator, queries: pd.DataFrame, *, method: str = "hybrid",
                top_k: int = TOP_K, calibrator=None) -> pd.DataFrame:
    """Answer every description with ``locator`` and measure the answers against the spots.

    Parameters
    ----------
    locator
        A :class:`gotpr.locate.locator.Locator` of the city the spots lie in.
    queries
        Rows with ``id, lat, lon, text, has_names, split``.
    calibrator
        Gives the confidence where the answer has none (``Result.confidence``);
        without either the confidence is NaN.

    Returns
    -------
    pandas.DataFrame
        One row per description: ``err_m`` (top answer), ``top_err_m`` (nearest of
        the top ``top_k``), the before figures ``cell_err_m`` / ``cell_top_err_m``
        (cell centres of the plain ranking), ``radius_m``, ``confidence``, ``ms``
        (the whole locate call, parse included) and the features as ``f_<name>``.
    """
    from gotpr.text.parse import parse_description

    city = locator.retriever.city
    records = []
    for q in queries.itertuples():
        t0 = time.perf_counter()
        answer = locator.locate(q.text, top_k=top_k, method=method)
        ms = (time.perf_counter() - t0) * 1000
        # the before: the same method's plain ranking, its cells' centres
        graph = parse_description(q.text, nlp=locator.nlp).graph
        ranking = locator.retriever.rank(graph, method, text=q.text)
        cells = ranking.rows[:top_k]
        cell_d = np.atleast_1d(haversine_m(q.lat, q.lon, city.lat[cells], city.lon[cells]))
        res = answer.results
        d = np.atleast_1d(haversine_m(q.lat, q.lon, [r.lat for r in res], [r.lon for r in res]))
        top = res[0]
        feats = answer_features(answer)
        conf = getattr(top, "confidence", None)
        if conf is None and calibrator is not None:
            conf = calibrator.predict(feats) if feats else 0.0
        elif conf is None and getattr(locator, "calibrator", None) is not None:
            conf = 0.0
        records.append({
            "id": q.id, "split": q.split, "named": bool(q.has_names),
            "err_m": float(d[0]), "top_err_m": float(d.min()),
            "cell_err_m": float(cell_d[0]), "cell_top_err_m": float(cell_d.min()),
            "radius_m": float(getattr(top, "radius_m", _FALLBACK_RADIUS_M)),
            "confidence": np.nan if conf is None else float(conf), "ms": ms,
            **{FEATURE_PREFIX + k: float(v) for k, v in feats.items()},
        })
    return pd.DataFrame(records)


def feature_rows(per_query: pd.DataFrame, *, keys: Sequence[str] = ()) -> list[dict]:
    """Rows for :meth:`gotpr.position.calibration.Calibrator.fit`: features and hit at 25 m,
    of the descriptions whose answer has features (rows with a missing one are left out);
    each also carries the columns ``keys`` (``region``, ``id``: the group and provenance of
    a fit)."""
    cols = [c for c in per_query.columns if c.startswith(FEATURE_PREFIX)]
    full = per_query[cols].notna().all(axis=1) if cols else per_query["err_m"].isna()
    keys = list(keys)
    out = []
    for row in per_query.loc[full, [*cols, "err_m", *keys]].itertuples(index=False):
        feats = row[:len(cols)]
        out.append({"features": {c[len(FEATURE_PREFIX):]: float(v)
                                 for c, v in zip(cols, feats, strict=True)},
                    "hit": bool(row[len(cols)] <= HIT_M),
                    **dict(zip(keys, row[len(cols) + 1:], strict=True))})
    return out


def tune_feature_rows(per_query: pd.DataFrame, *,
                      keys: Sequence[str] = ("set", "region", "named")) -> list[dict]:
    """:func:`feature_rows` of the ``tune`` rows alone (the ``check`` rows are never read),
    for the scripts that cross-validate a calibrator on a benchmark's per-description table.

    Raises
    ------
    GotprError
        The table has no ``tune`` row.
    """
    tune = per_query[per_query["split"] == "tune"]
    if tune.empty:
        raise GotprError("no tune rows in the last bench/bench_human.py run: run "
                         "bench/bench_human.py --skip-build first")
    return feature_rows(tune, keys=keys)


def with_confidence(per_query: pd.DataFrame, calibrator) -> pd.DataFrame:
    """A copy whose ``confidence`` is ``calibrator``'s prediction from the feature columns
    (0 where the answer has none of them, as :func:`locate_rows` does)."""
    out = per_query.copy()
    names = calibrator.inputs
    cols = [FEATURE_PREFIX + f for f in names]
    conf = np.zeros(len(out))
    if all(c in out for c in cols):
        full = out[cols].notna().all(axis=1).to_numpy()
        feats = [{f: float(v) for f, v in zip(names, row, strict=True)}
                 for row in out.loc[full, cols].itertuples(index=False)]
        if feats:
            conf[full] = calibrator.predict_many(feats)
    else:
        raise GotprError(f"the per-query rows lack the calibrator's features "
                         f"{', '.join(calibrator.features)}")
    out["confidence"] = conf
    return out


def expected_calibration_error(confidence: Sequence[float], hit: Sequence[bool],
                               bins: int = ECE_BINS) -> float:
    """Sum over equal-width confidence bins of (share of rows) x |accuracy - mean confidence|.

    NaN when there are no rows or any confidence is missing.
    """
    return scores.ece(confidence, hit, bins)


def reliability(confidence: Sequence[float], hit: Sequence[bool],
                bins: int = ECE_BINS) -> pd.DataFrame:
    """Per confidence bin: ``lo, hi, n, mean_confidence, accuracy`` (for the diagram)."""
    conf = np.asarray(confidence, float)
    hit = np.asarray(hit, float)
    which = np.minimum((conf * bins).astype(int), bins - 1)
    rows = []
    for b in range(bins):
        sel = which == b
        rows.append({"lo": b / bins, "hi": (b + 1) / bins, "n": int(sel.sum()),
                     "mean_confidence": float(conf[sel].mean()) if sel.any() else math.nan,
                     "accuracy": float(hit[sel].mean()) if sel.any() else math.nan})
    return pd.DataFrame(rows)


#: The columns of :func:`measures` after ``n``, in order.
MEASURE_COLUMNS = (
    *(f"within_{m:g}m" for m in WITHIN_M), "median_m", "r5_25m", "ece", "ece_floor",
    "ece_mass", "brier", "log_loss", "cov_80", "acc_80",
    "median_radius_m", *(f"cell_within_{m:g}m" for m in WITHIN_M), "cell_median_m",
    "cell_r5_25m")


def measures(sub: pd.DataFrame) -> dict[str, float]:
    """The table's figures for one group of per-query rows."""
    n = len(sub)
    out: dict[str, float] = {"n": n}
    if not n:
        return out
    err, cell = sub["err_m"].to_numpy(float), sub["cell_err_m"].to_numpy(float)
    for m in WITHIN_M:
        out[f"within_{m:g}m"] = float((err <= m).mean())
    out["median_m"] = float(np.median(err))
    out["r5_25m"] = float((sub["top_err_m"] <= HIT_M).mean())
    conf = sub["confidence"].to_numpy(float)
    hit = err <= HIT_M
    out["ece"] = expected_calibration_error(conf, hit)
    out["ece_floor"] = scores.floor(conf)["ece"][0]
    for name in ("ece_mass", "brier", "log_loss"):
        out[name] = getattr(scores, name)(conf, hit)
    sure = conf >= SURE
    out["cov_80"] = math.nan if np.isnan(conf).any() else float(sure.mean())
    out["acc_80"] = float(hit[sure].mean()) if sure.any() else math.nan
    out["median_radius_m"] = float(sub["radius_m"].median())
    for m in WITHIN_M:
        out[f"cell_within_{m:g}m"] = float((cell <= m).mean())
    out["cell_median_m"] = float(np.median(cell))
    out["cell_r5_25m"] = float((sub["cell_top_err_m"] <= HIT_M).mean())
    return out


def position_table(per_query: pd.DataFrame, *, by_split: bool = True) -> pd.DataFrame:
    """One row per split (or ``all``) and names (``named``, ``name_free``, ``all``)."""
    out = []
    groups = per_query.groupby("split") if by_split else [("all", per_query)]
    for split, g in groups:
        for names, sub in (("named", g[g["named"]]), ("name_free", g[~g["named"]]),
                           ("all", g)):
            out.append({"split": split, "names": names, **measures(sub)})
    return pd.DataFrame(out)


def merge_recall(recall_wide: pd.DataFrame, positions: pd.DataFrame,
                 method: str) -> pd.DataFrame:
    """The recall table (one row per split, names, method) with the position columns on
    ``method``'s rows (NaN on the others)."""
    pos = positions.drop(columns=["n"]).assign(method=method)
    return recall_wide.merge(pos, on=["split", "names", "method"], how="left")


def check_in_city(queries: pd.DataFrame, lat: np.ndarray, lon: np.ndarray, *, city: str,
                  within_m: float = 40.0) -> None:
    """Refuse a set with a spot that has no cell point within ``within_m`` (outside the city).

    Raises
    ------
    GotprError
        Names the city, how many spots lie outside and the first ids.
    """
    if len(lat) == 0:
        raise GotprError(f"city {city!r} has no cells")
    outside = [q.id for q in queries.itertuples()
               if float(np.min(haversine_m(q.lat, q.lon, lat, lon))) > within_m]
    if outside:
        raise GotprError(f"{len(outside)} of {len(queries)} descriptions lie outside city "
                         f"{city!r} (no cell point within {within_m:g} m): "
                         f"{', '.join(map(str, outside[:5]))}"
                         + (" ..." if len(outside) > 5 else ""))


def as_mapping(row: Mapping) -> dict:
    """A JSON-ready dict of one table row (NaN as null)."""
    return {k: (None if isinstance(v, float) and math.isnan(v) else
                v.item() if hasattr(v, "item") else v) for k, v in row.items()}


def evaluate_set(city: str, path, *, cities_file: str | None = None, root=None,
                 method: str = "hybrid") -> tuple[pd.DataFrame, pd.DataFrame]:
    """Score a hand-written set (the dev set's format) against a built city.

    Returns
    -------
    table, per_query
        :func:`position_table` over the whole set (``split`` is ``all``) and
        :func:`locate_rows`' per-description rows.

    Raises
    ------
    GotprError
        A bad file (names file and line), an unbuilt city, or spots outside the city.
    """
    from gotpr.evaluate.human import load_set
    from gotpr.locate.locator import Locator
    from gotpr.position.calibration import Calibrator, default_path

    queries = load_set(path).assign(split="all")
    locator = Locator.open(city, root=root, cities_file=cities_file)
    grid = locator.retriever.city
    check_in_city(queries, grid.lat, grid.lon, city=city)
    calibrator = Calibrator.load() if default_path().is_file() else None
    per_query = locate_rows(locator, queries, method=method, calibrator=calibrator)
    return position_table(per_query, by_split=False), per_query


def tier_positions(locator, descriptions: pd.DataFrame, *, tier: str = "jittered",
                   n: int | None = 100, seed: int = 0, method: str = "hybrid") -> dict:
    """Within 10 / 25 m of the top answer on a generated tier whose observer stands off the
    cell point (``jittered``: the ``descriptions`` table's ``lat, lon`` are the observer's).

    A seeded sample of at most ``n`` of the tier's rows. Returns ``n``, ``within_10m``,
    ``within_25m``, ``median_m`` and the same of the plain ranking's cell centres
    (``cell_*``), and ``p50_ms`` of the locate calls.
    """
    rows = descriptions[descriptions["tier"] == tier].sort_values("query_id")
    if n is not None and len(rows) > n:
        rows = rows.iloc[np.sort(np.random.default_rng(seed).choice(len(rows), n,
                                                                    replace=False))]
    if rows.empty:
        return {"tier": tier, "n": 0}
    queries = pd.DataFrame({"id": rows["query_id"].to_numpy(), "lat": rows["lat"].to_numpy(),
                            "lon": rows["lon"].to_numpy(), "text": rows["text"].to_numpy(),
                            "has_names": True, "split": tier})
    per_query = locate_rows(locator, queries, method=method)
    err, cell = per_query["err_m"], per_query["cell_err_m"]
    return {"tier": tier, "n": len(per_query),
            "within_10m": float((err <= 10).mean()), "within_25m": float((err <= 25).mean()),
            "median_m": float(err.median()),
            "cell_within_10m": float((cell <= 10).mean()),
            "cell_within_25m": float((cell <= 25).mean()), "cell_median_m": float(cell.median()),
            "p50_ms": float(per_query["ms"].median())}
