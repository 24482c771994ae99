"""Hand-written descriptions: the development set and distance-based recall on it.

The set (``bench/data/human_dev/*.jsonl``) holds descriptions written by people
looking at the OSM features around a spot in a non-target region; each row has
``id, region, lat, lon, text, has_names`` (and ``flaw`` where one detail is
wrong on purpose; ``region`` is optional in a user's own set; ``style``, where given,
says how the text was written: one of :data:`STYLES`). Success for a
query is a top-k cell whose point lies within :data:`_SUCCESS_M` of the spot:
cells overlap, so the exact cell is not the question a person asks.

Rows are split into ``tune`` (60 %) and ``check`` (40 %) by a stable hash of the
id, so that adding rows never moves old ones between halves. Code is changed
while looking at ``tune`` only; ``check`` is reported beside it.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from gotpr import settings
from gotpr.errors import GotprError
from gotpr.scene.geometry import haversine_m
from gotpr.store.atomic import atomic_file

#: A top-k cell point within this distance of the spot is a success.
_SUCCESS_M = 40.0
KS = (1, 5, 10)
_TUNE_SHARE = 0.6
_REQUIRED = ("id", "lat", "lon", "text", "has_names")
#: The values of the optional ``style`` field: written with care, or typed in a hurry.
STYLES = ("careful", "hurried")

#: Where the dev set's spots lie: each region's dense centre [south, west, north, east],
#: in a shared extract. The evaluation city is the box plus :data:`MARGIN_DEG`.
DEV_REGIONS = {
    "krems": ("krems.osm.gz", (48.400, 15.590, 48.420, 15.620)),
    "helsinki": ("helsinki.osm.pbf", (60.164, 24.935, 60.179, 24.953)),
    "andorra": ("andorra.osm.pbf", (42.500, 1.510, 42.516, 1.545)),
    "liechtenstein": ("liechtenstein-2013.osm.pbf", (47.125, 9.500, 47.175, 9.530)),
    "bayreuth": ("bayreuth-north.osm.gz", (50.005, 11.485, 50.025, 11.510)),
}
DEV_CITY_PREFIX = "dev_"
MARGIN_DEG = 0.0015


#: The hand-written sets by name: ``clean`` written with care, ``hurried`` typed as on a
#: phone in a hurry (lowercase, shorthand, typos; issue 21), at other spots of the same
#: five regions, and ``more``: careful descriptions at further spots, 150 m or more from
#: every spot of the other two, held out (nothing was tuned on it when it was written),
#: and ``fresh``: careful and hurried rows (a ``style`` field) at spots 150 m or more from
#: all three, kept for the final measurement (no system output was seen on it).
SETS = {"clean": "human_dev", "hurried": "human_hurried", "more": "human_more",
        "fresh": "human_fresh"}


def _dev_set_dir(name: str = "clean") -> Path:
    return settings.package_data(SETS[name])


def set_path(name: str) -> Path:
    """The folder of the hand-written set called ``name`` (one of :data:`SETS`).

    Raises
    ------
    GotprError
        For a name not in :data:`SETS`.
    """
    if name not in SETS:
        raise GotprError(f"unknown hand-written set {name!r}; choose from {', '.join(SETS)}")
    return _dev_set_dir(name)


def write_dev_cities(path: Path) -> Path:
    """A cities file with one city ``dev_<region>`` per dev region (50 m spacing)."""
    osm = settings.shared_dir() / "osm"
    parts = []
    for region, (extract, (s, w, n, e)) in DEV_REGIONS.items():
        m = MARGIN_DEG
        box = ", ".join(f"{v:.4f}" for v in (s - m, w - m, n + m, e + m))
        parts.append(f'[cities.{DEV_CITY_PREFIX}{region}]\nsource = "{osm / extract}"\n'
                     f"bbox = [{box}]\nspacing_m = 50\n")
    with atomic_file(path) as tmp:
        tmp.write_text("\n".join(parts), encoding="utf-8")
    return path


def split_of(query_id: str) -> str:
    """``tune`` or ``check``, from a stable hash of the id (not Python's salted hash)."""
    h = int.from_bytes(hashlib.sha256(query_id.encode("utf-8")).digest()[:8], "big")
    return "tune" if h / 2**64 < _TUNE_SHARE else "check"


def load_set(path: Path | str | None = None) -> pd.DataFrame:
    """All rows of a hand-written set (a ``.jsonl`` file or a folder of them), with ``split``.

    Raises
    ------
    GotprError
        A missing file, a line that is not JSON, a missing field, a ``style`` not in
        :data:`STYLES` or a duplicate id; the message names the file and line.
    """
    path = Path(path) if path is not None else _dev_set_dir()
    files = sorted(path.glob("*.jsonl")) if path.is_dir() else [path]
    if not files or not all(f.exists() for f in files):
        raise GotprError(f"no hand-written descriptions at {path}")
    rows = []
    for f in files:
        for n, line in enumerate(f.read_text(encoding="utf-8").splitlines(), 1):
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError as exc:
                raise GotprError(f"{f}:{n}: not a JSON object ({exc.msg})") from exc
            if not isinstance(row, dict):
                raise GotprError(f"{f}:{n}: not a JSON object")
            missing = [k for k in _REQUIRED if k not in row]
            if missing:
                raise GotprError(f"{f}:{n}: missing field(s) {', '.join(missing)}")
            _check_row(row, f"{f}:{n}")
            rows.append(row)
    if not rows:
        raise GotprError(f"no hand-written descriptions in {path} (empty)")
    frame = pd.DataFrame(rows)
    dup = frame["id"][frame["id"].duplicated()].tolist()
    if dup:
        raise GotprError(f"duplicate description ids in {path}: {dup[:5]}")
    if "region" not in frame:
        frame["region"] = None
    frame["split"] = frame["id"].map(split_of)
    frame["has_names"] = frame["has_names"].astype(bool)
    return frame.reset_index(drop=True)


def _check_row(row: dict, where: str) -> None:
    for key, lo, hi in (("lat", -90, 90), ("lon", -180, 180)):
        v = row[key]
        if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= v <= hi:
            raise GotprError(f"{where}: {key} must be a number in [{lo}, {hi}], got {v!r}")
    if not isinstance(row["text"], str) or not row["text"].strip():
        raise GotprError(f"{where}: text must be a non-empty string")
    if not isinstance(row["has_names"], bool):
        raise GotprError(f"{where}: has_names must be true or false, got {row['has_names']!r}")
    if "style" in row and row["style"] not in STYLES:
        raise GotprError(f"{where}: style must be one of {', '.join(STYLES)}, "
                         f"got {row['style']!r}")
    row["id"] = str(row["id"])


def rows_in_city(queries: pd.DataFrame, lat: np.ndarray, lon: np.ndarray) -> pd.DataFrame:
    """The queries whose spot has a cell point within :data:`_SUCCESS_M` (answerable)."""
    if queries.empty or len(lat) == 0:
        return queries.iloc[:0]
    keep = [float(haversine_m(q.lat, q.lon, lat, lon).min()) <= _SUCCESS_M
            for q in queries.itertuples()]
    return queries[np.asarray(keep, bool)]


def first_hit(rows: np.ndarray, q_lat: float, q_lon: float, lat: np.ndarray,
              lon: np.ndarray, depth: int = max(KS)) -> float:
    """Rank (1-based) of the first of the top ``depth`` cell rows within :data:`_SUCCESS_M`
    of the spot, or ``inf``; a query is a hit at k when this is <= k."""
    d = haversine_m(q_lat, q_lon, lat[rows[:depth]], lon[rows[:depth]])
    close = np.flatnonzero(np.asarray(d) <= _SUCCESS_M)
    return float(close[0] + 1) if len(close) else np.inf


def evaluate(retriever, queries: pd.DataFrame, methods: Sequence[str], nlp=None,
             ks: Sequence[int] = KS, set_name: str | None = None
             ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Recall within :data:`_SUCCESS_M` per method, split and names / no names.

    Descriptions are parsed with the city's names (:func:`gotpr.retrieval.vocabulary.
    name_vocabulary`), as :class:`gotpr.locate.locator.Locator` parses them.

    Returns
    -------
    recall, per_query
        ``recall(method, split, names, k, recall, n_queries)`` with ``names`` one of
        ``named``, ``name_free``, ``all``; ``per_query`` has each query's rank of the
        first successful cell (``inf`` when none in the top 10) and latency. With
        ``set_name`` both carry a first column ``set`` holding it.
    """
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.text.parse import parse_many

    city = retriever.city
    parsed = parse_many(queries["text"].tolist(), nlp=nlp, names=name_vocabulary(city))
    records = []
    for method in methods:
        for q, p in zip(queries.itertuples(), parsed, strict=True):
            t0 = time.perf_counter()
            ranking = retriever.rank(p.graph, method, text=q.text, read_text=p.text)
            ms = (time.perf_counter() - t0) * 1000
            first = first_hit(ranking.rows, q.lat, q.lon, city.lat, city.lon, max(ks))
            records.append({"method": method, "id": q.id, "split": q.split,
                            "named": bool(q.has_names), "first_hit": first, "ms": ms,
                            **{f"hit@{k}": first <= k for k in ks}})
    per_query = pd.DataFrame(records)
    if set_name is not None:
        per_query.insert(0, "set", set_name)
    return recall_table(per_query, ks), per_query


def recall_table(per_query: pd.DataFrame, ks: Sequence[int] = KS) -> pd.DataFrame:
    """Recall per method, split and names (and ``set``, first, when ``per_query`` has it)."""
    by_set = "set" in per_query.columns
    keys = ["set", "method", "split"] if by_set else ["method", "split"]
    columns = [*keys, "names", "k", "recall", "n_queries"]
    out = []
    if per_query.empty:
        return pd.DataFrame(columns=columns)
    for key, g in per_query.groupby(keys):
        for names, sub in (("named", g[g["named"]]), ("name_free", g[~g["named"]]), ("all", g)):
            for k in ks:
                out.append({**dict(zip(keys, key, strict=True)), "names": names, "k": k,
                            "recall": float(sub[f"hit@{k}"].mean()) if len(sub) else np.nan,
                            "n_queries": len(sub)})
    return pd.DataFrame(out, columns=columns)


def wide(recall: pd.DataFrame) -> pd.DataFrame:
    """One row per (set,) split, names and method; columns R@k (for printing)."""
    index = (["set"] if "set" in recall.columns else []) + ["split", "names", "method"]
    table = recall.pivot_table(index=index, columns="k", values="recall").round(3)
    table.columns = [f"R@{k}" for k in table.columns]
    table["n"] = recall.groupby(index)["n_queries"].first()
    return table
